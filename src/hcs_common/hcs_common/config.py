"""The one validation system of hcs: strict YAML loading and one spec type, `Field`.

A Field states what one key must hold: its type, unit, range, choices and meaning. The
same Fields check the plant and scenario files (nested in a `Schema`), the controller's
settings table, the GA and tuner configuration, and (through the rclpy adapter in
hcs_common.ros_helpers) every node's parameters, at start-up and on every update.
`check_value` is the one check; a failure is a ConfigError naming the file (when known)
and the key. Values live in config/*.yaml only: a node parameter has no default in code.

Every key carries its unit in its name (`mass_kg`, `drum_radius_m`), so a wrong unit
shows up as an unknown key. ROS-free.
"""
from __future__ import annotations

import difflib
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import yaml


class ConfigError(ValueError):
    """A configuration file is missing, unreadable or invalid (names file and key)."""

    def __init__(self, source: str | Path | None, key: str | None, problem: str):
        self.source = str(source) if source is not None else '<memory>'
        self.key = key
        self.problem = problem
        where = f'{self.source}: {key}' if key else self.source
        super().__init__(f'{where}: {problem}')


def load_yaml(path: str | Path) -> dict:
    """Read a YAML mapping; a missing, corrupt or non-mapping file is a ConfigError."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(p, None, f'cannot read file ({exc.strerror or exc})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        at = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        raise ConfigError(p, None, f'not valid YAML{at}: {getattr(exc, "problem", exc)}') from None
    if not isinstance(data, dict):
        raise ConfigError(p, None, f'expected a mapping at the top level, got {type(data).__name__}')
    return data


_MISSING = object()

# kinds by their ROS parameter-type names (the node parameter tables use these)
_KINDS = {'double': float, 'int': int, 'bool': bool, 'string': str}


@dataclass
class Field:
    """One expected key: type, unit, range, choices, meaning.

    kind: a Python type (or a tuple of them), or 'double' | 'int' | 'bool' | 'string'.
    min/max bound numbers (min_exclusive/max_exclusive make them strict); choices lists
    the accepted values; check(value) returns a problem text or None. default (file
    schemas only: scenario keys that may be left out) makes a key optional; node
    parameters never have one. name, dynamic (may change at run time) and scope are
    used by the parameter tables (`param`)."""

    kind: type | tuple | str = float
    min: float | None = None
    max: float | None = None
    default: Any = _MISSING
    choices: tuple | None = None
    min_exclusive: bool = False
    check: Callable[[Any], str | None] | None = None
    doc: str = ''
    unit: str = ''
    max_exclusive: bool = False
    name: str = ''
    dynamic: bool = False
    scope: str = ''

    def __post_init__(self):
        if isinstance(self.kind, str):
            if self.kind not in _KINDS:
                raise ValueError(f'Field {self.name}: kind must be one of {", ".join(_KINDS)}, '
                                 f'got {self.kind!r}')
            self.kind = _KINDS[self.kind]
        if self.choices is not None:
            self.choices = tuple(self.choices)

    @property
    def kind_name(self) -> str:
        """The ROS parameter-type name of a scalar kind ('double', 'int', 'bool', 'string')."""
        for name, kind in _KINDS.items():
            if self.kind is kind:
                return name
        raise ValueError(f'{self.name}: {self.kind!r} is not a parameter type')

    @property
    def description(self) -> str:
        """doc, then the unit and the choices (the text a parameter descriptor shows)."""
        parts = [self.doc]
        if self.unit:
            parts.append(f'[{self.unit}]')
        if self.choices:
            parts.append('(' + ' | '.join(str(c) for c in self.choices) + ')')
        return ' '.join(p for p in parts if p)


def param(name: str, kind: str, doc: str, min: float | None = None, max: float | None = None,
          **kw) -> Field:
    """A node parameter: a named Field (its value comes from the node's YAML)."""
    return Field(kind, min=min, max=max, doc=doc, name=name, **kw)


@dataclass
class Schema:
    """A mapping of key -> Field (or nested Schema). Unknown keys are rejected."""

    fields: Mapping[str, 'Field | Schema']
    allow_extra: bool = False
    doc: str = ''
    optional: bool = False
    extra: dict = field(default_factory=dict)

    def validate(self, data: Any, source=None, prefix: str = '') -> dict:
        if not isinstance(data, dict):
            raise ConfigError(source, prefix or None,
                              f'expected a mapping, got {type(data).__name__}')
        out: dict = {}
        for key in data:
            if key not in self.fields and not self.allow_extra:
                raise ConfigError(source, _join(prefix, key),
                                  f'unknown key{suggestion(str(key), self.fields)} (expected one of: '
                                  f'{", ".join(self.fields)})')
        for key, spec in self.fields.items():
            path = _join(prefix, key)
            if key not in data:
                if isinstance(spec, Schema):
                    if spec.optional:
                        continue
                    raise ConfigError(source, path, 'missing section')
                if spec.default is _MISSING:
                    raise ConfigError(source, path, 'missing key')
                out[key] = spec.default
                continue
            if isinstance(spec, Schema):
                out[key] = spec.validate(data[key], source, path)
            else:
                out[key] = check_value(data[key], spec, source, path)
        if self.allow_extra:
            for key in data:
                if key not in out:
                    out[key] = data[key]
        return out


def _join(prefix: str, key: str) -> str:
    return f'{prefix}.{key}' if prefix else str(key)


def check_value(value: Any, spec: Field, source=None, path: str | None = None) -> Any:
    """The value if `spec` accepts it (an int becomes a float where a float is asked);
    else a ConfigError naming `source` (the file, when known) and `path` (the key)."""
    path = path or spec.name or None
    kinds = spec.kind if isinstance(spec.kind, tuple) else (spec.kind,)
    if isinstance(value, bool) and bool not in kinds:
        raise ConfigError(source, path, f'expected {_kind_name(kinds)}, got a boolean')
    if not isinstance(value, bool):
        if float in kinds and isinstance(value, numbers.Real) and not isinstance(value, float):
            value = float(value)
        elif int in kinds and isinstance(value, numbers.Integral) and not isinstance(value, int):
            value = int(value)
    if not isinstance(value, kinds):
        hint = ''
        if isinstance(value, str) and float in kinds:
            hint = ' (write a plain number in the unit the key name carries)'
        raise ConfigError(source, path,
                          f'expected {_kind_name(kinds)}, got {type(value).__name__} {value!r}{hint}')
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(source, path, f'must be finite, got {value}')
        if spec.min is not None and (value < spec.min or (spec.min_exclusive and value <= spec.min)):
            op = '>' if spec.min_exclusive else '>='
            raise ConfigError(source, path, f'must be {op} {spec.min}, got {value}')
        if spec.max is not None and (value > spec.max or (spec.max_exclusive and value >= spec.max)):
            op = '<' if spec.max_exclusive else '<='
            raise ConfigError(source, path, f'must be {op} {spec.max}, got {value}')
    if spec.choices is not None and value not in spec.choices:
        raise ConfigError(source, path, f'must be one of {list(spec.choices)}, got {value!r}')
    if spec.check is not None:
        problem = spec.check(value)
        if problem:
            raise ConfigError(source, path, problem)
    return value


def _kind_name(kinds: tuple) -> str:
    return ' or '.join(k.__name__ for k in kinds)


def positive(**kw) -> Field:
    """A finite float > 0."""
    return Field(float, min=0.0, min_exclusive=True, **kw)


def non_negative(**kw) -> Field:
    return Field(float, min=0.0, **kw)


def load_and_validate(path: str | Path, schema: Schema, section: str | None = None) -> dict:
    data = load_yaml(path)
    if section is not None:
        if section not in data:
            raise ConfigError(path, section, 'missing section')
        return schema.validate(data[section], path, section)
    return schema.validate(data, path)


# ---------------------------------------------------------------- ROS params files
PARAMS_KEY = 'ros__parameters'


def load_params_file(path: str | Path) -> dict[str, dict]:
    """A ROS params file, checked for what rcl would refuse: {section: {param: value}}.

    The top level maps node names (or wildcards such as `/**`) to `ros__parameters:`
    mappings; nested mappings inside become dotted names (as rcl reads them). A syntax
    error, another shape, an empty value or a mixed-type list is a ConfigError naming the
    file and the key."""
    data = load_yaml(path)
    out: dict[str, dict] = {}
    for node, section in data.items():
        if not isinstance(node, str):
            raise ConfigError(path, str(node), 'a node name must be a string')
        if not isinstance(section, dict) or PARAMS_KEY not in section:
            raise ConfigError(path, node, f'expected `{node}: {PARAMS_KEY}:` with the '
                              'parameters below it')
        extra = [k for k in section if k != PARAMS_KEY]
        if extra:
            raise ConfigError(path, f'{node}.{extra[0]}', f'unexpected key beside {PARAMS_KEY}')
        params = section[PARAMS_KEY]
        if not isinstance(params, dict):
            raise ConfigError(path, f'{node}.{PARAMS_KEY}',
                              f'expected a mapping of parameters, got {type(params).__name__}')
        flat: dict = {}
        _flatten(params, '', flat, path, f'{node}.{PARAMS_KEY}')
        out[node] = flat
    return out


def _flatten(params: dict, prefix: str, out: dict, path, where: str) -> None:
    for key, value in params.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            _flatten(value, f'{name}.', out, path, where)
            continue
        if value is None:
            raise ConfigError(path, f'{where}.{name}', 'no value')
        if isinstance(value, list):
            kinds = {bool if isinstance(v, bool) else float if isinstance(v, float) else type(v)
                     for v in value}
            if not value or len(kinds) != 1 or not kinds <= {bool, int, float, str}:
                raise ConfigError(path, f'{where}.{name}',
                                  'a list must be non-empty and hold one scalar type')
        out[name] = value


def suggestion(name: str, known) -> str:
    """' (did you mean 'x'?)' for a near miss among `known`, else ''."""
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ''
