"""Strict YAML loading for hcs configuration files.

Every key carries its unit in its name (`mass_kg`, `drum_radius_m`), so a wrong
unit shows up as an unknown key. Errors name the file and the dotted key path.
"""
from __future__ import annotations

import math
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


@dataclass
class Field:
    """One expected key: its type, bounds and default (no default = required)."""

    kind: type | tuple = float
    min: float | None = None
    max: float | None = None
    default: Any = _MISSING
    choices: tuple | None = None
    min_exclusive: bool = False
    check: Callable[[Any], str | None] | None = None
    doc: str = ''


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
                                  f'unknown key (expected one of: {", ".join(self.fields)})')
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
    kinds = spec.kind if isinstance(spec.kind, tuple) else (spec.kind,)
    if float in kinds and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if isinstance(value, bool) and bool not in kinds:
        raise ConfigError(source, path, f'expected {_kind_name(kinds)}, got a boolean')
    if not isinstance(value, kinds):
        hint = ''
        if isinstance(value, str) and float in kinds:
            hint = ' (write a plain number in the unit the key name carries)'
        raise ConfigError(source, path,
                          f'expected {_kind_name(kinds)}, got {type(value).__name__} {value!r}{hint}')
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(source, path, f'must be finite, got {value}')
        if spec.min is not None and (value < spec.min or (spec.min_exclusive and value <= spec.min)):
            op = '>' if spec.min_exclusive else '>='
            raise ConfigError(source, path, f'must be {op} {spec.min}, got {value}')
        if spec.max is not None and value > spec.max:
            raise ConfigError(source, path, f'must be <= {spec.max}, got {value}')
    if isinstance(value, int) and not isinstance(value, bool):
        if spec.min is not None and value < spec.min:
            raise ConfigError(source, path, f'must be >= {spec.min}, got {value}')
        if spec.max is not None and value > spec.max:
            raise ConfigError(source, path, f'must be <= {spec.max}, got {value}')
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
