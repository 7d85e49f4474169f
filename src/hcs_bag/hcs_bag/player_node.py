"""player: publish an MCAP back onto its topics at the recorded timing.

The CDR bytes go out exactly as recorded (``Publisher.publish(bytes)``), paced by the
recorded log times: ``rate`` factor, ``start_offset_s``, ``loop``, include/exclude
topic filter, optional ``/clock`` (rosgraph_msgs/Clock, bag time) for nodes running
with ``use_sim_time``. Topics whose schema name is not a message type of an installed
interface package are skipped (hcs_bag.typesupport: no module is imported for them),
counted, with one warning listing the types and reasons. Exits when done (unless
``loop``), on SIGINT/SIGTERM without a traceback.

Actuator topics (/hcs/servo/command, /hcs/safety/estop, the set_mode service's topics;
hcs_bag.playback) are never played unless ``play_actuator_topics`` is true, and even
then not while a controller is on the graph (a node named ``controller``, another node
publishing an actuator topic, or the set_mode service offered): checked after the
discovery pause and every 0.5 s while playing. A controller there ends the player with
a one-line error and exit 2 before (or without any further) actuator message: the
replay that was asked for cannot be the one that happens, and a partial one would be
taken for it. The player never calls a service.

    install/lib/hcs_bag/player --ros-args --params-file config/player.yaml -p input:=runs/x/run.mcap
"""
from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hcs_common.ros_helpers import (CONFIG_ERRORS, ERROR, OK, WARN, DiagnosticsPublisher,
                                    check_shared_overrides, declare_parameters, diag_status, init,
                                    param, parameter_counters)

from hcs_bag.bag_reader import BagError
from hcs_bag.playback import controller_evidence, due_wall_ns, is_actuator_topic, load_plan
from hcs_bag.topic_filter import TopicFilter
from hcs_bag.typesupport import get_message

# Fast DDS participants announce themselves every 3 s (its default lease announcement):
# a controller started before the player is on the graph within that
ACTUATOR_DISCOVERY_S = 3.5

PARAMS = [
    param('input', 'string', 'MCAP file to play'),
    param('rate', 'double', 'playback speed factor (2 = twice as fast)', min=0.01, max=1000.0),
    param('start_offset_s', 'double', 'skip this much of the beginning of the recording', min=0.0),
    param('loop', 'bool', 'play again from the start when done'),
    param('include', 'string', 'regex (full match) of topics to play; empty = all'),
    param('exclude', 'string', 'regex (full match) of topics not to play'),
    param('clock', 'bool', 'publish /clock (bag time) for use_sim_time nodes'),
    param('clock_rate_hz', 'double', 'rate of /clock messages', min=1.0, max=10000.0),
    param('queue_depth', 'int', 'publisher history depth', min=1, max=100000),
    param('wait_for_subscribers_s', 'double', 'before starting, wait up to this long until '
          'every played topic has a subscriber; 0 = start at once', min=0.0),
    param('start_delay_s', 'double', 'pause after creating the publishers (discovery)', min=0.0),
    param('play_actuator_topics', 'bool', 'also play /hcs/servo/command, /hcs/safety/estop '
          'and set_mode topics (refused while a controller is on the graph)'),
]
CONTROLLER_CHECK_PERIOD_NS = 500_000_000   # graph check while actuator topics play


class ControllerOnGraph(RuntimeError):
    """Actuator topics were to be played while a controller is on the graph."""


class Player(Node):
    def __init__(self):
        super().__init__('player')
        p = self.params = declare_parameters(self, PARAMS)   # read-only: refusals counted
        if not p['input']:
            raise ValueError('parameter input: no MCAP file given (-p input:=FILE.mcap)')
        self.filter = TopicFilter(p['include'], p['exclude'])
        self.refused = 0          # topics refused (type) + refused starts (controller)
        self.last_refusal = ''
        self.actuators_left_out: list[str] = []
        self.msgs, plans, self.first_ns = load_plan(p['input'], self.filter, p['start_offset_s'],
                                                    actuators=p['play_actuator_topics'],
                                                    left_out=self.actuators_left_out)
        if self.actuators_left_out:
            self.get_logger().info(f'not playing actuator topics {", ".join(self.actuators_left_out)} '
                                   f'(play_actuator_topics is false)')
        self.pubs = {}
        unknown: dict[str, list[str]] = {}
        reasons: dict[str, str] = {}
        for topic, plan in plans.items():
            try:
                cls = get_message(plan.type)
            except LookupError as exc:
                unknown.setdefault(plan.type or '(no schema)', []).append(topic)
                reasons[plan.type or '(no schema)'] = str(exc)
                self._refuse(f'{topic}: {exc}')
                continue
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=p['queue_depth'],
                             reliability=ReliabilityPolicy.RELIABLE if plan.reliable
                             else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if plan.transient_local
                             else DurabilityPolicy.VOLATILE)
            self.pubs[topic] = self.create_publisher(cls, topic, qos)
        self.skipped_types = unknown
        if unknown:
            listing = '; '.join(f'{t} ({", ".join(sorted(ts))}): {reasons[t]}'
                                for t, ts in sorted(unknown.items()))
            self.get_logger().warning(f'skipping {sum(len(v) for v in unknown.values())} topics whose '
                                      f'message types are not installed interface types: {listing}')
        self.actuator_pubs = sorted(t for t in self.pubs if is_actuator_topic(t))
        self._next_check_ns = 0
        self.clock_pub = None
        if p['clock']:
            from rosgraph_msgs.msg import Clock
            self.clock_pub = self.create_publisher(Clock, '/clock', 10)
            self._clock_cls = Clock
        self.published = 0
        self.late_ns_max = 0
        self.diag = DiagnosticsPublisher(self, self.collect, 1.0)
        self.get_logger().info(f'playing {p["input"]}: {len(self.msgs)} messages on '
                               f'{len(self.pubs)} topics at rate {p["rate"]}')

    def _refuse(self, why: str) -> None:
        self.refused += 1
        self.last_refusal = why

    def controller_check(self) -> None:
        """ControllerOnGraph when actuator topics are to be played and a controller is
        on the graph (hcs_bag.playback.controller_evidence)."""
        if not self.actuator_pubs:
            return
        me = f'{self.get_namespace().rstrip("/")}/{self.get_name()}'
        pubs = {t: [f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                    for i in self.get_publishers_info_by_topic(t)] for t in self.actuator_pubs}
        why = controller_evidence(self.get_node_names_and_namespaces(), pubs,
                                  [n for n, _ in self.get_service_names_and_types()], me)
        if why:
            self._refuse(f'actuator topics {", ".join(self.actuator_pubs)} not played: '
                         f'a controller is on the graph ({why})')
            self.diag.publish_now()
            raise ControllerOnGraph(self.last_refusal)

    def collect(self):
        level = WARN if self.skipped_types else OK
        if self.last_refusal.startswith('actuator topics'):
            level = ERROR
        values = {'input': self.params['input'], 'published': self.published, 'topics': len(self.pubs),
                  'max_late_ms': round(self.late_ns_max / 1e6, 3), 'refused': self.refused,
                  'last_refusal': self.last_refusal,
                  'actuator_topics_played': ', '.join(self.actuator_pubs),
                  'actuator_topics_not_played': ', '.join(self.actuators_left_out),
                  **parameter_counters(self)}
        if self.skipped_types:
            values['skipped_types'] = ', '.join(sorted(self.skipped_types))
        return [diag_status('player', level, f'published {self.published}', values)]

    def _wait_subscribers(self):
        deadline = time.monotonic() + self.params['wait_for_subscribers_s']
        while rclpy.ok() and time.monotonic() < deadline:
            if all(pub.get_subscription_count() > 0 for pub in self.pubs.values()):
                return
            rclpy.spin_once(self, timeout_sec=0.05)

    def _publish_clock(self, bag_ns):
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self.clock_pub.publish(msg)

    def play(self):
        p = self.params
        if p['wait_for_subscribers_s'] > 0:
            self._wait_subscribers()
        t_end = time.monotonic() + p['start_delay_s']
        while rclpy.ok() and time.monotonic() < t_end:
            rclpy.spin_once(self, timeout_sec=0.02)
        if self.actuator_pubs:
            # before actuator topics go out, every participant already running must have been
            # seen: wait out at least one DDS participant announcement period. Discovery runs
            # in the middleware's own threads, so this waits without taking callbacks (the
            # player's own /diagnostics would otherwise go out among the bag's)
            rest_s = ACTUATOR_DISCOVERY_S - p['start_delay_s']
            if rest_s > 0:
                time.sleep(rest_s)
        self.controller_check()   # after the discovery pause, before the first message
        rate = p['rate']
        clock_step = int(1e9 / p['clock_rate_hz'])   # wall ns between clock messages
        while rclpy.ok():
            start = time.monotonic_ns()
            next_clock = start
            for m in self.msgs:
                pub = self.pubs.get(m.topic)
                if pub is None:
                    continue
                due = due_wall_ns(m.log_time_ns, self.first_ns, start, rate)
                while True:
                    now = time.monotonic_ns()
                    if self.clock_pub is not None and next_clock <= min(due, now):
                        self._publish_clock(self.first_ns + (next_clock - start) * rate)
                        next_clock += clock_step
                        continue
                    wait = (min(due, next_clock) if self.clock_pub is not None else due) - now
                    if wait <= 0:
                        break
                    time.sleep(min(wait, 50_000_000) / 1e9)
                    if not rclpy.ok():
                        return
                if self.actuator_pubs and now >= self._next_check_ns:
                    self.controller_check()
                    self._next_check_ns = now + CONTROLLER_CHECK_PERIOD_NS
                pub.publish(m.data)
                self.published += 1
                self.late_ns_max = max(self.late_ns_max, time.monotonic_ns() - due)
            if not p['loop']:
                break
        self.diag.publish_now()
        self.get_logger().info(f'done: published {self.published} messages')

    def close(self):
        pass


def main(args=None) -> int:
    try:
        init(args)   # the params files checked strictly first
    except CONFIG_ERRORS as exc:
        print(f'[player] configuration error: {exc}', file=sys.stderr, flush=True)
        return 2
    node = None
    try:
        try:
            node = Player()
            check_shared_overrides([node])
        except BagError as exc:
            print(f'[player] {exc}', file=sys.stderr, flush=True)
            return 1
        except CONFIG_ERRORS as exc:
            print(f'[player] configuration error: {exc}', file=sys.stderr, flush=True)
            return 2
        try:
            node.play()
        except ControllerOnGraph as exc:
            print(f'[player] refused: {exc}', file=sys.stderr, flush=True)
            return 2
        # let reliable subscribers take the last messages before the process goes away
        t_end = time.monotonic() + 0.5
        while rclpy.ok() and time.monotonic() < t_end:
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
