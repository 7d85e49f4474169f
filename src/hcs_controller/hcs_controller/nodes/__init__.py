"""ROS 2 shells of the controller and drivers."""
