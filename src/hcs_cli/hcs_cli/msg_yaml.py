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
        # a `byte` field is bytes of length 1 in rosidl Python: its number
        return value[0] if len(value) == 1 else list(value)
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


_INT_RANGES = {f'{sign}int{bits}': ((-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if sign == ''
                                     else (0, (1 << bits) - 1))
               for sign in ('', 'u') for bits in (8, 16, 32, 64)}
_INT_RANGES.update({'char': (0, 255), 'octet': (0, 255)})
_FLOATS = {'float': 3.4028234663852886e38, 'double': 1.7976931348623157e308, 'long double': math.inf}


def _scalar(type_name: str, value, where: str):
    """`value` checked against the field type of get_fields_and_field_types() (the
    generated setters check only when ROS_PYTHON_CHECK_FIELDS=1); ValueError naming
    the field."""
    base = type_name.split('<', 1)[0]
    if base in _FLOATS:
        if isinstance(value, str):
            special = special_float(value)
            if special is not None:
                return special
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{where}: {value!r} is not a number (field type {type_name})')
        value = float(value)
        if math.isfinite(value) and abs(value) > _FLOATS[base]:
            raise ValueError(f'{where}: {value!r} is out of range for {type_name}')
        return value
    if base in _INT_RANGES:
        if isinstance(value, (bytes, bytearray)) and len(value) == 1:
            value = value[0]
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f'{where}: {value!r} is not an integer (field type {type_name})')
        lo, hi = _INT_RANGES[base]
        if not lo <= value <= hi:
            raise ValueError(f'{where}: {value} is out of range [{lo}, {hi}] for {type_name}')
        return bytes([value]) if base == 'octet' else value
    if base == 'boolean':
        if not isinstance(value, bool):
            raise ValueError(f'{where}: {value!r} is not true/false (field type boolean)')
        return value
    if base in ('string', 'wstring'):
        if not isinstance(value, str):
            raise ValueError(f'{where}: {value!r} is not a string (quote it in YAML)')
        bound = type_name.split('<', 1)[1].rstrip('>') if '<' in type_name else ''
        if bound.isdigit() and len(value) > int(bound):
            raise ValueError(f'{where}: string longer than {bound} characters')
        return value
    return value


def _element_type(type_name: str) -> tuple[str, int | None, bool]:
    """(element type, length bound, fixed) of 'sequence<T>', 'sequence<T, N>', 'T[N]';
    ('', None, False) for a non-array type."""
    if type_name.startswith('sequence<'):
        inner = type_name[len('sequence<'):-1]
        t, _, n = inner.partition(',')
        return t.strip(), int(n) if n.strip() else None, False
    if type_name.endswith(']') and '[' in type_name:
        t, _, n = type_name[:-1].rpartition('[')
        return t, int(n), True
    return '', None, False


def set_fields(msg, values, path: str = ''):
    """Fill `msg` from a mapping (YAML); returns msg. ValueError naming the field path
    for an unknown field or a value of the wrong type or range."""
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise ValueError(f"{path or type(msg).__name__}: expected a mapping of fields, "
                         f"got {values!r}")
    types = type(msg).get_fields_and_field_types()
    slots = dict(zip(types, type(msg).SLOT_TYPES))
    for key, value in values.items():
        where = f'{path}.{key}' if path else str(key)
        if key not in slots:
            raise ValueError(f"{where}: no such field in {type(msg).__name__}; "
                             f"fields: {', '.join(types)}")
        current = getattr(msg, key)
        if is_message(current):
            set_fields(current, value, where)
            continue
        element, bound, fixed = _element_type(types[key])
        if element:
            if not isinstance(value, list):
                raise ValueError(f'{where}: expected a list ({types[key]}), got {value!r}')
            if fixed and len(value) != bound:
                raise ValueError(f'{where}: {len(value)} items, {types[key]} holds exactly {bound}')
            if bound is not None and not fixed and len(value) > bound:
                raise ValueError(f'{where}: {len(value)} items, {types[key]} holds at most {bound}')
            value_type = slots[key].value_type
            if hasattr(value_type, 'namespaces'):
                cls = _class_of(value_type)
                value = [set_fields(cls(), v, f'{where}[{i}]') for i, v in enumerate(value)]
            else:
                value = [_scalar(element, v, f'{where}[{i}]') for i, v in enumerate(value)]
                if element == 'octet':
                    value = [b[0] for b in value]   # array.array / bytes of the numbers
        else:
            value = _scalar(types[key], value, where)
        try:
            setattr(msg, key, value)
        except (AssertionError, TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f'{where}: {value!r} refused: {exc}') from None
    return msg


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


def parse_argument(text: str, what: str):
    """parse_yaml_values for a command-line argument: a malformed value is a usage error
    (one line naming `what`, exit 2)."""
    from hcs_cli.errors import Usage
    try:
        return parse_yaml_values(text, what)
    except ValueError as exc:
        raise Usage(str(exc)) from None
