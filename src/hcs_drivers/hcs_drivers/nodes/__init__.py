"""ROS 2 shells of the CAN drivers."""
