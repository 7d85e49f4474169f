"""player: publish an MCAP back onto its topics at the recorded timing.

The CDR bytes go out exactly as recorded (``Publisher.publish(bytes)``), paced by the
recorded log times: ``rate`` factor, ``start_offset_s``, ``loop``, include/exclude
topic filter, optional ``/clock`` (rosgraph_msgs/Clock, bag time) for nodes running
with ``use_sim_time``. Topics whose type is not installed are skipped with one warning
listing the types. Exits when done (unless ``loop``), on SIGINT/SIGTERM without a traceback.

    install/lib/hcs_bag/player --ros-args --params-file config/player.yaml -p input:=runs/x/run.mcap
"""
from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hcs_common.ros_helpers import (OK, WARN, DiagnosticsPublisher, ParameterConfigError,
                                    ParamSpec, declare_parameters, diag_status)

from hcs_bag.bag_reader import BagError
from hcs_bag.playback import due_wall_ns, load_plan
from hcs_bag.topic_filter import TopicFilter
from hcs_bag.typesupport import get_message

PARAMS = [
    ParamSpec('input', 'string', 'MCAP file to play', fallback=''),
    ParamSpec('rate', 'double', 'playback speed factor (2 = twice as fast)', min=0.01, max=1000.0,
              fallback=1.0),
    ParamSpec('start_offset_s', 'double', 'skip this much of the beginning of the recording',
              min=0.0, fallback=0.0),
    ParamSpec('loop', 'bool', 'play again from the start when done', fallback=False),
    ParamSpec('include', 'string', 'regex (full match) of topics to play; empty = all', fallback='.*'),
    ParamSpec('exclude', 'string', 'regex (full match) of topics not to play', fallback=''),
    ParamSpec('clock', 'bool', 'publish /clock (bag time) for use_sim_time nodes', fallback=False),
    ParamSpec('clock_rate_hz', 'double', 'rate of /clock messages', min=1.0, max=10000.0,
              fallback=100.0),
    ParamSpec('queue_depth', 'int', 'publisher history depth', min=1, max=100000, fallback=100),
    ParamSpec('wait_for_subscribers_s', 'double', 'before starting, wait up to this long until '
              'every played topic has a subscriber; 0 = start at once', min=0.0, fallback=0.0),
    ParamSpec('start_delay_s', 'double', 'pause after creating the publishers (discovery)',
              min=0.0, fallback=0.5),
]


class Player(Node):
    def __init__(self):
        super().__init__('player')
        p = self.p = declare_parameters(self, PARAMS)
        if not p['input']:
            raise ValueError('parameter input: no MCAP file given (-p input:=FILE.mcap)')
        self.filter = TopicFilter(p['include'], p['exclude'])
        self.msgs, plans, self.first_ns = load_plan(p['input'], self.filter, p['start_offset_s'])
        self.pubs = {}
        unknown: dict[str, list[str]] = {}
        for topic, plan in plans.items():
            try:
                cls = get_message(plan.type)
            except LookupError:
                unknown.setdefault(plan.type or '(no schema)', []).append(topic)
                continue
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=p['queue_depth'],
                             reliability=ReliabilityPolicy.RELIABLE if plan.reliable
                             else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if plan.transient_local
                             else DurabilityPolicy.VOLATILE)
            self.pubs[topic] = self.create_publisher(cls, topic, qos)
        self.skipped_types = unknown
        if unknown:
            listing = '; '.join(f'{t} ({", ".join(sorted(ts))})' for t, ts in sorted(unknown.items()))
            self.get_logger().warning(f'skipping {sum(len(v) for v in unknown.values())} topics whose '
                                      f'message types are not installed: {listing}')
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

    def collect(self):
        level = WARN if self.skipped_types else OK
        values = {'input': self.p['input'], 'published': self.published, 'topics': len(self.pubs),
                  'max_late_ms': round(self.late_ns_max / 1e6, 3)}
        if self.skipped_types:
            values['skipped_types'] = ', '.join(sorted(self.skipped_types))
        return [diag_status('player', level, f'published {self.published}', values)]

    def _wait_subscribers(self):
        deadline = time.monotonic() + self.p['wait_for_subscribers_s']
        while rclpy.ok() and time.monotonic() < deadline:
            if all(pub.get_subscription_count() > 0 for pub in self.pubs.values()):
                return
            rclpy.spin_once(self, timeout_sec=0.05)

    def _publish_clock(self, bag_ns):
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self.clock_pub.publish(msg)

    def play(self):
        p = self.p
        if p['wait_for_subscribers_s'] > 0:
            self._wait_subscribers()
        t_end = time.monotonic() + p['start_delay_s']
        while rclpy.ok() and time.monotonic() < t_end:
            rclpy.spin_once(self, timeout_sec=0.02)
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
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = Player()
        except BagError as exc:
            print(f'[player] {exc}', file=sys.stderr, flush=True)
            return 1
        except (ParameterConfigError, ValueError) as exc:
            print(f'[player] configuration error: {exc}', file=sys.stderr, flush=True)
            return 2
        node.play()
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
