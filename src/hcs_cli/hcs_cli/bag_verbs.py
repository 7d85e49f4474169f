"""hcs bag info | play | record | recover | report, over the hcs_bag package.

info reads the file here (bag_info); play and record exec hcs_bag's player and
recorder nodes with their YAML under config/ and the flags as parameters; recover and
report are hcs_bag's own command lines.
"""
from __future__ import annotations

import os
import re
import time
from pathlib import Path

from hcs_cli.errors import Failed, Usage
from hcs_cli.executables import find


def info(args) -> int:
    from hcs_bag.bag_reader import BagError
    from hcs_cli.bag_info import info_text, read_info
    try:
        print(info_text(read_info(args.bag)))
    except (FileNotFoundError, ValueError) as exc:
        raise Usage(str(exc)) from None
    except BagError as exc:
        raise Failed(f'{exc} (still being written, or cut by a crash: '
                     f'hcs bag recover {args.bag} -o FIXED.mcap)') from None
    return 0


def _config(name: str) -> str:
    from hcs_common import paths
    return str(paths.config_dir() / name)


def _p(key: str, value) -> list[str]:
    if isinstance(value, bool):
        value = 'true' if value else 'false'
    return ['-p', f'{key}:={value}']


def _exec(exe: str, yaml_name: str, params: list[str], ros_args: list[str]) -> int:
    path = str(find('hcs_bag', exe))
    argv = [path, '--ros-args', '--params-file', _config(yaml_name)] + params
    if ros_args:
        argv += [a for a in ros_args if a != '--ros-args']
    os.execv(path, argv)
    return 1   # not reached


def _regex_of(topics: list[str]) -> str:
    return '|'.join(re.escape(t if t.startswith('/') else '/' + t) for t in topics)


def record_output(output: str | None, now=time.gmtime) -> Path:
    """The .mcap the recorder writes: -o FILE.mcap as given; -o FOLDER (new) holds
    FOLDER/run.mcap; default rosbag2_<UTC time>/run.mcap. An existing target is refused
    (a recording is never overwritten)."""
    if output is None:
        output = time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S', now())
    p = Path(output)
    if p.suffix == '.mcap':
        if p.exists():
            raise Usage(f'{p}: exists; a recording is never overwritten')
        return p
    if p.exists():
        raise Usage(f'{p}: output folder exists; a recording is never overwritten')
    return p / 'run.mcap'


def record(args, ros_args) -> int:
    if not (args.all or args.topics or args.regex):
        raise Usage('record: give topics, -a/--all or -e/--regex')
    if args.all:
        include = '.*'
    else:
        parts = ([_regex_of(args.topics)] if args.topics else []) + ([args.regex] if args.regex else [])
        include = '|'.join(f'(?:{p})' for p in parts)
    for what, rx in (('-e/--regex', args.regex), ('-x/--exclude-regex', args.exclude_regex)):
        if rx:
            try:
                re.compile(rx)
            except re.error as exc:
                raise Usage(f'{what} {rx!r}: {exc}') from None
    out = record_output(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    params = _p('output', str(out.resolve())) + _p('include', include)
    if args.exclude_regex:
        params += _p('exclude', args.exclude_regex)
    if args.compression_format:
        params += _p('compression', args.compression_format)
    if args.max_bag_size:
        params += _p('max_file_size_bytes', args.max_bag_size)
    if args.max_bag_duration:
        params += _p('max_file_duration_s', float(args.max_bag_duration))
    print(f'recording to {out}', flush=True)
    return _exec('recorder', 'recorder.yaml', params, ros_args)


def play(args, ros_args) -> int:
    from hcs_cli.bag_info import bag_files
    try:
        files = bag_files(args.bag)
    except (FileNotFoundError, ValueError) as exc:
        raise Usage(str(exc)) from None
    if len(files) > 1:
        raise Usage(f'{args.bag}: {len(files)} files; play one of: {", ".join(f.name for f in files)}')
    params = _p('input', str(files[0].resolve())) + _p('rate', float(args.rate))
    if args.loop:
        params += _p('loop', True)
    if args.topics:
        params += _p('include', _regex_of(args.topics))
    elif args.regex:
        params += _p('include', args.regex)
    if args.exclude_regex:
        params += _p('exclude', args.exclude_regex)
    if args.clock is not None:
        params += _p('clock', True) + _p('clock_rate_hz', float(args.clock))
    if args.start_offset:
        params += _p('start_offset_s', float(args.start_offset))
    if args.delay:
        params += _p('start_delay_s', float(args.delay))
    if args.wait_for_subscribers:
        params += _p('wait_for_subscribers_s', float(args.wait_for_subscribers))
    return _exec('player', 'player.yaml', params, ros_args)


def recover(rest: list[str]) -> int:
    from hcs_bag.recover_cli import main
    return main(rest)


def report(rest: list[str]) -> int:
    from hcs_bag.report_cli import main
    return main(rest)
