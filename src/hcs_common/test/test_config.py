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
