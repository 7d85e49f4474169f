# hcs_bag player: an MCAP back onto its topics at the recorded timing (bytes as recorded).
# install/lib/hcs_bag/player --ros-args --params-file config/player.yaml -p input:=runs/latest/run.mcap
player:
  ros__parameters:
    input: ""                    # the .mcap to play (required)
    rate: 1.0                    # speed factor
    start_offset_s: 0.0          # skip the first seconds of the recording
    loop: false
    include: ".*"                # regex, full match on the topic name
    exclude: ""                  # e.g. "/hcs/controller/status" to replay beside a live controller
    clock: false                 # publish /clock (bag time) for use_sim_time nodes
    clock_rate_hz: 100.0
    queue_depth: 100
    wait_for_subscribers_s: 0.0  # > 0: wait (up to this long) until every topic has a subscriber
    start_delay_s: 0.5           # discovery pause before the first message
    # /hcs/servo/command, /hcs/safety/estop and the set_mode service's topics move the valve:
    # never played unless true, and even then refused (exit 2) while a controller is on the
    # graph (a node named controller, another publisher of those topics, set_mode offered)
    play_actuator_topics: false
