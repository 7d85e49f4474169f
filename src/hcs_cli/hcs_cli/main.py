"""`hcs`: one command whose verbs and flags mirror ros2cli.

    hcs run PKG EXE [--ros-args ...]
    hcs node list | info NODE
    hcs topic list [-t] | echo TOPIC | hz TOPIC | info TOPIC [-v] | pub TOPIC TYPE YAML
    hcs param list|dump NODE | get NODE NAME | set NODE NAME VALUE | load NODE FILE
    hcs service list [-t] | call NAME TYPE YAML
    hcs bag info|play|record|recover|report ...
    hcs mode arm|compensate|hold|stop|reset|idle
    hcs completion bash

Exit codes: 0 ok, 1 failed or refused, 2 usage or unknown topic/node/parameter/type.
Graph verbs use the caller's environment (scripts/env.sh: ROS_DOMAIN_ID, LOCALHOST
discovery). rclpy is imported only by the verbs that talk to the graph.
"""
from __future__ import annotations

import argparse
import os
import sys

from hcs_cli.errors import CliError

DEFAULT_SPIN_TIME_S = float(os.environ.get('HCS_SPIN_TIME', '5.0'))


def _float_pos(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f'{text} is not > 0')
    return v


def _int_pos(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if v < 1:
        raise argparse.ArgumentTypeError(f'{text} is not >= 1')
    return v


def _graph_parent() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument('--spin-time', type=_float_pos, default=DEFAULT_SPIN_TIME_S, metavar='S',
                   help='seconds to wait for discovery before a name is called unknown '
                        f'(default {DEFAULT_SPIN_TIME_S:g}, env HCS_SPIN_TIME)')
    p.add_argument('--no-daemon', action='store_true', help=argparse.SUPPRESS)  # ros2 habit; no daemon here
    return p


def build_parser() -> argparse.ArgumentParser:
    g = _graph_parent()
    ap = argparse.ArgumentParser(prog='hcs', description='hcs command line: verbs and flags '
                                 'as ros2cli has them. Exit codes: 0 ok, 1 failed or refused, '
                                 '2 usage or unknown name.')
    verbs = ap.add_subparsers(dest='verb', metavar='VERB', required=True)

    p = verbs.add_parser('run', help='run an executable of a package (install/lib/PKG/EXE)',
                         description='Run install/lib/PKG/EXE; everything after EXE is passed on '
                                     '(e.g. --ros-args --params-file config/controller.yaml).')
    p.add_argument('package', metavar='PKG')
    p.add_argument('executable', metavar='EXE')
    p.add_argument('argv', nargs=argparse.REMAINDER, help='arguments for the executable')
    p.set_defaults(func=_run)

    # node
    node = verbs.add_parser('node', help='nodes of the graph').add_subparsers(
        dest='sub', metavar='SUBVERB', required=True)
    p = node.add_parser('list', parents=[g], help='output a list of available nodes')
    p.set_defaults(func=_lazy('graph_verbs', 'node_list'))
    p = node.add_parser('info', parents=[g], help='output information about a node')
    p.add_argument('node', metavar='NODE')
    p.set_defaults(func=_lazy('graph_verbs', 'node_info'))

    # topic
    topic = verbs.add_parser('topic', help='topics of the graph').add_subparsers(
        dest='sub', metavar='SUBVERB', required=True)
    p = topic.add_parser('list', parents=[g], help='output a list of available topics')
    p.add_argument('-t', '--show-types', action='store_true', help='also the types')
    p.add_argument('--include-hidden-topics', action='store_true')
    p.set_defaults(func=_lazy('topic_verbs', 'topic_list'))
    p = topic.add_parser('echo', parents=[g], help='output messages from a topic (YAML or CSV)')
    p.add_argument('topic', metavar='TOPIC')
    p.add_argument('message_type', metavar='TYPE', nargs='?', help='type (default: the topic\'s)')
    p.add_argument('--once', action='store_true', help='print the first message and exit')
    p.add_argument('-n', '--times', dest='n', type=_int_pos, default=None, metavar='N',
                   help='print N messages and exit')
    p.add_argument('--csv', action='store_true', help='one comma-separated line per message')
    p.add_argument('--csv-header', action='store_true', help='with --csv: a first line of field names')
    p.add_argument('--field', metavar='a.b', help='only this (nested) field')
    p.add_argument('--timeout', type=_float_pos, default=None, metavar='S',
                   help='with --once/-n: fail (exit 1) if the messages do not come in S seconds')
    p.set_defaults(func=_lazy('topic_verbs', 'echo'), streaming=True)
    p = topic.add_parser('hz', parents=[g], help='print the average publishing rate')
    p.add_argument('topic', metavar='TOPIC')
    p.add_argument('-w', '--window', type=_int_pos, default=10000, metavar='N',
                   help='arrivals the rate is computed over (default 10000)')
    p.add_argument('--duration', type=_float_pos, default=None, metavar='S',
                   help='measure for S seconds, then exit (default: until Ctrl-C)')
    p.set_defaults(func=_lazy('topic_verbs', 'hz'), streaming=True)
    p = topic.add_parser('info', parents=[g], help='print information about a topic')
    p.add_argument('topic', metavar='TOPIC')
    p.add_argument('-v', '--verbose', action='store_true', help='every endpoint with its QoS')
    p.set_defaults(func=_lazy('topic_verbs', 'info'))
    p = topic.add_parser('pub', parents=[g], help='publish a message to a topic')
    p.add_argument('topic', metavar='TOPIC')
    p.add_argument('message_type', metavar='TYPE', help='e.g. hcs_msgs/msg/EStop')
    p.add_argument('values', metavar='YAML', nargs='?', default='{}',
                   help='field values, e.g. "{active: true}"')
    p.add_argument('-r', '--rate', type=float, default=1.0, metavar='HZ', help='default 1 Hz')
    m = p.add_mutually_exclusive_group()
    m.add_argument('-1', '--once', action='store_true', help='publish one message and exit')
    m.add_argument('-t', '--times', type=_int_pos, default=None, metavar='N',
                   help='publish N messages and exit')
    p.add_argument('-w', '--wait-matching-subscriptions', type=int, default=None, metavar='N',
                   help='wait for N subscriptions first (default 1 with --once/-t, else 0)')
    p.set_defaults(func=_lazy('topic_verbs', 'pub'), streaming=True)

    # param
    param = verbs.add_parser('param', help='parameters of a node').add_subparsers(
        dest='sub', metavar='SUBVERB', required=True)
    p = param.add_parser('list', parents=[g], help='output a list of a node\'s parameters')
    p.add_argument('node', metavar='NODE')
    p.add_argument('--param-type', action='store_true', help='also the types')
    p.set_defaults(func=_lazy('param_verbs', 'param_list'))
    p = param.add_parser('get', parents=[g], help='get a parameter')
    p.add_argument('node', metavar='NODE')
    p.add_argument('name', metavar='NAME')
    p.set_defaults(func=_lazy('param_verbs', 'param_get'))
    p = param.add_parser('set', parents=[g], help='set a parameter (exit 1 when the node rejects it)',
                         description='VALUE is YAML (0.2, 3, true, [1.0, 2.0]; nan, inf are doubles). '
                                     'A rejection prints the node\'s reason and exits 1.')
    p.add_argument('node', metavar='NODE')
    p.add_argument('name', metavar='NAME')
    p.add_argument('value', metavar='VALUE')
    p.set_defaults(func=_lazy('param_verbs', 'param_set'))
    p = param.add_parser('dump', parents=[g], help='print a node\'s parameters as a params file')
    p.add_argument('node', metavar='NODE')
    p.set_defaults(func=_lazy('param_verbs', 'param_dump'))
    p = param.add_parser('load', parents=[g], help='set parameters from a params file, all or none')
    p.add_argument('node', metavar='NODE')
    p.add_argument('file', metavar='FILE')
    p.set_defaults(func=_lazy('param_verbs', 'param_load'))

    # service
    service = verbs.add_parser('service', help='services of the graph').add_subparsers(
        dest='sub', metavar='SUBVERB', required=True)
    p = service.add_parser('list', parents=[g], help='output a list of available services')
    p.add_argument('-t', '--show-types', action='store_true')
    p.set_defaults(func=_lazy('graph_verbs', 'service_list'))
    p = service.add_parser('call', parents=[g], help='call a service')
    p.add_argument('service', metavar='NAME')
    p.add_argument('service_type', metavar='TYPE', help='e.g. hcs_msgs/srv/SetMode')
    p.add_argument('values', metavar='YAML', nargs='?', default='{}')
    p.add_argument('--timeout', type=_float_pos, default=10.0, metavar='S')
    p.set_defaults(func=_lazy('graph_verbs', 'service_call'))

    # bag
    bag = verbs.add_parser('bag', help='MCAP recordings (hcs_bag)').add_subparsers(
        dest='sub', metavar='SUBVERB', required=True)
    p = bag.add_parser('info', help='print information about a recording')
    p.add_argument('bag', metavar='FILE', help='.mcap file or a folder of them')
    p.set_defaults(func=_lazy('bag_verbs', 'info'))
    p = bag.add_parser('play', help='play a recording back onto its topics (hcs_bag player)',
                       description='Extra node arguments may follow --ros-args.')
    p.add_argument('bag', metavar='FILE')
    p.add_argument('-r', '--rate', type=_float_pos, default=1.0)
    p.add_argument('-l', '--loop', action='store_true')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    p.add_argument('-e', '--regex', help='only topics matching (full match)')
    p.add_argument('-x', '--exclude-regex', help='not topics matching (full match)')
    p.add_argument('--clock', type=_float_pos, nargs='?', const=100.0, default=None, metavar='HZ',
                   help='publish /clock at HZ (default 100)')
    p.add_argument('--start-offset', type=float, default=0.0, metavar='S')
    p.add_argument('-d', '--delay', type=float, default=0.0, metavar='S')
    p.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='S')
    p.set_defaults(func=_lazy('bag_verbs', 'play'), ros_args=True)
    p = bag.add_parser('record', help='record topics to MCAP (hcs_bag recorder)',
                       description='Extra node arguments may follow --ros-args.')
    p.add_argument('topics', nargs='*', metavar='TOPIC')
    p.add_argument('-a', '--all', action='store_true', help='every topic')
    p.add_argument('-e', '--regex', help='topics matching (full match)')
    p.add_argument('-x', '--exclude-regex', help='not topics matching (full match)')
    p.add_argument('-o', '--output', help='FILE.mcap, or a new folder (FOLDER/run.mcap); '
                   'default rosbag2_<UTC time>/run.mcap')
    p.add_argument('--compression-format', choices=('zstd', 'lz4', 'none'))
    p.add_argument('-b', '--max-bag-size', type=int, default=0, metavar='BYTES')
    p.add_argument('-d', '--max-bag-duration', type=float, default=0.0, metavar='S')
    p.set_defaults(func=_lazy('bag_verbs', 'record'), ros_args=True)
    for name, text in (('recover', 'restore a recording cut by a crash (-o FIXED.mcap)'),
                       ('report', 'summary.json and report.png of a run')):
        p = bag.add_parser(name, help=text, add_help=False, prefix_chars='\0')
        p.add_argument('rest', nargs=argparse.REMAINDER)
        p.set_defaults(func=_lazy('bag_verbs', name), passthrough=True)

    # mode
    from hcs_cli.mode_verbs import MODE_VERBS
    p = verbs.add_parser('mode', parents=[g], help='ask the controller for a mode '
                         '(/hcs/controller/set_mode); refused: exit 1')
    p.add_argument('mode_verb', choices=list(MODE_VERBS), metavar='|'.join(MODE_VERBS),
                   help=', '.join(f'{k} -> {v}' for k, v in MODE_VERBS.items()))
    p.add_argument('--timeout', type=_float_pos, default=10.0, metavar='S')
    p.set_defaults(func=_lazy('graph_verbs', 'mode'))

    p = verbs.add_parser('completion', help='print a bash completion script: '
                         'eval "$(hcs completion bash)"')
    p.add_argument('shell', choices=('bash',))
    p.add_argument('words', nargs='*', help=argparse.SUPPRESS)
    p.set_defaults(func=_completion)
    return ap


def _lazy(module: str, name: str):
    """The verb's function, its module imported when called (rclpy only for graph verbs)."""
    def call(args, *extra):
        import importlib
        return getattr(importlib.import_module(f'hcs_cli.{module}'), name)(args, *extra)
    return call


def _run(args) -> int:
    from hcs_cli.executables import find
    path = str(find(args.package, args.executable))
    os.execv(path, [path] + list(args.argv))
    return 1   # not reached


def _completion(args) -> int:
    from hcs_cli.completion import bash_script, words
    if args.words:
        print('\n'.join(words(build_parser(), args.words)))
    else:
        print(bash_script(build_parser()))
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if len(argv) >= 2 and argv[0] == 'bag' and argv[1] in ('play', 'record') and '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros_args = argv[:i], argv[i:]
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        if getattr(args, 'passthrough', False):
            return args.func(args.rest)
        if getattr(args, 'ros_args', False) is True:
            return args.func(args, ros_args)
        return args.func(args)
    except CliError as exc:
        print(f'hcs {args.verb}{" " + args.sub if getattr(args, "sub", None) else ""}: {exc}',
              file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        return 0 if getattr(args, 'streaming', False) else 130


if __name__ == '__main__':
    sys.exit(main())
