"""ROS messages as YAML and CSV, and messages filled from YAML (ROS-free).

What rosidl_runtime_py's message_to_yaml, message_to_csv and set_message_fields do
(that package is not among the wheels here). Works on any rosidl-generated Python
message by its `get_fields_and_field_types()` and `SLOT_TYPES`; nested messages,
sequences and arrays alike. Errors name the field path (`header.stamp.sec`).
"""
from __future__ import annotations

import array
import importlib
import math
from collections import OrderedDict

import yaml


def is_message(value) -> bool:
    return hasattr(type(value), 'get_fields_and_field_types') and hasattr(value, 'SLOT_TYPES')


def fields(msg) -> list[str]:
    return list(type(msg).get_fields_and_field_types().keys())


def _plain(value):
    if is_message(value):
        return to_dict(value)
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple, array.array)) or type(value).__module__ == 'numpy':
        if hasattr(value, 'tolist') and not isinstance(value, (list, tuple)):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            return value        # a numpy scalar turned plain by tolist()
        return [_plain(v) for v in value]
    return value


def to_dict(msg) -> OrderedDict:
    """The message as nested ordered dicts and lists of plain values, in field order."""
    return OrderedDict((name, _plain(getattr(msg, name))) for name in fields(msg))


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(OrderedDict, lambda d, data: d.represent_mapping(
    'tag:yaml.org,2002:map', data.items()))


def to_yaml(value) -> str:
    """YAML of a message (or of one of its field values) as `ros2 topic echo` prints it:
    block style, fields in order, sequences of scalars one item a line."""
    plain = to_dict(value) if is_message(value) else _plain(value)
    text = yaml.dump(plain, Dumper=_Dumper, default_flow_style=False, allow_unicode=True,
                     sort_keys=False, width=10_000)
    if not isinstance(plain, (dict, list)) and text.endswith('\n...\n'):
        text = text[:-len('...\n')]     # a bare scalar: no document end marker
    return text


def _flatten(value, out: list) -> None:
    if isinstance(value, dict):
        for v in value.values():
            _flatten(v, out)
    elif isinstance(value, list):
        for v in value:
            _flatten(v, out)
    else:
        out.append(value)


def _csv_text(v) -> str:
    if isinstance(v, bool):
        return 'True' if v else 'False'
    if isinstance(v, float):
        return repr(v)
    return str(v)


def to_csv(value) -> str:
    """One line: every leaf value in field order, comma-separated (ros2's --csv)."""
    out: list = []
    _flatten(to_dict(value) if is_message(value) else _plain(value), out)
    return ','.join(_csv_text(v) for v in out)


def csv_header(msg, prefix: str = '') -> str:
    """The dotted field names of `to_csv`'s columns (sequences: one column each)."""
    names: list[str] = []

    def walk(value, path):
        if is_message(value):
            for f in fields(value):
                walk(getattr(value, f), f'{path}.{f}' if path else f)
        elif isinstance(_plain(value), list):
            for i, v in enumerate(value):
                walk(v, f'{path}[{i}]')
        else:
            names.append(path)
    walk(msg, prefix)
    return ','.join(names)


def get_field(msg, path: str):
    """The value at dotted `path` (`header.stamp.sec`, `status.0.name`); KeyError
    naming the first part that does not exist and the fields there are."""
    value = msg
    done = []
    for part in path.split('.'):
        if is_message(value):
            if part not in fields(value):
                raise KeyError(f"field '{'.'.join(done + [part])}' does not exist; "
                               f"fields of {'.'.join(done) or type(msg).__name__}: "
                               f"{', '.join(fields(value))}")
            value = getattr(value, part)
        elif isinstance(_plain(value), list) and part.lstrip('-').isdigit():
            try:
                value = value[int(part)]
            except IndexError:
                raise KeyError(f"field '{'.'.join(done + [part])}': index out of range "
                               f"(length {len(value)})") from None
        else:
            raise KeyError(f"field '{'.'.join(done + [part])}' does not exist "
                           f"('{'.'.join(done)}' has no fields)")
        done.append(part)
    return value


def _class_of(namespaced_type):
    module = importlib.import_module('.'.join(namespaced_type.namespaces))
    return getattr(module, namespaced_type.name)


def set_fields(msg, values, path: str = ''):
    """Fill `msg` from a mapping (YAML); returns msg. ValueError naming the field path
    for an unknown field or a value of the wrong type or range."""
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise ValueError(f"{path or type(msg).__name__}: expected a mapping of fields, "
                         f"got {values!r}")
    names = fields(msg)
    slots = dict(zip(names, type(msg).SLOT_TYPES))
    for key, value in values.items():
        where = f'{path}.{key}' if path else str(key)
        if key not in slots:
            raise ValueError(f"{where}: no such field in {type(msg).__name__}; "
                             f"fields: {', '.join(names)}")
        current = getattr(msg, key)
        slot = slots[key]
        if is_message(current):
            set_fields(current, value, where)
            continue
        value_type = getattr(slot, 'value_type', None)
        if value_type is not None and hasattr(value_type, 'namespaces'):
            if not isinstance(value, list):
                raise ValueError(f'{where}: expected a list of {value_type.name}, got {value!r}')
            cls = _class_of(value_type)
            value = [set_fields(cls(), v, f'{where}[{i}]') for i, v in enumerate(value)]
        else:
            value = _coerce(current, value, where)
        try:
            setattr(msg, key, value)
        except (AssertionError, TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f'{where}: {value!r} refused: {exc}') from None
    return msg


def _coerce(current, value, where: str):
    """YAML's int for a float field, a list for an array field: what ros2 converts."""
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(current, float) and isinstance(value, str):
        number = special_float(value)
        if number is not None:
            return number
    if isinstance(_plain(current), list) and isinstance(value, list) and current is not None:
        sample = _plain(current)
        if sample and isinstance(sample[0], float):
            return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
        typecode = getattr(current, 'typecode', None)
        if typecode in ('f', 'd'):
            return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    if isinstance(current, (list, tuple, array.array)) and not isinstance(value, list):
        raise ValueError(f'{where}: expected a list, got {value!r}')
    return value


_SPECIAL = {'nan': math.nan, '+nan': math.nan, '-nan': math.nan, 'inf': math.inf,
            '+inf': math.inf, 'infinity': math.inf, '+infinity': math.inf,
            '-inf': -math.inf, '-infinity': -math.inf}


def special_float(text: str) -> float | None:
    """`nan`, `inf`, `-inf` (any case) as floats; None for anything else. YAML 1.1 only
    knows `.nan` and `.inf`, ros2 users type the short forms."""
    return _SPECIAL.get(text.strip().lower()) if isinstance(text, str) else None


def parse_yaml_values(text: str, what: str):
    """The mapping a `topic pub` / `service call` argument holds. ValueError naming
    `what` when it is not YAML or not a mapping."""
    try:
        values = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' (column {mark.column + 1})' if mark is not None else ''
        raise ValueError(f'{what}: not YAML{where}: {getattr(exc, "problem", exc)}') from None
    if values is None:
        values = {}
    if not isinstance(values, dict):
        raise ValueError(f"{what}: expected a YAML mapping like \"{{field: value}}\", got {text!r}")
    return values
