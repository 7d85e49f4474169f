"""hcs: one console command whose verbs mirror ros2cli."""
