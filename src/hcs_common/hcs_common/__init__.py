"""Shared ROS-free helpers of hcs: strict config loading and validation, paths, metrics,
real-time scheduling; ros_helpers holds the rclpy shell helpers the nodes share."""
