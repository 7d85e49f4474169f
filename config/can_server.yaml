# The simulation's CAN bus server (python -m hcs_common.can_server: python-can-remote,
# always bound to 127.0.0.1). Not used on a vessel, where the bus is socketcan (can0).
#
# SCHED_FIFO priority of the server's threads (0 = time-shared). 0 here: in the demo
# graph the simulated plant (the device side) is time-shared, and a FIFO server stalled
# it for ~0.3 s once compensation started (input watchdogs tripped; measured on this
# 2-core machine). The loop benchmark, whose device emulator runs SCHED_FIFO, starts the
# server with --rt-priority 50 (scripts/bench/loop.py).
realtime_priority: 0
# GIL switch interval of the server process (Python's default: 5 ms). The server runs two
# threads per client; a frame whose thread waits for the GIL waits up to this per hop.
gil_switch_interval_s: 0.0002
