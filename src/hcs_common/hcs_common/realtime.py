"""Real-time scheduling of a process's threads (Linux SCHED_FIFO), ROS-free.

The control path (CAN drivers, controller, the CAN server in simulation) runs at a
fixed SCHED_FIFO priority so that a busy machine (the GA tuner, the recorder, a test
run) delays a frame by microseconds, not by a scheduler time slice. Priority 0 means
the normal time-shared policy. The kernel's RT throttling (sched_rt_runtime_us,
95 % by default) keeps a runaway FIFO thread from locking a core.

`apply_to_process` sets every existing thread of this process (Linux applies
sched_setscheduler per thread; threads created later inherit their creator's policy),
so call it once the node has started its threads (DDS, CAN receive).

`startup_priority` reads the same setting from the process's ROS arguments before any
node exists, so that the DDS threads are created at that priority: otherwise they
receive time-shared, behind every FIFO process of the machine, until the nodes are
built (seconds on a loaded machine; a restarted controller takes its inputs then).
"""
from __future__ import annotations

import gc
import os

MAX_PRIORITY = 99


def check_priority(priority) -> int:
    if isinstance(priority, bool) or not isinstance(priority, int):
        raise ValueError(f'realtime_priority: expected an integer 0..{MAX_PRIORITY}, got {priority!r}')
    if not 0 <= priority <= MAX_PRIORITY:
        raise ValueError(f'realtime_priority: must be 0..{MAX_PRIORITY}, got {priority}')
    return priority


def _thread_ids() -> list[int]:
    try:
        return [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        return [0]


def apply_to_process(priority: int) -> str:
    """Set SCHED_FIFO at `priority` (0: SCHED_OTHER) for every thread of this process.

    Returns a short status for /diagnostics and the log: 'SCHED_FIFO 60',
    'SCHED_OTHER', or 'denied: ...' when the system refuses (e.g. no CAP_SYS_NICE and
    RLIMIT_RTPRIO 0); a refusal is not an error: the node runs time-shared.
    """
    priority = check_priority(priority)
    policy = os.SCHED_FIFO if priority > 0 else os.SCHED_OTHER
    param = os.sched_param(priority)
    failed = []
    for tid in _thread_ids():
        try:
            os.sched_setscheduler(tid, policy, param)
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        except OSError as exc:
            failed.append(f'{exc.strerror or exc}')
    if failed:
        return f'denied: {failed[0]} (running time-shared)'
    return f'SCHED_FIFO {priority}' if priority > 0 else 'SCHED_OTHER'


def policy_of(pid: int = 0) -> tuple[str, int]:
    """(policy name, priority) of a process or thread (0 = this thread)."""
    names = {os.SCHED_OTHER: 'SCHED_OTHER', os.SCHED_FIFO: 'SCHED_FIFO', os.SCHED_RR: 'SCHED_RR',
             getattr(os, 'SCHED_BATCH', -1): 'SCHED_BATCH', getattr(os, 'SCHED_IDLE', -2): 'SCHED_IDLE'}
    pol = os.sched_getscheduler(pid)
    return names.get(pol, str(pol)), os.sched_getparam(pid).sched_priority


def freeze_heap() -> int:
    """Exempt every object alive now from the cyclic collector (gc.freeze); returns
    how many. Call once a control-path process has built its nodes: a full (gen 2)
    collection walks every tracked object (tens of thousands after importing rclpy,
    numpy and cantools), which can take several control periods, in whichever thread
    allocated at the wrong moment. After the freeze a full collection walks only what
    was allocated since; cycles made later are still collected."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def pause_collector():
    """Freeze the heap and switch the cyclic collector off; returns the function that
    switches it back on (and unfreezes). For a process that stamps frames against a
    graph under test (a test's recorder): pytest's heap grows with every recorded
    frame, and a full collection of it holds every thread of the test process for
    longer than a watchdog period. Refcounting still frees everything acyclic meanwhile."""
    was_enabled = gc.isenabled()
    freeze_heap()
    gc.disable()

    def resume() -> None:
        gc.unfreeze()
        if was_enabled:
            gc.enable()
    return resume


def startup_priority(argv) -> int:
    """The `realtime_priority` the nodes of this process will declare, read before
    they exist: a `-p realtime_priority:=N` argument, else the highest value in any
    section of its --params-file files (single_process adds each node's own YAML
    there). 0 when absent or not a valid priority: the nodes' declared parameters
    report a bad value, this only starts threads early."""
    from hcs_common.config import ConfigError, load_yaml
    from hcs_common.ros_args import ros_arguments
    files, args = ros_arguments(argv)
    overrides = {name: value for node, name, value in args if not node}   # every node's
    if 'realtime_priority' in overrides:
        try:
            return check_priority(int(overrides['realtime_priority']))
        except ValueError:
            return 0
    found = [0]
    for f in files:
        try:
            data = load_yaml(f)
        except ConfigError:
            continue
        for section in data.values():
            params = section.get('ros__parameters') if isinstance(section, dict) else None
            value = params.get('realtime_priority') if isinstance(params, dict) else None
            try:
                found.append(check_priority(value))
            except ValueError:
                continue
    return max(found)
