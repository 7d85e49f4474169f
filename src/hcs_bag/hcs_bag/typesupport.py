"""Resolve ``pkg/msg/Type`` to its Python message class (what
rosidl_runtime_py.utilities.get_message does; that package is not among the wheels here).

A type name comes from outside: an MCAP schema name, or a topic type another process
announces on the graph. Only a well-formed name of a type an installed ROS interface
package declares reaches ``importlib``: ``pkg`` lower-case letters, digits and ``_``
(a ROS package name), ``msg``, ``Type`` an upper-case-initial identifier, and ``pkg``
listed in the ament index's ``rosidl_interfaces`` resource with ``msg/Type.msg`` or
``msg/Type.idl`` (or shipping ``share/pkg/msg/Type.msg``). Anything else is a
LookupError naming the type and the reason; no module is imported for it.
"""
from __future__ import annotations

import importlib
import os
import re
from functools import lru_cache

_PACKAGE_RE = re.compile(r'[a-z][a-z0-9_]*\Z')
_TYPE_RE = re.compile(r'[A-Z][A-Za-z0-9]*\Z')


class TypeRefused(LookupError):
    """A type name that is malformed or not declared by an installed interface package."""


def parse_type_name(type_str: str) -> tuple[str, str]:
    """(package, Type) of ``pkg/msg/Type`` or ``pkg/Type``; TypeRefused when malformed."""
    if not isinstance(type_str, str) or len(type_str) > 256:
        raise TypeRefused(f'not a message type name: {str(type_str)[:80]!r}')
    parts = type_str.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or parts[1] != 'msg' or not _PACKAGE_RE.match(parts[0]) \
            or not _TYPE_RE.match(parts[2]):
        raise TypeRefused(f'not a message type name: {type_str!r} (expected pkg/msg/Type: '
                          f'pkg lower-case [a-z0-9_], Type an identifier starting upper-case)')
    return parts[0], parts[2]


@lru_cache(maxsize=None)
def _declared_types(package: str) -> frozenset[str] | None:
    """Message type names the installed interface package declares, None when the
    package is not an installed ROS interface package."""
    from ament_index_python import get_resource, has_resource
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    names: set[str] = set()
    if has_resource('rosidl_interfaces', package):
        text, _ = get_resource('rosidl_interfaces', package)
        for line in text.splitlines():
            kind, _, file = line.strip().partition('/')
            stem, ext = os.path.splitext(file)
            if kind == 'msg' and ext in ('.msg', '.idl'):
                names.add(stem)
    try:
        msg_dir = os.path.join(get_package_share_directory(package), 'msg')
    except PackageNotFoundError:
        msg_dir = None
    if msg_dir and os.path.isdir(msg_dir):
        names.update(f[:-4] for f in os.listdir(msg_dir) if f.endswith('.msg'))
    if not names and not has_resource('rosidl_interfaces', package):
        return None
    return frozenset(names)


def check_type_name(type_str: str) -> tuple[str, str]:
    """(package, Type) when the name is well-formed and an installed interface package
    declares it; TypeRefused naming the reason otherwise."""
    package, name = parse_type_name(type_str)
    declared = _declared_types(package)
    if declared is None:
        raise TypeRefused(f'{type_str}: {package!r} is not an installed ROS interface package '
                          f'(not in the ament index rosidl_interfaces resource)')
    if name not in declared:
        raise TypeRefused(f'{type_str}: package {package!r} declares no message {name!r}')
    return package, name


def get_message(type_str: str):
    """The message class of ``pkg/msg/Type``; raises LookupError naming the type
    (TypeRefused for a name not declared by an installed interface package)."""
    package, name = check_type_name(type_str)
    try:
        from rosidl_runtime_py.utilities import get_message as _gm  # full ROS 2 installs
        return _gm(f'{package}/msg/{name}')
    except ImportError:
        pass
    except (AttributeError, ModuleNotFoundError, ValueError) as exc:
        raise LookupError(f'{type_str}: {exc}') from None
    try:
        module = importlib.import_module(f'{package}.msg')
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise LookupError(f'{type_str} is not installed: {exc}') from None
