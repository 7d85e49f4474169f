"""The ROS arguments of a process's command line, read without rclpy (before init)."""
from __future__ import annotations


def ros_arguments(argv) -> tuple[list[str], list[tuple[str, str, str]]]:
    """The --params-file paths and the `-p [node:]name:=value` overrides, as
    (node, name, value) with node '' when none is named, of every --ros-args section,
    in command-line order."""
    files, overrides = [], []
    inside = False
    it = iter(argv)
    for a in it:
        if a == '--ros-args':
            inside = True
        elif a == '--':
            inside = False
        elif inside and a == '--params-file':
            files.append(next(it, ''))
        elif inside and a in ('-p', '--param'):
            target, _, value = next(it, '').partition(':=')
            node, _, name = target.rpartition(':')
            overrides.append((node, name, value))
    return files, overrides
