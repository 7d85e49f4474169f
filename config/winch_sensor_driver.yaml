# winch_sensor_driver parameters (ROS params file). Values live here only; code holds types/ranges.
winch_sensor_driver:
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
    # encoder/pressure missing for more than 10 relvel frames (50 ms at 200 Hz) make the
    # winch sample invalid (counted in frames: a stall of the whole bus is a timeout)
    stale_after_frames: 10
    # the E-stop panel sends ESTOP at 20 Hz (plant_sim estop_rate_hz): 10 frames missing
    # -> /hcs/safety/estop active (source panel_silent), every estop_timeout_s while silent
    estop_timeout_s: 0.5
