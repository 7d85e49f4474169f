# servo_driver parameters (ROS params file). Values live here only; code holds types/ranges.
servo_driver:
  ros__parameters:
    # socketcan + can0 on a vessel; remote (python-can-remote on 127.0.0.1) in simulation
    can_interface: remote
    can_channel: ws://127.0.0.1:54001/
    can_bitrate: 0            # bit/s; 0 = leave the bus its own (500000 on a vessel)
    dbc_file: ''              # '' = config/hcs.dbc
    can_acceptance_filter: true   # bus filters for the frames this node reads (kernel on
                                  # socketcan, server side on remote); false = see and count all
    recv_timeout_s: 0.1       # receive thread wake-up on a silent bus (shutdown checks only)
    reconnect_backoff_s: 0.2  # first retry delay after a bus error, doubling to 5 s
    diagnostics_period_s: 1.0
    realtime_priority: 50       # SCHED_FIFO of the process: on the loop's path (0 = time-shared)
    executor: events               # events: rclpy EventsExecutor (half the CPU per callback) | single
    # no /hcs/servo/command for 10 control periods at 200 Hz -> spool 0, brake engaged
    watchdog_timeout_s: 0.05
    watchdog_resend_period_s: 0.01  # safe frames at 100 Hz while tripped
    # the E-stop panel sends ESTOP at 20 Hz (plant_sim estop_rate_hz): 10 frames missing ->
    # STOP, latched until RESET (before its first frame: STOP, not latched)
    estop_timeout_s: 0.5
    # SERVO_STATUS at 50 Hz: 10 frames missing (once seen) -> amp_seen false on
    # /hcs/servo/status (the controller leaves COMPENSATING)
    amp_status_timeout_s: 0.2
    status_period_s: 0.02     # /hcs/servo/status at 50 Hz, and at once on every change
    in_process_commands: false  # single_process only (see config/single_process.yaml)
