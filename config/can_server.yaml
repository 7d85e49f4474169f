# The simulation's CAN bus server (python -m hcs_common.can_server: python-can-remote,
# always bound to 127.0.0.1). Not used on a vessel, where the bus is socketcan (can0).
# SCHED_FIFO priority of the server's threads, as the control-path nodes (0 = time-shared).
# It carries every frame between the devices and the drivers, so it is on the loop's path.
realtime_priority: 50
