"""The executor a process spins its nodes on: the choice list and what each choice is.

A node's `executor` parameter (the Field EXECUTOR) names one of EXECUTORS:
  events  rclpy.experimental.EventsExecutor: less CPU per callback than the default
          executor (the control path and the plant use it);
  single  rclpy SingleThreadedExecutor.
Importable without rclpy (the controller's ROS-free settings table refers to EXECUTOR);
rclpy is imported when an executor is made.
"""
from __future__ import annotations

from hcs_common.config import param

EXECUTORS = ('events', 'single')
EXECUTOR = param('executor', 'string',
                 'events: rclpy EventsExecutor (less CPU per callback) | single: rclpy '
                 'SingleThreadedExecutor (hcs_common.executors)', choices=EXECUTORS)


def executor_kind(nodes) -> str:
    """The executor the nodes' `executor` parameters (in their `params`) name ('single'
    when none declares one); nodes sharing a process must agree."""
    kinds = {n.params['executor'] for n in nodes if 'executor' in (getattr(n, 'params', None) or {})}
    bad = kinds - set(EXECUTORS)
    if bad:
        raise ValueError(f'parameter executor: {", ".join(sorted(bad))} is not one of {", ".join(EXECUTORS)}')
    if len(kinds) > 1:
        raise ValueError(f'parameter executor: nodes in one process name {" and ".join(sorted(kinds))}')
    return kinds.pop() if kinds else 'single'


def make_executor(kind: str):
    """The executor. A SIGINT that shuts rclpy down half-way through
    rclpy.executors.Executor.__init__ (its guard conditions need a valid context)
    leaves an object without `_sigint_gc`, whose __del__ then prints an
    AttributeError traceback at exit; the attribute is set before __init__ runs."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    if kind not in EXECUTORS:
        raise ValueError(f'parameter executor: {kind!r} is not one of {", ".join(EXECUTORS)}')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()   # a C++ object: nothing half-built is left behind
    executor = SingleThreadedExecutor.__new__(SingleThreadedExecutor)
    executor._sigint_gc = None
    try:
        executor.__init__()
    except Exception:
        if rclpy.ok():
            raise
        # a shut-down context has no handle (TypeError) or is invalid (RCLError)
        raise ExternalShutdownException() from None
    return executor


def spin(executor, kind: str) -> None:
    """Spin until rclpy shuts down. EventsExecutor.spin() of Jazzy rclpy 7.1 runs no
    timers and does not return on shutdown; spin_once in a loop does both."""
    import rclpy
    if kind == 'events':
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    else:
        executor.spin()
