"""run_nodes: the executor the nodes' `executor` parameter names, a clear start error
for a bad one, and a clean exit when SIGINT lands while the nodes are being built."""
from __future__ import annotations

import signal
import textwrap
import types

import pytest

pytest.importorskip('rclpy')

from hcs_sim_tools.graph import Graph, wait_for  # noqa: E402
from hcs_common.ros_helpers import executor_kind  # noqa: E402


def nodes(*kinds):
    # every node keeps its declared parameters in .params
    return [types.SimpleNamespace(params={} if k is None else {'executor': k}) for k in kinds]


def test_executor_kind_follows_the_parameter():
    assert executor_kind(nodes('events')) == 'events'
    assert executor_kind(nodes('single', 'single')) == 'single'
    assert executor_kind(nodes(None)) == 'single'          # nodes that do not declare it
    with pytest.raises(ValueError, match='bogus is not one of events, single'):
        executor_kind(nodes('bogus'))
    with pytest.raises(ValueError, match='events and single'):
        executor_kind(nodes('events', 'single'))


def test_an_unknown_executor_is_a_start_error(tmp_path):
    with Graph(tmp_path) as g:
        g.start_can()
        p = g.start('hcs_drivers', 'mru_driver', 'mru_driver.yaml', {'executor': 'bogus'}, can=True)
        wait_for(lambda: not p.alive(), 30.0, what='driver exit')
        assert p.proc.poll() == 2, p.log_text()
        assert 'configuration error' in p.log_text() and 'executor' in p.log_text()


@pytest.mark.parametrize('kind', ['events', 'single'])
def test_a_node_on_either_executor_runs_its_timers_and_stops_on_sigint(tmp_path, kind):
    script = tmp_path / 'node.py'
    script.write_text(textwrap.dedent(f'''
        import sys
        from rclpy.node import Node
        from hcs_common.ros_helpers import run_nodes

        class Ticker(Node):
            def __init__(self):
                super().__init__('ticker')
                self.params = {{'executor': {kind!r}}}
                self.n = 0
                self.create_timer(0.01, self.tick)

            def tick(self):
                self.n += 1
                if self.n == 20:
                    print('ticked 20', flush=True)

        sys.exit(run_nodes([Ticker]))
    '''))
    with Graph(tmp_path) as g:
        p = g.start_python('ticker', [str(script)])
        wait_for(lambda: 'ticked 20' in p.log_text() or not p.alive(), 30.0, what='20 timer ticks')
        assert p.alive(), p.log_text()
        p.signal(signal.SIGINT)
        wait_for(lambda: not p.alive(), 10.0, what='exit on SIGINT')
        assert p.proc.poll() == 0, p.log_text()


def test_sigint_while_the_nodes_are_built_exits_cleanly(tmp_path):
    """The signal handler shuts the context down; the executor made next cannot be
    (RCLError: context not valid). That is a clean stop, not a crash (seen on a fresh
    clone: the tuner exited 1 with a traceback)."""
    script = tmp_path / 'node.py'
    script.write_text(textwrap.dedent('''
        import sys
        import rclpy
        from rclpy.node import Node
        from hcs_common.ros_helpers import run_nodes

        def make():
            node = Node('slow_start')
            # what rclpy's SIGINT handler does when the signal lands before the executor
            # exists and its KeyboardInterrupt does not reach run_nodes
            rclpy.shutdown()
            print('context ok after shutdown:', rclpy.ok(), flush=True)
            return node

        sys.exit(run_nodes([make]))
    '''))
    with Graph(tmp_path) as g:
        p = g.start_python('slow_start', [str(script)])
        wait_for(lambda: not p.alive(), 30.0, what='exit')
        log = p.log_text()
        assert 'context ok after shutdown: False' in log, log
        assert p.proc.poll() == 0, log
        assert 'Traceback' not in log, log


@pytest.mark.parametrize('maker', ['rclpy', 'run_nodes'])
def test_an_executor_refused_by_a_shut_down_context_leaves_no_traceback(maker):
    """The window after that check: SIGINT shuts rclpy down while the executor is being
    made. rclpy's own constructor then leaves a half-built object whose __del__ prints
    an AttributeError traceback at exit (seen on a CI run: the tuner's log); the one
    run_nodes makes does not. The rclpy case shows the check can fail."""
    import subprocess
    import sys
    make = ('SingleThreadedExecutor()' if maker == 'rclpy' else "make_executor('single')")
    code = textwrap.dedent(f'''
        import gc
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from hcs_common.ros_helpers import make_executor
        rclpy.init()
        rclpy.shutdown()
        try:
            {make}
        except Exception as exc:
            print('refused:', type(exc).__name__, exc, flush=True)
        gc.collect()
    ''')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert 'refused:' in out.stdout, out.stdout + out.stderr
    if maker == 'rclpy':
        assert '_sigint_gc' in out.stderr, out.stderr
    else:
        assert out.stderr == '', out.stderr
        assert out.returncode == 0
