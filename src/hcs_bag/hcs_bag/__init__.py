"""MCAP recording, playback, crash recovery and run reports for hcs (rosbag2-compatible)."""
