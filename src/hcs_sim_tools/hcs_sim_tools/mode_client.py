"""mode_client: operator tool for the controller's mode service (/hcs/controller/set_mode).

  mode_client --mode COMPENSATING          one request: waits for the service (timeout),
                                           prints the result; exit 0 on success, 1 if
                                           refused or unanswered
  mode_client --scenario paper_case1       follows the scenario's controller_timeline
                                           ({t_s, mode} list), then exits; 0 when every
                                           step was accepted, 1 otherwise

Timeline clock (`--clock`, parameter `clock`): 'sim' times the steps by the plant's
simulated time (sim_time_s of /hcs/sim/truth; falls back to this tool's own clock when
no truth arrives within the service timeout), 'wall' by the time since this tool
started (a vessel has no simulator). A step the controller refuses (e.g. ARMED before
the sensors are fresh) is retried every `retry_period_s` until the next step is due, and
at least for `service_timeout_s` (a late start must not skip ARMED). A COMPENSATING step
refused because an input watchdog put the controller in HOLD re-arms it first (ARMED),
as an operator would; FAULT and STOP are left to a person.
Configuration: config/mode_client.yaml (used when no --params-file is given).
Unknown scenario or a bad timeline: exit 2 with a message naming the file and key.
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from hcs_common import paths
from hcs_common.config import ConfigError, load_yaml
from hcs_common.ros_helpers import (CONFIG_ERRORS, check_shared_overrides, configuration_error,
                                    declare_parameters, init, make_executor, param)
from hcs_msgs.srv import SetMode
from hcs_controller.modes import REQUESTS

NODE_NAME = 'mode_client'
# what a timeline step may ask for: the controller's own set of mode requests
TIMELINE_MODES = REQUESTS
CLOCKS = ('sim', 'wall')   # the timeline clocks of run_timeline
PARAMS = [
    param('service_timeout_s', 'double', 'wait this long for the service / a response', min=0.1,
          max=600.0),
    param('retry_period_s', 'double', 'retry a refused timeline step this often', min=0.01, max=60.0),
    param('clock', 'string', "timeline clock: 'sim' (/hcs/sim/truth sim_time_s) or 'wall'",
          choices=CLOCKS),
]


def load_timeline(name: str) -> list[tuple[float, str]]:
    """[(t_s, MODE), ...] of a scenario, ascending; ConfigError naming file and key."""
    path = paths.scenario_path(name)  # FileNotFoundError lists the valid names
    raw = None
    try:
        from hcs_plant_sim.scenario import load_scenario  # the plant's validated loader
        sc = load_scenario(name)
        raw = getattr(sc, 'controller_timeline', None)
        if raw is None and isinstance(sc, dict):
            raw = sc.get('controller_timeline')
    except ImportError:
        pass
    if raw is None:
        data = load_yaml(path)
        if 'controller_timeline' not in data:
            raise ConfigError(path, 'controller_timeline', 'missing key')
        raw = data['controller_timeline']
    if not isinstance(raw, (list, tuple)) or not raw:
        raise ConfigError(path, 'controller_timeline', 'expected a non-empty list of {t_s, mode}')
    out = []
    for k, entry in enumerate(raw):
        key = f'controller_timeline[{k}]'
        t = entry.get('t_s') if isinstance(entry, dict) else getattr(entry, 't_s', None)
        mode = entry.get('mode') if isinstance(entry, dict) else getattr(entry, 'mode', None)
        mode = getattr(mode, 'name', mode)
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
            raise ConfigError(path, f'{key}.t_s', f'expected a finite time >= 0, got {t!r}')
        if not isinstance(mode, str) or mode.upper() not in TIMELINE_MODES:
            raise ConfigError(path, f'{key}.mode', f'expected one of {TIMELINE_MODES}, got {mode!r}')
        if out and t < out[-1][0]:
            raise ConfigError(path, f'{key}.t_s', 'times must be ascending')
        out.append((float(t), mode.upper()))
    return out


class ModeClient(Node):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        self.params = declare_parameters(self, PARAMS)   # read-only: refusals counted
        self.client = self.create_client(SetMode, '/hcs/controller/set_mode')
        self.sim_time_s: float | None = None
        self._truth_sub = None

    def follow_sim_clock(self) -> None:
        from hcs_msgs.msg import PlantTruth

        def on_truth(msg):
            self.sim_time_s = msg.sim_time_s
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        self._truth_sub = self.create_subscription(PlantTruth, '/hcs/sim/truth', on_truth, qos)


def _spin_until(executor, done, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done():
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        executor.spin_once(timeout_sec=min(0.05, left))
    return True


def _wait_until(executor, node, now, t_s: float, clock: str, stall_s: float) -> bool:
    """Spin until now() >= t_s; False if the sim clock stalls for stall_s."""
    last_value, last_change = now(), time.monotonic()
    while now() < t_s:
        executor.spin_once(timeout_sec=0.02)
        if clock == 'sim':
            if now() != last_value:
                last_value, last_change = now(), time.monotonic()
            elif time.monotonic() - last_change > stall_s:
                return False
    return True


def request(node: ModeClient, executor, mode: str, timeout_s: float):
    """(success, message, mode after) or None when unanswered."""
    if not node.client.service_is_ready():
        if not _spin_until(executor, node.client.service_is_ready, timeout_s):
            return None
    fut = node.client.call_async(SetMode.Request(mode=mode))
    if not _spin_until(executor, fut.done, timeout_s):
        return None
    res = fut.result()
    return res.success, res.message, res.mode


def run_once(node, executor, mode: str) -> int:
    res = request(node, executor, mode, node.params['service_timeout_s'])
    if res is None:
        print(f'mode_client: no answer from /hcs/controller/set_mode within '
              f'{node.params["service_timeout_s"]:g} s', flush=True)
        return 1
    ok, msg, now_mode = res
    print(f'mode_client: {mode}: {"accepted" if ok else "REFUSED"} ({msg}); mode now {now_mode}', flush=True)
    return 0 if ok else 1


def run_timeline(node, executor, timeline, clock: str) -> int:
    timeout = node.params['service_timeout_s']
    start = time.monotonic()
    if clock == 'sim':
        node.follow_sim_clock()
        if not _spin_until(executor, lambda: node.sim_time_s is not None, timeout):
            print('mode_client: no /hcs/sim/truth: timing the timeline by the wall clock', flush=True)
            clock = 'wall'

    def now():
        return node.sim_time_s if clock == 'sim' else time.monotonic() - start

    failures = 0
    for k, (t_s, mode) in enumerate(timeline):
        if not _wait_until(executor, node, now, t_s, clock, timeout):
            print(f'mode_client: the simulation clock stopped before t={t_s:g} s', flush=True)
            return 1
        next_t = timeline[k + 1][0] if k + 1 < len(timeline) else math.inf
        give_up_wall = time.monotonic() + timeout
        while True:
            res = request(node, executor, mode, timeout)
            if res is not None and res[0]:
                print(f'mode_client: t={now():7.2f} s {mode}: accepted ({res[1]}); mode now {res[2]}',
                      flush=True)
                break
            why = 'no answer' if res is None else f'refused ({res[1]})'
            if res is not None and mode == 'COMPENSATING' and res[2] == 'HOLD':
                # an input watchdog tripped after ARMED (a stall while a slow machine
                # starts the graph): re-arm as an operator would; FAULT and STOP need one
                again = request(node, executor, 'ARMED', timeout)
                print(f'mode_client: t={now():7.2f} s HOLD before COMPENSATING: re-arming: '
                      f'{"accepted" if again and again[0] else "refused"}', flush=True)
            # keep retrying until the next step is due -- and, when that moment has
            # passed already (a late start on a loaded machine), for service_timeout_s:
            # ARMED refused for a momentary input timeout must not leave the whole
            # timeline in IDLE
            if (now() >= next_t and time.monotonic() >= give_up_wall) or \
                    (next_t == math.inf and time.monotonic() >= give_up_wall):
                print(f'mode_client: t={now():7.2f} s {mode}: {why}; giving up', flush=True)
                failures += 1
                break
            retry_at = time.monotonic() + node.params['retry_period_s']
            _spin_until(executor, lambda: time.monotonic() >= retry_at, math.inf)
    return 0 if failures == 0 else 1


def main(args=None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    ros_args = []
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros_args = argv[:i], argv[i:]
    ap = argparse.ArgumentParser(prog='mode_client', description=__doc__.split('\n')[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument('--mode', help=f'one request: {", ".join(TIMELINE_MODES)}')
    g.add_argument('--scenario', help='follow config/scenarios/NAME.yaml controller_timeline')
    ap.add_argument('--clock', choices=CLOCKS, help='timeline clock (default: the YAML)')
    ap.add_argument('--timeout', type=float, help='service timeout in s (default: the YAML)')
    opts = ap.parse_args(argv)

    timeline = None
    if opts.scenario:
        try:
            timeline = load_timeline(opts.scenario)
        except (ConfigError, FileNotFoundError) as exc:
            print(f'mode_client: {exc}', file=sys.stderr, flush=True)
            return 2
    elif opts.mode.upper() not in TIMELINE_MODES:
        print(f'mode_client: unknown mode {opts.mode!r}; valid: {", ".join(TIMELINE_MODES)}',
              file=sys.stderr, flush=True)
        return 2

    overrides = []
    if '--params-file' not in ros_args:
        own = ['--params-file', str(paths.config_dir() / f'{NODE_NAME}.yaml')]
        ros_args = ['--ros-args'] + own + ros_args[1:]
    if opts.clock:
        overrides.append(Parameter('clock', value=opts.clock))
    if opts.timeout is not None:
        overrides.append(Parameter('service_timeout_s', value=float(opts.timeout)))

    try:
        init(['mode_client'] + ros_args)   # the params files checked strictly first
    except CONFIG_ERRORS as exc:
        return configuration_error(exc)
    node = None
    try:
        try:
            node = ModeClient(parameter_overrides=overrides)
            check_shared_overrides([node])
        except CONFIG_ERRORS as exc:
            return configuration_error(exc)
        executor = make_executor('single')
        executor.add_node(node)
        if timeline is None:
            return run_once(node, executor, opts.mode.upper())
        return run_timeline(node, executor, timeline, node.params['clock'])
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    except (ValueError, RuntimeError) as exc:
        print(f'mode_client: {exc}', file=sys.stderr, flush=True)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == '__main__':
    raise SystemExit(main())
