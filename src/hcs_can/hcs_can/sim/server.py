"""The simulation's CAN bus across processes: python-can-remote's own server, tuned.

    python -m hcs_can.sim.server [--rt-priority N] -H 127.0.0.1 -p PORT -c NAME

All other arguments go to python-can-remote unchanged. The bus must not be reachable
from off this machine: -H 127.0.0.1 is put in front, and the host python-can-remote's
own parser reads from the whole command line must be a loopback address, else exit 2
(hcs_can.sim.server_guard, which also makes the server serve no files over HTTP and
refuse client-scheduled periodic sends). From config/can_server.yaml (see the reasons there): the bus
each client gets inside the server (`bus_interface`, default `filtered_virtual`:
hcs_can.sim.filtered_virtual; -i on the command line overrides), whether frames are
written to the receivers by the sender's thread (`direct_delivery`:
hcs_can.sim.direct_delivery), the GIL switch interval and the SCHED_FIFO priority
(hcs_common.realtime; --rt-priority N overrides, 0 = time-shared). Clients should open their bus with acceptance filters
(CanCodec.acceptance_filters): the server then queues each client only the frames it
reads.
"""
from __future__ import annotations

import argparse
import sys

from hcs_common import paths
from hcs_can.sim import direct_delivery as can_direct_delivery, server_guard
from hcs_common.config import ConfigError, load_yaml
from hcs_common.realtime import apply_to_process, check_priority, freeze_heap

SERVER_BUSES = ('filtered_virtual', 'virtual')  # in-process buses a relay can serve


def configured() -> dict:
    """realtime_priority, gil_switch_interval_s, bus_interface, direct_delivery from
    config/can_server.yaml, checked (ConfigError naming the key)."""
    path = paths.config_dir() / 'can_server.yaml'
    doc = load_yaml(path)
    for key in ('realtime_priority', 'gil_switch_interval_s', 'bus_interface', 'direct_delivery'):
        if key not in doc:
            raise ConfigError(str(path), key, 'missing')
    if doc['bus_interface'] not in SERVER_BUSES:
        raise ConfigError(str(path), 'bus_interface',
                          f"expected one of {', '.join(SERVER_BUSES)}, got {doc['bus_interface']!r}")
    if not isinstance(doc['direct_delivery'], bool):
        raise ConfigError(str(path), 'direct_delivery', f"expected true or false, got {doc['direct_delivery']!r}")
    try:
        prio = check_priority(doc['realtime_priority'])
    except ValueError as exc:
        raise ConfigError(str(path), 'realtime_priority', str(exc)) from None
    gil = doc['gil_switch_interval_s']
    if isinstance(gil, bool) or not isinstance(gil, (int, float)) or not 1e-5 <= gil <= 0.1:
        raise ConfigError(str(path), 'gil_switch_interval_s', f'expected 1e-5..0.1 s, got {gil!r}')
    return {'realtime_priority': prio, 'gil_switch_interval_s': float(gil),
            'bus_interface': doc['bus_interface'], 'direct_delivery': doc['direct_delivery']}


def own_args(args: list[str]) -> tuple[int | None, list[str]]:
    """(--rt-priority N or None, the arguments left for python-can-remote)."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument('--rt-priority', type=int, default=None)
    ns, rest = parser.parse_known_args(args)
    return ns.rt_priority, rest


def loopback_args(args: list[str]) -> list[str]:
    """The server's arguments with its host on loopback: -H 127.0.0.1 put in front when
    python-can-remote's parser finds no host option (its own default is 0.0.0.0); a host
    it would read that is not loopback is a ValueError (server_guard.HostRefused)."""
    args = list(args)
    if server_guard.parse_remote_args(args).host is None:
        args = ['-H', '127.0.0.1'] + args
    return args


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        rt_priority, args = own_args(args)
        args = loopback_args(args)
        parsed = server_guard.parse_remote_args(args)
        cfg = configured()
        priority = cfg['realtime_priority'] if rt_priority is None else check_priority(rt_priority)
        interface = parsed.interface
        if interface is None:
            interface = cfg['bus_interface']
            args += ['-i', interface]
    except (ValueError, ConfigError) as exc:
        print(f'[hcs] can_server: configuration error: {exc}', file=sys.stderr, flush=True)
        return 2
    sys.setswitchinterval(cfg['gil_switch_interval_s'])
    from can_remote.__main__ import main as remote_main  # binds parsed.host: loopback (checked)
    server_guard.install()   # loopback bind checked again, no files served, no periodic sends
    # direct delivery needs the bus's `deliver` hook: filtered_virtual only
    direct = cfg['direct_delivery'] and interface == 'filtered_virtual' and can_direct_delivery.install()
    print(f"[hcs] can_server: {interface} bus per client, {'direct' if direct else 'queued'} delivery, "
          f"host {parsed.host}", file=sys.stderr, flush=True)
    freeze_heap()  # a full collection of the start-up heap would hold every frame meanwhile
    print(f'[hcs] can_server: scheduling {apply_to_process(priority)}', file=sys.stderr, flush=True)
    sys.argv = ['can_remote'] + args  # the arguments parsed above: a loopback host
    remote_main()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
