"""The control path runs SCHED_FIFO at the configured priority (every thread), the
other nodes stay time-shared, and a refused or invalid priority is reported, not fatal."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import pytest

from hcs_common import realtime
from hcs_sim_tools.graph import Graph, start_graph, wait_for
from hcs_sim_tools.graph_spec import hcs_graph

pytestmark = pytest.mark.graph
rclpy = pytest.importorskip('rclpy')


def nodes(*names, **variant):
    """These nodes of the graph without the plant: no device sends, so nothing is
    waited for but what each test checks."""
    return hcs_graph(plant=False, tuner=False, recorder=False, operator=False, **variant).only(*names)


def thread_policies(pid: int) -> set[tuple[str, int]]:
    out = set()
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            out.add(realtime.policy_of(int(tid)))
        except ProcessLookupError:
            pass
    return out


def fifo_permitted() -> bool:
    """Whether this machine lets a process of ours run SCHED_FIFO (CAP_SYS_NICE or an
    RLIMIT_RTPRIO); tried in a child, so this process keeps its policy."""
    code = ('import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))')
    return subprocess.run([sys.executable, '-c', code], capture_output=True).returncode == 0


def test_control_path_is_sched_fifo(tmp_path):
    if not fifo_permitted():
        # the refusal is reported and is not fatal: the next test
        pytest.skip('this machine refuses SCHED_FIFO to our processes (no CAP_SYS_NICE, '
                    'RLIMIT_RTPRIO 0)')
    spec = nodes('winch_sensor_driver', 'servo_driver', 'controller').replace_node(
        'servo_driver', realtime_priority=0)
    with start_graph(spec, tmp_path, wait=False) as g:   # the CAN server: config/can_server.yaml
        wait_for(lambda: thread_policies(g.can.pid) == {('SCHED_FIFO', 50)}, 10.0, what='CAN server FIFO')
        drv, ctl, low = (g.procs[n] for n in ('winch_sensor_driver', 'controller', 'servo_driver'))
        for proc in (drv, ctl):
            # all threads (DDS, CAN receive, executor); the log says so too
            wait_for(lambda: 'scheduling: SCHED_FIFO 50' in proc.log_text(), 30.0,
                     what=f'{proc.name} scheduling')
            pols = thread_policies(proc.pid)
            assert pols == {('SCHED_FIFO', 50)}, (proc.name, pols)
        wait_for(lambda: 'scheduling: SCHED_OTHER' in low.log_text(), 30.0, what='servo_driver scheduling')
        assert thread_policies(low.pid) == {('SCHED_OTHER', 0)}


def test_a_refused_priority_is_reported_and_the_node_runs(tmp_path):
    if fifo_permitted():
        if shutil.which('capsh') is None:
            pytest.skip('SCHED_FIFO is permitted here and capsh (to take it away) is missing')
        prefix = ['capsh', '--drop=cap_sys_nice', '--', '-c', 'exec "$0" "$@"']
    else:
        prefix = []   # this machine refuses it already
    spec = nodes('winch_sensor_driver', can_rt_priority=0).replace_node('winch_sensor_driver',
                                                                        prefix=tuple(prefix))
    with start_graph(spec, tmp_path, wait=False) as g:
        drv = g.procs['winch_sensor_driver']
        wait_for(lambda: 'scheduling: denied' in drv.log_text(), 30.0, what='the refusal in the log')
        assert thread_policies(drv.pid) == {('SCHED_OTHER', 0)}
        time.sleep(1.0)
        assert drv.alive(), drv.log_text()[-2000:]


def test_can_server_priority_can_be_overridden(tmp_path):
    with Graph(tmp_path) as g:
        can = g.start_can(rt_priority=0)
        wait_for(lambda: 'scheduling SCHED_OTHER' in can.log_text(), 10.0, what='CAN server log')
        assert thread_policies(can.pid) == {('SCHED_OTHER', 0)}


def test_freeze_heap_exempts_the_start_up_heap_from_the_collector():
    import gc
    try:
        n = realtime.freeze_heap()
        assert n == gc.get_freeze_count() and n > 1000   # pytest + numpy + rclpy imported
        garbage = []
        garbage.append(garbage)                          # a cycle made after the freeze
        del garbage
        assert gc.collect() >= 1                         # still collected
    finally:
        gc.unfreeze()


def test_priority_is_validated():
    with pytest.raises(ValueError, match='0..99'):
        realtime.check_priority(100)
    with pytest.raises(ValueError, match='integer'):
        realtime.check_priority(1.5)


def test_out_of_range_priority_is_a_start_error(tmp_path):
    spec = nodes('winch_sensor_driver').replace_node('winch_sensor_driver', realtime_priority=120)
    with start_graph(spec, tmp_path, wait=False) as g:
        p = g.procs['winch_sensor_driver']
        wait_for(lambda: not p.alive(), 30.0, what='driver exit')
        assert p.proc.poll() == 2, p.log_text()
        assert 'realtime_priority' in p.log_text()


def test_startup_priority_reads_the_ros_arguments(tmp_path):
    a = tmp_path / 'a.yaml'
    a.write_text('node_a:\n  ros__parameters:\n    realtime_priority: 40\n'
                 '/**:\n  ros__parameters:\n    other: 1\n')
    b = tmp_path / 'b.yaml'
    b.write_text('node_b:\n  ros__parameters:\n    realtime_priority: 50\n')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('node: [unclosed\n')
    nonsense = tmp_path / 'nonsense.yaml'
    nonsense.write_text('node:\n  ros__parameters:\n    realtime_priority: 500\n')
    args = ['exe', '--ros-args', '--params-file', str(a), '--params-file', str(bad)]
    assert realtime.startup_priority(args) == 40
    assert realtime.startup_priority(args + ['--params-file', str(b)]) == 50   # the highest
    assert realtime.startup_priority(args + ['-p', 'realtime_priority:=0']) == 0  # -p wins
    assert realtime.startup_priority(args + ['-p', 'realtime_priority:=x']) == 0
    assert realtime.startup_priority(['exe', '--ros-args', '--params-file', str(nonsense)]) == 0
    assert realtime.startup_priority(['exe']) == 0
    # a params file outside --ros-args is not ROS's
    assert realtime.startup_priority(['exe', '--params-file', str(b)]) == 0


def test_dds_threads_start_at_the_configured_priority(tmp_path):
    """run_nodes applies the priority before the first node creates the DDS
    participant, so the DDS threads are FIFO from their creation (not only after the
    nodes are built): a time-shared listener starved at start-up can lose a
    publisher for good (realtime.py). With priority 0 they start time-shared."""
    if not fifo_permitted():
        pytest.skip('this machine refuses SCHED_FIFO to our processes')
    params = tmp_path / 'p.yaml'
    params.write_text('probe_node:\n  ros__parameters:\n    realtime_priority: 30\n')
    script = tmp_path / 'node.py'
    script.write_text(
        'import json, os, sys\n'
        'from rclpy.node import Node\n'
        'from hcs_common import realtime\n'
        'from hcs_common.ros_helpers import run_nodes\n'
        'def make():\n'
        '    node = Node("probe_node")\n'
        '    node.declare_parameter("realtime_priority", 0)\n'
        '    tids = os.listdir("/proc/self/task")\n'
        '    got = sorted({realtime.policy_of(int(t)) for t in tids})\n'
        '    print("threads at node creation:", json.dumps([len(tids), got]), flush=True)\n'
        '    raise SystemExit(0)\n'
        'sys.exit(run_nodes([make]))\n')
    for prio, expect in ((None, {('SCHED_FIFO', 30)}), ('0', {('SCHED_OTHER', 0)})):
        argv = [sys.executable, str(script), '--ros-args', '--params-file', str(params)]
        if prio is not None:
            argv += ['-p', f'realtime_priority:={prio}']
        out = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        line = next((ln for ln in out.stdout.splitlines() if ln.startswith('threads at')), '')
        assert line, out.stdout + out.stderr
        n_threads, policies = json.loads(line.split(':', 1)[1])
        assert n_threads > 3, line          # the DDS threads exist by then
        assert {tuple(p) for p in policies} == expect, line
