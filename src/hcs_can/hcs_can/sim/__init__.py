"""The simulation's CAN relay: a python-can-remote server on 127.0.0.1 (server) with its
guard (server_guard: loopback host only, no files over HTTP, no client-scheduled
periodic sends), per-client bus plugin (filtered_virtual), direct delivery, the websocket
framing both share, and batched client sends. Simulation only."""
