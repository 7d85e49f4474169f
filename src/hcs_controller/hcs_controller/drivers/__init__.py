"""ROS-free cores of the CAN drivers: frame validation and counting (rx_core),
frame -> message field mapping (mru, winch) and the servo command path with its
watchdog (servo). Nodes in hcs_controller.nodes wrap them."""
