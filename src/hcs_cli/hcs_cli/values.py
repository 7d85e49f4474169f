"""Parameter values typed on the command line (ROS-free).

Parsed as YAML the way `ros2 param set` parses them (`0.2` double, `3` integer, `true`
bool, `[1.0, 2.0]` double array, anything else a string), with `nan`, `inf` and
`-inf` read as doubles (YAML 1.1 spells them `.nan`, `.inf`). The type numbers are
rcl_interfaces/msg/ParameterType's.
"""
from __future__ import annotations

import math

import yaml

from hcs_cli.msg_yaml import special_float

NOT_SET, BOOL, INTEGER, DOUBLE, STRING, BYTE_ARRAY, BOOL_ARRAY, INTEGER_ARRAY, \
    DOUBLE_ARRAY, STRING_ARRAY = range(10)
TYPE_NAMES = {NOT_SET: 'not set', BOOL: 'bool', INTEGER: 'integer', DOUBLE: 'double',
              STRING: 'string', BYTE_ARRAY: 'byte array', BOOL_ARRAY: 'bool array',
              INTEGER_ARRAY: 'integer array', DOUBLE_ARRAY: 'double array',
              STRING_ARRAY: 'string array'}
_GET_LABEL = {BOOL: 'Boolean', INTEGER: 'Integer', DOUBLE: 'Double', STRING: 'String',
              BYTE_ARRAY: 'Byte values', BOOL_ARRAY: 'Boolean values',
              INTEGER_ARRAY: 'Integer values', DOUBLE_ARRAY: 'Double values',
              STRING_ARRAY: 'String values'}


def _scalar(v) -> tuple[int, object]:
    if isinstance(v, bool):
        return BOOL, v
    if isinstance(v, int):
        return INTEGER, v
    if isinstance(v, float):
        return DOUBLE, v
    if isinstance(v, str):
        number = special_float(v)
        return (DOUBLE, number) if number is not None else (STRING, v)
    return STRING, None


def parse_value(text: str) -> tuple[int, object]:
    """(ParameterType, value) of a command-line value."""
    number = special_float(text)
    if number is not None:
        return DOUBLE, number
    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError:
        return STRING, text
    return from_python(v, text)


def from_python(v, text: str | None = None) -> tuple[int, object]:
    """(ParameterType, value) of a YAML-loaded value (param load files, parse_value)."""
    if isinstance(v, list):
        kinds = [_scalar(x) for x in v]
        types = {t for t, _ in kinds}
        if not v:
            return STRING_ARRAY, []
        if types == {BOOL}:
            return BOOL_ARRAY, [x for _, x in kinds]
        if types == {INTEGER}:
            return INTEGER_ARRAY, [x for _, x in kinds]
        if types <= {INTEGER, DOUBLE}:
            return DOUBLE_ARRAY, [float(x) for _, x in kinds]
        if types == {STRING}:
            return STRING_ARRAY, [x for _, x in kinds]
        return STRING, text if text is not None else str(v)
    t, x = _scalar(v)
    if x is None:
        return STRING, text if text is not None else str(v)
    return t, x


def coerce(name: str, declared: int, parsed: tuple[int, object]) -> tuple[int, object]:
    """The value as the node declared the parameter: an integer where a double is
    declared becomes a double (so `kp 1` works). ValueError naming the parameter when
    the types cannot match."""
    t, v = parsed
    if declared in (NOT_SET, t):
        return t, v
    if declared == DOUBLE and t == INTEGER:
        return DOUBLE, float(v)
    if declared == DOUBLE_ARRAY and t == INTEGER_ARRAY:
        return DOUBLE_ARRAY, [float(x) for x in v]
    if declared in (BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY) and t == STRING_ARRAY and not v:
        return declared, []
    raise ValueError(f'{name}: {_show(v)} is {_article(TYPE_NAMES[t])}, the parameter is '
                     f'{_article(TYPE_NAMES[declared])}')


def _article(type_name: str) -> str:
    return ('an ' if type_name[0] in 'aeiou' else 'a ') + type_name


def _show(v) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return repr(v)


def get_text(t: int, v) -> str:
    """What `ros2 param get` prints: `Double value is: 0.2`."""
    if t == NOT_SET:
        return 'Parameter not set.'
    label = _GET_LABEL[t]
    if t >= BYTE_ARRAY:
        return f'{label} are: {list(v)}'
    return f'{label} value is: {v}'
