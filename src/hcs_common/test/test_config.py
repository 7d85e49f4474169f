import math

import pytest

from hcs_common.config import ConfigError, Field, Schema, load_yaml, positive

SCHEMA = Schema({
    'payload': Schema({'mass_kg': positive(), 'count': Field(int, min=1)}),
    'gravity_mps2': Field(float, default=9.81),
    'mode': Field(str, choices=('a', 'b')),
})


def write(tmp_path, text):
    p = tmp_path / 'x.yaml'
    p.write_text(text)
    return p


def test_valid(tmp_path):
    p = write(tmp_path, 'payload: {mass_kg: 30000, count: 1}\nmode: a\n')
    cfg = SCHEMA.validate(load_yaml(p), p)
    assert cfg['payload']['mass_kg'] == 30000.0 and cfg['gravity_mps2'] == 9.81


@pytest.mark.parametrize('text,key,problem', [
    ('payload: {count: 1}\nmode: a\n', 'payload.mass_kg', 'missing key'),
    ('payload: {mass_t: 30, count: 1}\nmode: a\n', 'payload.mass_t', 'unknown key'),
    ('payload: {mass_kg: "30 t", count: 1}\nmode: a\n', 'payload.mass_kg', 'expected float'),
    ('payload: {mass_kg: -1, count: 1}\nmode: a\n', 'payload.mass_kg', 'must be >'),
    ('payload: {mass_kg: .nan, count: 1}\nmode: a\n', 'payload.mass_kg', 'finite'),
    ('payload: {mass_kg: 1, count: 1}\nmode: c\n', 'mode', 'one of'),
])
def test_errors_name_file_and_key(tmp_path, text, key, problem):
    p = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        SCHEMA.validate(load_yaml(p), p)
    assert e.value.key == key and problem in str(e.value) and 'x.yaml' in str(e.value)


def test_corrupt_yaml(tmp_path):
    p = write(tmp_path, 'a: [1, 2\nb: 3\n')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_yaml(p)
    with pytest.raises(ConfigError, match='cannot read'):
        load_yaml(tmp_path / 'missing.yaml')


# ------------------------------------------------------------------ the one check
import numpy as np  # noqa: E402

from hcs_common.config import (check_value, load_params_file, param,  # noqa: E402
                               suggestion)


@pytest.mark.parametrize('spec,value,problem', [
    (Field(float), 'fast', 'expected float, got str'),
    (Field(float), True, 'got a boolean'),
    (Field(float), math.inf, 'must be finite'),
    (Field(float), math.nan, 'must be finite'),
    (Field(float, min=0.0), -0.5, 'must be >= 0.0'),
    (Field(float, min=0.0, min_exclusive=True), 0.0, 'must be > 0.0'),
    (Field(float, max=1.0), 1.5, 'must be <= 1.0'),
    (Field(float, max=1.0, max_exclusive=True), 1.0, 'must be < 1.0'),
    (Field(int, min=2), 1, 'must be >= 2'),
    (Field(int), 2.5, 'expected int, got float'),
    (Field(str, choices=('a', 'b')), 'c', "must be one of ['a', 'b']"),
    (Field(list, check=lambda v: None if len(v) == 3 else 'expected 3 numbers'), [1, 2], 'expected 3 numbers'),
    (param('kp', 'double', 'gain', 0.0, 50.0), None, 'expected float, got NoneType'),
])
def test_every_error_of_check_value_names_the_file_and_the_key(spec, value, problem):
    with pytest.raises(ConfigError) as e:
        check_value(value, spec, 'cfg.yaml', 'section.key')
    assert e.value.key == 'section.key' and e.value.source == 'cfg.yaml'
    assert problem in e.value.problem
    assert str(e.value).startswith('cfg.yaml: section.key: ')


def test_a_parameter_field_names_itself_when_no_key_is_given():
    with pytest.raises(ConfigError) as e:
        check_value(-1.0, param('kp', 'double', 'gain', 0.0, 50.0))
    assert e.value.key == 'kp' and 'kp: must be >= 0.0' in str(e.value)


def test_check_value_converts_numbers_to_the_asked_kind():
    assert check_value(3, Field(float)) == 3.0 and isinstance(check_value(3, Field(float)), float)
    assert type(check_value(np.int64(4), Field(int))) is int
    assert type(check_value(np.float32(0.5), Field(float))) is float
    assert check_value(np.int64(2), Field(float, min=0.0)) == 2.0


def test_parameter_kinds_by_their_ros_names():
    f = param('loop_rate_hz', 'double', 'control loop rate', 10.0, 2000.0, unit='Hz')
    assert f.kind is float and f.kind_name == 'double' and not f.dynamic
    assert '[Hz]' in f.description
    g = param('executor', 'string', 'which executor', choices=('events', 'single'))
    assert g.kind is str and '(events | single)' in g.description
    with pytest.raises(ValueError, match='kind must be one of'):
        param('x', 'float', 'a typo in the kind')


def test_an_unknown_key_suggests_the_near_miss(tmp_path):
    p = write(tmp_path, 'payload: {mass_kgs: 1, count: 1}\nmode: a\n')
    with pytest.raises(ConfigError) as e:
        SCHEMA.validate(load_yaml(p), p)
    assert e.value.key == 'payload.mass_kgs' and "did you mean 'mass_kg'" in str(e.value)
    assert suggestion('feedforward_gian', ['feedforward_gain', 'kp']) == " (did you mean 'feedforward_gain'?)"
    assert suggestion('zzz', ['kp']) == ''


# ------------------------------------------------------------------ ROS params files
def test_a_params_file_reads_as_rcl_reads_it(tmp_path):
    p = write(tmp_path, 'controller:\n  ros__parameters:\n    kp: 0.1\n    limits: {max_m: 2.0}\n'
                        '    names: [a, b]\n/**:\n  ros__parameters:\n    can_channel: vcan0\n')
    assert load_params_file(p) == {'controller': {'kp': 0.1, 'limits.max_m': 2.0, 'names': ['a', 'b']},
                                   '/**': {'can_channel': 'vcan0'}}


@pytest.mark.parametrize('text,key,problem', [
    ('controller:\n  ros__parameters:\n    kp: [1, 2\n', None, 'not valid YAML at line'),
    ('- controller\n- tuner\n', None, 'expected a mapping at the top level, got list'),
    ('controller:\n  kp: 0.1\n', 'controller', 'expected `controller: ros__parameters:`'),
    ('controller: 3\n', 'controller', 'ros__parameters'),
    ('controller:\n  ros__parameters: {kp: 1}\n  extra: 2\n', 'controller.extra', 'unexpected key'),
    ('controller:\n  ros__parameters: [1, 2]\n', 'controller.ros__parameters', 'expected a mapping of parameters'),
    ('controller:\n  ros__parameters:\n    kp:\n', 'controller.ros__parameters.kp', 'no value'),
    ('controller:\n  ros__parameters:\n    v: [1, a]\n', 'controller.ros__parameters.v', 'one scalar type'),
    ('controller:\n  ros__parameters:\n    v: []\n', 'controller.ros__parameters.v', 'non-empty'),
    ('1: {ros__parameters: {kp: 1}}\n', '1', 'must be a string'),
])
def test_a_malformed_params_file_is_one_error_naming_file_and_key(tmp_path, text, key, problem):
    p = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_params_file(p)
    assert e.value.key == key and problem in str(e.value) and 'x.yaml' in str(e.value)
    assert '\n' not in str(e.value)


# the data files of config/ that are not node parameter files, each with its own loader
DATA_FILES = ('plant.yaml', 'can_server.yaml', 'sensors.yaml')


def test_every_shipped_params_file_is_well_formed():
    from hcs_common.paths import config_dir
    files = [f for f in sorted(config_dir().glob('*.yaml')) if f.name not in DATA_FILES]
    assert len(files) >= 10
    for f in files:
        assert load_params_file(f), f


def test_the_data_files_load_with_their_own_loaders():
    from hcs_common.paths import config_dir
    from hcs_plant_sim.params import load_plant_params
    from hcs_plant_sim.sensor_models import load_profiles
    assert {f.name for f in config_dir().glob('*.yaml')} >= set(DATA_FILES)
    assert load_plant_params()
    assert load_profiles()
    assert load_yaml(config_dir() / 'can_server.yaml')
