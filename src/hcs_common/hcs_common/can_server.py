"""The simulation's CAN bus across processes: python-can-remote's own server, tuned.

    python -m hcs_common.can_server [--rt-priority N] -H 127.0.0.1 -p PORT -i virtual -c NAME

All other arguments go to python-can-remote unchanged (always give -H 127.0.0.1: the
bus must not be reachable from off this machine). Two process settings first:
- GIL switch interval 0.2 ms instead of 5 ms: the server runs two threads per client,
  and a frame whose thread waits for the GIL would otherwise wait up to 5 ms per hop;
- SCHED_FIFO at --rt-priority (default: config/can_server.yaml), like the control-path
  nodes (hcs_common.realtime), 0 = time-shared.
Clients should open their bus with acceptance filters (CanCodec.acceptance_filters):
the server then forwards each client only the frames it reads.
"""
from __future__ import annotations

import sys

from hcs_common import paths
from hcs_common.config import ConfigError, load_yaml
from hcs_common.realtime import apply_to_process, check_priority

GIL_SWITCH_INTERVAL_S = 0.0002


def configured_priority() -> int:
    path = paths.config_dir() / 'can_server.yaml'
    doc = load_yaml(path)
    if 'realtime_priority' not in doc:
        raise ConfigError(str(path), 'realtime_priority', 'missing')
    try:
        return check_priority(doc['realtime_priority'])
    except ValueError as exc:
        raise ConfigError(str(path), 'realtime_priority', str(exc)) from None


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        if '--rt-priority' in args:
            i = args.index('--rt-priority')
            priority = check_priority(int(args[i + 1]))
            del args[i:i + 2]
        else:
            priority = configured_priority()
    except (ValueError, IndexError, ConfigError) as exc:
        print(f'[hcs] can_server: configuration error: {exc}', file=sys.stderr, flush=True)
        return 2
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    print(f'[hcs] can_server: scheduling {apply_to_process(priority)}', file=sys.stderr, flush=True)
    from can_remote.__main__ import main as remote_main
    sys.argv = ['can_remote'] + args
    remote_main()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
