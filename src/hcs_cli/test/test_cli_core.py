"""The ROS-free cores of `hcs`: command-line values, message YAML/CSV and messages
filled from YAML, rates, bag info (rosidl-generated classes, no graph)."""
from __future__ import annotations

import math

import pytest

from hcs_cli import msg_yaml as M
from hcs_cli import values as V
from hcs_cli.rate import RateWindow


@pytest.mark.parametrize('text, typed', [
    ('0.2', (V.DOUBLE, 0.2)), ('3', (V.INTEGER, 3)), ('true', (V.BOOL, True)),
    ('abc', (V.STRING, 'abc')), ('[1, 2]', (V.INTEGER_ARRAY, [1, 2])),
    ('[1, 2.5]', (V.DOUBLE_ARRAY, [1.0, 2.5])), ('-inf', (V.DOUBLE, -math.inf)),
    ("'0.2'", (V.STRING, '0.2'))])
def test_values_parse_like_ros2_param_set(text, typed):
    assert V.parse_value(text) == typed


def test_nan_is_a_double_and_types_are_coerced_or_refused():
    t, v = V.parse_value('nan')
    assert t == V.DOUBLE and math.isnan(v)
    assert V.coerce('kp', V.DOUBLE, V.parse_value('1')) == (V.DOUBLE, 1.0)
    with pytest.raises(ValueError, match=r"^kp: 'abc' is a string, the parameter is a double"):
        V.coerce('kp', V.DOUBLE, V.parse_value('abc'))
    assert V.get_text(V.DOUBLE, 0.1) == 'Double value is: 0.1'


def test_message_yaml_csv_and_fields():
    from diagnostic_msgs.msg import DiagnosticArray
    msg = M.set_fields(DiagnosticArray(), {'header': {'stamp': {'sec': 5}},
                                           'status': [{'level': 2, 'name': 'a'}]})
    text = M.to_yaml(msg)
    assert text.startswith('header:\n  stamp:\n    sec: 5\n    nanosec: 0\n')
    assert '- level: 2\n  name: a\n' in text
    assert M.to_csv(msg) == "5,0,,2,a,,"
    assert M.get_field(msg, 'status.0.name') == 'a'
    with pytest.raises(KeyError, match="field 'status.0.nmae' does not exist"):
        M.get_field(msg, 'status.0.nmae')


@pytest.mark.parametrize('values, where', [
    ({'header': {'stamp': {'sec': 1.5}}}, 'header.stamp.sec'),
    ({'status': [{'level': 300}]}, r'status\[0\].level'),
    ({'status': [{'nmae': 'x'}]}, r'status\[0\].nmae'),
    ({'header': {'frame_id': 3}}, 'header.frame_id'),
    ({'status': 'x'}, 'status')])
def test_a_malformed_value_names_the_field(values, where):
    from diagnostic_msgs.msg import DiagnosticArray
    with pytest.raises(ValueError, match=f'^{where}: '):
        M.set_fields(DiagnosticArray(), values)


def test_yaml_argument_errors():
    assert M.parse_yaml_values('{a: 1}', 'values') == {'a': 1}
    with pytest.raises(ValueError, match='^values: not YAML'):
        M.parse_yaml_values('{a: [1', 'values')
    with pytest.raises(ValueError, match='^values: expected a YAML mapping'):
        M.parse_yaml_values('3', 'values')


def test_rate_window():
    w = RateWindow(100)
    assert w.stats() is None
    for i in range(500):
        w.add(i * 0.005)
    s = w.stats()
    assert s.window == 100 and s.rate_hz == pytest.approx(200.0)
    assert s.text().startswith('average rate: 200.000\n\tmin: 0.005s')


def test_bag_info_counts_and_never_overwrites(tmp_path):
    from hcs_cli.bag_info import info_text, read_info
    from hcs_cli.bag_verbs import record_output
    from hcs_cli.errors import Usage
    from hcs_sim_tools.synthetic_bag import synthetic_run
    path = tmp_path / 'syn.mcap'
    counts = synthetic_run(str(path), duration_s=2.0)
    info = read_info(str(path))
    assert {t.name: t.count for t in info.topics.values()} == counts
    assert info.messages == sum(counts.values())
    assert 'Storage id:        mcap' in info_text(info)
    with pytest.raises(Usage, match='never overwritten'):
        record_output(str(path))
    with pytest.raises(Usage, match='never overwritten'):
        record_output(str(tmp_path))
    assert record_output(str(tmp_path / 'new')) == tmp_path / 'new' / 'run.mcap'
