"""Type names from outside (MCAP schema names, graph topic types) reach importlib only when
they name a message of an installed ROS interface package."""
import importlib
import sys

import pytest
from mcap.writer import Writer

from hcs_bag.playback import controller_evidence, is_actuator_topic, load_plan
from hcs_bag.topic_filter import TopicFilter
from hcs_bag.typesupport import TypeRefused, get_message

CRAFTED = ['os/msg/system', 'os/msg/System', '../x/msg/Y', 'hcs_msgs/msg/Nope', 'evil_pkg/msg/Boom',
           'hcs_msgs/srv/SetMode', 'hcs_msgs/msg/../../x', 'std_msgs/msg/String/x', '', 'a' * 300]


def write_crafted_mcap(path, names):
    """An MCAP (written with the mcap library, not hcs_bag) with one channel per schema
    name, plus /chat of std_msgs/msg/String."""
    with open(path, 'wb') as f:
        w = Writer(f)
        w.start('ros2', 'crafted')
        for k, name in enumerate(['std_msgs/msg/String'] + list(names)):
            sid = w.register_schema(name=name, encoding='ros2msg', data=b'string data\n')
            cid = w.register_channel(topic='/chat' if k == 0 else f'/crafted{k}',
                                     message_encoding='cdr', schema_id=sid, metadata={})
            w.add_message(cid, 1000 + k, b'\x00\x01\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00', 1000 + k)
        w.finish()


@pytest.fixture
def evil_package(tmp_path, monkeypatch):
    """An importable Python package `evil_pkg.msg` (not a ROS interface package) that leaves
    a marker file when imported."""
    marker = tmp_path / 'imported'
    pkg = tmp_path / 'mods' / 'evil_pkg'
    pkg.mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'msg.py').write_text(f'open({str(marker)!r}, "w").write("x")\nBoom = object\n')
    monkeypatch.syspath_prepend(str(tmp_path / 'mods'))
    yield marker
    for name in ('evil_pkg.msg', 'evil_pkg'):
        sys.modules.pop(name, None)


def test_installed_types_resolve():
    from hcs_msgs.msg import ServoCommand
    from std_msgs.msg import String
    assert get_message('hcs_msgs/msg/ServoCommand') is ServoCommand
    assert get_message('std_msgs/String') is String


@pytest.mark.parametrize('name', CRAFTED)
def test_crafted_names_are_refused_without_an_import(name, evil_package):
    before = set(sys.modules)
    with pytest.raises(TypeRefused) as err:
        get_message(name)
    assert str(err.value)
    assert not evil_package.exists()
    assert set(sys.modules) - before == set()


def test_the_marker_would_show_an_import(evil_package):
    importlib.import_module('evil_pkg.msg')     # what the old lookup did with the name
    assert evil_package.exists()


def test_crafted_mcap_topics_skipped_with_reasons(tmp_path, evil_package):
    path = tmp_path / 'crafted.mcap'
    write_crafted_mcap(path, CRAFTED)
    _, plans, _ = load_plan(str(path), TopicFilter('.*', ''))
    resolved, refused = {}, {}
    for topic, plan in plans.items():
        try:
            resolved[topic] = get_message(plan.type)
        except TypeRefused as exc:
            refused[topic] = str(exc)
    assert list(resolved) == ['/chat']
    assert len(refused) == len(CRAFTED)
    assert 'not a message type name' in refused['/crafted1']          # os/msg/system
    assert "'os' is not an installed ROS interface package" in refused['/crafted2']
    assert "declares no message 'Nope'" in refused['/crafted4']
    assert not evil_package.exists()


def test_actuator_topics_and_controller_evidence():
    assert is_actuator_topic('/hcs/servo/command') and is_actuator_topic('/hcs/safety/estop')
    assert is_actuator_topic('/hcs/controller/set_mode/_service_event')
    assert not is_actuator_topic('/hcs/controller/status') and not is_actuator_topic('/hcs/servo/status')
    assert controller_evidence([('player', '/'), ('servo_driver', '/')],
                               {'/hcs/servo/command': ['/player']}, [], '/player') == ''
    assert 'node /controller' in controller_evidence([('controller', '/')], {}, [], '/player')
    assert 'publishes /hcs/servo/command' in controller_evidence(
        [], {'/hcs/servo/command': ['/player', '/single_process']}, [], '/player')
    assert 'set_mode' in controller_evidence([], {}, ['/hcs/controller/set_mode'], '/player')
