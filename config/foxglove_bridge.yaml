# hcs_live foxglove_bridge: the graph's topics to Foxglove (foxglove.websocket.v1, CDR with
# ros2msg schemas) and the operator's page.
# install/lib/hcs_live/foxglove_bridge --ros-args --params-file config/foxglove_bridge.yaml
foxglove_bridge:
  ros__parameters:
    host: 127.0.0.1                # Foxglove: "Open connection" -> Foxglove WebSocket -> ws://127.0.0.1:8765
    port: 8765                     # 0 = any free port (on /diagnostics: port)
    allow_non_loopback: false      # deployment flag: true lets host/page_host be a non-loopback address
                                   # (an isolated vessel network only); false refuses them at start
    include: "/hcs/.*|/diagnostics"  # regex, full match on the topic name
    exclude: ""                    # regex, full match; empty = nothing excluded
    discovery_period_s: 0.5        # new topics are advertised within this period
    queue_depth: 10                # keep-last depth of each raw (best effort) subscription
    client_queue_messages: 2000    # per client; a slow client loses its oldest messages (counted)
    idle_timeout_s: 10.0           # a client with no subscription this long is closed
    max_clients: 8                 # more clients at once are closed at connect
    max_frame_bytes: 65536         # a client frame above this closes the client
    page_enabled: true             # serve the operator's page
    page_host: 127.0.0.1           # http://127.0.0.1:8766/
    page_port: 8766                # 0 = any free port (on /diagnostics: page_port)
    allow_commands: false          # true: the page's mode buttons call set_mode; false = read-only
    page_window_s: 60.0            # seconds of relative velocity against the set speed plotted
    page_sample_hz: 20.0           # plot samples per second (of the controller's status)
    page_max_clients: 4            # pages open at once
    status_topic: /hcs/controller/status
    set_mode_service: /hcs/controller/set_mode
    set_mode_timeout_s: 3.0        # a mode button's answer arrives within this or is reported missing
    diagnostics_period_s: 1.0
    executor: single               # timers and the set_mode client; messages are taken on the receive thread
