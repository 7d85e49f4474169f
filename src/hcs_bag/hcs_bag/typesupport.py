"""Resolve ``pkg/msg/Type`` to its Python message class (what
rosidl_runtime_py.utilities.get_message does; that package is not among the wheels here)."""
from __future__ import annotations

import importlib


def get_message(type_str: str):
    """The message class of ``pkg/msg/Type``; raises LookupError naming the type."""
    parts = type_str.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise LookupError(f'not a message type name: {type_str!r}')
    try:
        from rosidl_runtime_py.utilities import get_message as _gm  # full ROS 2 installs
        return _gm('/'.join(parts))
    except ImportError:
        pass
    except (AttributeError, ModuleNotFoundError, ValueError) as exc:
        raise LookupError(f'{type_str}: {exc}') from None
    try:
        module = importlib.import_module(f'{parts[0]}.{parts[1]}')
        return getattr(module, parts[2])
    except (ImportError, AttributeError) as exc:
        raise LookupError(f'{type_str} is not installed: {exc}') from None
