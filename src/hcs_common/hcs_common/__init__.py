"""Shared ROS-free cores of hcs: CAN codec over the DBC, metrics, config validation, ROS helpers."""
