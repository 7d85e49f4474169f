"""CAN drivers: ROS-free frame assemblers (mru_frames, winch_frames, servo_frames, frame_receiver)
and the driver nodes that wrap them (nodes/)."""
