"""hcs param list | get | set | dump | load (rclpy shell over values).

A set or load the node rejects prints the node's reason and exits 1: the
SetParametersResult is checked (ros2 reports success for some rejected updates).
"""
from __future__ import annotations

import math
from pathlib import Path

import yaml

from hcs_cli import values as V
from hcs_cli.errors import Failed, Usage
from hcs_cli.shell import Session

TIMEOUT_S = 10.0


class _Remote:
    """A node's parameter services."""

    def __init__(self, s: Session, node: str):
        from rclpy.parameter_client import AsyncParameterClient
        self.s = s
        name, ns = s.resolve_node(node)
        self.name = s.full_name(name, ns)
        self.client = AsyncParameterClient(s.node, self.name)
        if not s.spin_until(lambda: self.client.services_are_ready(), TIMEOUT_S):
            raise Failed(f'{self.name}: parameter services not offered within {TIMEOUT_S:g} s')

    def _wait(self, future, what: str):
        if not self.s.spin_until(future.done, TIMEOUT_S):
            raise Failed(f'{self.name}: no answer to {what} in {TIMEOUT_S:g} s')
        if future.exception() is not None:
            raise Failed(f'{self.name}: {what}: {future.exception()}')
        return future.result()

    def names(self) -> list[str]:
        return sorted(self._wait(self.client.list_parameters(), 'list_parameters').result.names)

    def known(self, names) -> None:
        have = set(self.names())
        for n in names:
            if n not in have:
                raise Usage(f"unknown parameter '{n}' of node {self.name}; parameters: "
                            f"{', '.join(sorted(have))}")

    def get(self, names) -> list[tuple[int, object]]:
        from rclpy.parameter import parameter_value_to_python
        res = self._wait(self.client.get_parameters(list(names)), 'get_parameters')
        return [(v.type, parameter_value_to_python(v)) for v in res.values]

    def types(self, names) -> dict[str, int]:
        res = self._wait(self.client.describe_parameters(list(names)), 'describe_parameters')
        return {d.name: (V.NOT_SET if d.dynamic_typing else d.type) for d in res.descriptors}


def _param(name: str, typed: tuple[int, object]):
    from rclpy.parameter import Parameter
    return Parameter(name, Parameter.Type(typed[0]), typed[1])


def param_list(args) -> int:
    with Session(args.spin_time) as s:
        r = _Remote(s, args.node)
        names = r.names()
        types = r.types(names) if args.param_type else {}
    for n in names:
        print(f'  {n}' + (f' (type: {V.TYPE_NAMES[types.get(n, 0)]})' if args.param_type else ''))
    return 0


def param_get(args) -> int:
    with Session(args.spin_time) as s:
        r = _Remote(s, args.node)
        r.known([args.name])
        t, v = r.get([args.name])[0]
    print(V.get_text(t, v))
    return 0


def param_set(args) -> int:
    with Session(args.spin_time) as s:
        r = _Remote(s, args.node)
        r.known([args.name])
        declared = r.types([args.name]).get(args.name, V.NOT_SET)
        try:
            typed = V.coerce(args.name, declared, V.parse_value(args.value))
        except ValueError as exc:
            raise Usage(str(exc)) from None
        res = r._wait(r.client.set_parameters([_param(args.name, typed)]), 'set_parameters')
        result = res.results[0]
        if not result.successful:
            raise Failed(f'Setting parameter failed: {result.reason or "no reason given"}')
        after = r.get([args.name])[0]
    if not _same(after[1], typed[1]):
        raise Failed(f'Setting parameter failed: node reported success but {args.name} is '
                     f'{after[1]!r}, not {typed[1]!r}')
    print('Set parameter successful')
    return 0


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def _nest(flat: dict) -> dict:
    out: dict = {}
    for name in sorted(flat):
        d = out
        parts = name.split('.')
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = flat[name]
    return out


def param_dump(args) -> int:
    with Session(args.spin_time) as s:
        r = _Remote(s, args.node)
        names = r.names()
        vals = r.get(names)
    doc = {r.name: {'ros__parameters': _nest({n: v for n, (_t, v) in zip(names, vals)})}}
    print(yaml.safe_dump(doc, default_flow_style=False, sort_keys=False), end='')
    return 0


def _flat(d: dict, prefix: str = '') -> dict:
    out = {}
    for k, v in d.items():
        name = f'{prefix}{k}'
        if isinstance(v, dict):
            out.update(_flat(v, name + '.'))
        else:
            out[name] = v
    return out


def params_of_file(path: str, node_full_name: str) -> dict:
    """{name: value} the params file holds for the node ('/**', 'name', '/ns/name'
    entries, in file order); Usage naming the file otherwise."""
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise Usage(f'{path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise Usage(f'{path}: not YAML: {exc}'.replace('\n', ' ')) from None
    if not isinstance(doc, dict):
        raise Usage(f'{path}: expected "node_name: {{ros__parameters: {{...}}}}"')
    short = node_full_name.rsplit('/', 1)[-1]
    found, out = False, {}
    for key, entry in doc.items():
        if str(key) not in ('/**', short, node_full_name, node_full_name.lstrip('/')):
            continue
        if not isinstance(entry, dict) or not isinstance(entry.get('ros__parameters'), dict):
            raise Usage(f'{path}: {key}: expected a ros__parameters mapping')
        found = True
        out.update(_flat(entry['ros__parameters']))
    if not found:
        raise Usage(f"{path}: no entry for node {node_full_name} (keys: "
                    f"{', '.join(map(str, doc))})")
    return out


def param_load(args) -> int:
    with Session(args.spin_time) as s:
        r = _Remote(s, args.node)
        wanted = params_of_file(args.file, r.name)
        names = r.names()
        for n in wanted:
            if n not in names:
                raise Usage(f"{args.file}: unknown parameter '{n}' of node {r.name}")
        declared = r.types(list(wanted))
        params = []
        for n, v in wanted.items():
            try:
                typed = V.coerce(n, declared.get(n, V.NOT_SET), V.from_python(v))
            except ValueError as exc:
                raise Usage(f'{args.file}: {exc}') from None
            params.append(_param(n, typed))
        res = r._wait(r.client.set_parameters_atomically(params), 'set_parameters_atomically')
        if not res.result.successful:
            raise Failed(f'Loading {args.file} failed, nothing changed: '
                         f'{res.result.reason or "no reason given"}')
    print(f'Set {len(params)} parameters of {r.name} from {args.file} (atomically)')
    return 0
