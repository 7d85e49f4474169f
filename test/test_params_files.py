"""A node's params file is strict, and every parameter comes from it: real processes.

A misspelt key under `<node>: ros__parameters:`, an unknown `-p` override, a key no
node of the process declares, a malformed YAML and a parameter without a value each
end the process at start with exit 2 and one line naming the file and the key (no
rclpy traceback). At run time a refused update answers successful=false with the
reason and is counted on the node's /diagnostics."""
from __future__ import annotations

import os

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402

from hcs_common.paths import config_dir  # noqa: E402
from hcs_sim_tools.graph import Graph, allocate_domain_id, wait_for  # noqa: E402

NO_RT = {'realtime_priority': 0}


def edited(tmp_path, node: str, old: str, new: str) -> str:
    text = (config_dir() / f'{node}.yaml').read_text()
    assert old in text, old
    path = tmp_path / f'{node}_edited.yaml'
    path.write_text(text.replace(old, new, 1))
    return str(path)


def start_error(tmp_path, package, exe, params_file, params=None, extra_args=None) -> str:
    """Start the executable, wait for its exit, assert exit 2 and one error line; that line."""
    with Graph(tmp_path / 'g') as g:
        p = g.start(package, exe, params_file, params, extra_args=extra_args)
        wait_for(lambda: not p.alive(), 60.0, what=f'{exe} exit')
        log = p.log_text()
        assert p.proc.poll() == 2, log
    assert 'Traceback' not in log, log
    errors = [line for line in log.splitlines() if 'configuration error' in line]
    assert len(errors) == 1, log
    return errors[0]


def test_a_misspelt_key_in_the_controllers_params_file_is_a_start_error(tmp_path):
    path = edited(tmp_path, 'controller', '    kp: 0.1\n', '    kp: 0.1\n    kp_typo: 1.0\n')
    line = start_error(tmp_path, 'hcs_controller', 'controller', path, NO_RT)
    assert 'kp_typo' in line and path in line and 'unknown parameter' in line


def test_a_misspelt_key_in_a_drivers_params_file_is_a_start_error(tmp_path):
    path = edited(tmp_path, 'mru_driver', '    stale_after_frames: 10\n', '    stale_after_frame: 10\n')
    line = start_error(tmp_path, 'hcs_drivers', 'mru_driver', path, NO_RT)
    # the misspelt key is unknown and the real one has no value: both named
    assert 'stale_after_frame ' in line and path in line and "did you mean 'stale_after_frames'" in line
    assert 'no value for stale_after_frames' in line


@pytest.mark.parametrize('text,problem', [
    ('controller:\n  ros__parameters:\n    kp: [0.1, 0.2\n', 'not valid YAML at line'),
    ('- controller\n- kp\n', 'expected a mapping at the top level'),
    ('controller:\n  kp: 0.1\n', 'expected `controller: ros__parameters:`'),
])
def test_a_malformed_params_file_is_one_line_and_exit_2(tmp_path, text, problem):
    path = tmp_path / 'broken.yaml'
    path.write_text(text)
    line = start_error(tmp_path, 'hcs_controller', 'controller', str(path), NO_RT)
    assert str(path) in line and problem in line


def test_a_missing_parameter_names_it_and_the_yaml_that_should_hold_it(tmp_path):
    path = edited(tmp_path, 'controller', '    ki: 10.0\n', '')
    line = start_error(tmp_path, 'hcs_controller', 'controller', path, NO_RT)
    assert 'no value for ki' in line and str(config_dir() / 'controller.yaml') in line


def test_an_unknown_override_on_the_command_line_is_a_start_error(tmp_path):
    line = start_error(tmp_path, 'hcs_controller', 'controller', 'controller.yaml',
                       {**NO_RT, 'kpp': 0.2})
    assert 'kpp' in line and 'command line' in line and "did you mean 'kp'" in line


def test_single_process_checks_each_nodes_section_and_the_shared_one(tmp_path):
    # the controller's own section, loaded after config/controller.yaml
    typo = tmp_path / 'typo.yaml'
    typo.write_text('controller:\n  ros__parameters:\n    kd_typo: 0.1\n')
    line = start_error(tmp_path, 'hcs_controller', 'single_process', str(typo), NO_RT)
    assert 'kd_typo' in line and str(typo) in line
    # a key for every node of the process that none of the four declares
    shared = tmp_path / 'shared.yaml'
    shared.write_text('/**:\n  ros__parameters:\n    can_chanel: vcan0\n')
    line = start_error(tmp_path, 'hcs_controller', 'single_process', str(shared),
                       {**NO_RT, 'can_interface': 'virtual', 'can_channel': 'params-test'})
    assert 'can_chanel' in line and str(shared) in line and 'no node of this process' in line


# ------------------------------------------------------------------ refused updates
@pytest.fixture
def ctx():
    assert os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST', 'source scripts/env.sh'
    lease = allocate_domain_id()
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    yield context
    rclpy.shutdown(context=context)
    lease.release()


def diag_values(node) -> dict:
    collect = getattr(node, '_diagnostics', None) or getattr(node, '_collect')
    return {kv.key: kv.value for st in collect() for kv in st.values}


def test_refused_updates_answer_the_reason_and_are_counted_controller(ctx):
    from hcs_controller.nodes.controller_node import ControllerNode
    from hcs_controller.settings import default_yaml_path
    node = ControllerNode(params_file=default_yaml_path(), context=ctx)
    try:
        res = node.set_parameters([Parameter('setpoint_mps', value=float('nan'))])[0]
        assert not res.successful and 'setpoint_mps' in res.reason   # rclpy's range check or ours
        res = node.set_parameters([Parameter('loop_rate_hz', value=100.0)])[0]
        assert not res.successful and 'read-only' in res.reason
        res = node.set_parameters([Parameter('antiwindup', value='clamp')])[0]
        assert not res.successful
        assert node.params['setpoint_mps'] == -0.3 and node.params['loop_rate_hz'] == 200.0
        values = diag_values(node)
        assert values['parameter_updates_rejected'] == '3', values
        assert node.set_parameters([Parameter('setpoint_mps', value=-0.2)])[0].successful
        assert diag_values(node)['parameter_updates_rejected'] == '3'
    finally:
        node.destroy_node()


def test_refused_updates_answer_the_reason_and_are_counted_driver(ctx):
    from hcs_drivers.nodes.mru_driver import MruDriver
    bus = {'can_interface': 'virtual', 'can_channel': 'params-refusal', 'can_bitrate': 0,
           'dbc_file': '', 'can_acceptance_filter': False, 'realtime_priority': 0,
           'executor': 'single', 'recv_timeout_s': 0.05, 'reconnect_backoff_s': 0.1,
           'diagnostics_period_s': 1.0, 'stale_after_frames': 10}
    node = MruDriver(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in bus.items()])
    try:
        res = node.set_parameters([Parameter('stale_after_frames', value=3)])[0]
        assert not res.successful and 'read-only' in res.reason
        values = diag_values(node)
        assert values['parameter_updates_rejected'] == '1'
        assert 'stale_after_frames' in values['last_parameter_rejection']
    finally:
        node.close()
        node.destroy_node()
