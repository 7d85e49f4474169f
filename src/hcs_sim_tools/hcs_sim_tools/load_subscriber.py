"""Test subscriber: raw bytes and receive times of some topics, dumped to a file.

    python -m hcs_sim_tools.load_subscriber --topic /a:std_msgs/msg/String --topic /b:... \
        --expect 600 --out got.pickle [--timeout 60]

Writes a pickle {topic: [(receive_wall_ns, bytes), ...]} (DDS reception time) when ``--expect`` messages in
total arrived, on SIGINT/SIGTERM, or at the timeout.
"""
from __future__ import annotations

import argparse
import os
import pickle
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--topic', action='append', default=[], help='TOPIC:pkg/msg/Type')
    ap.add_argument('--expect', type=int, default=0)
    ap.add_argument('--timeout', type=float, default=120.0)
    ap.add_argument('--out', required=True)
    ap.add_argument('--best-effort', action='store_true')
    ap.add_argument('--idle-exit', type=float, default=0.0,
                    help='stop this long after the last message (once one arrived)')
    args = ap.parse_args(argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from hcs_bag.typesupport import get_message
    rclpy.init()
    node = Node('testing_sub')
    got: dict[str, list] = {}
    total = [0]
    last = [0.0]
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.BEST_EFFORT if args.best_effort
                     else ReliabilityPolicy.RELIABLE)
    for spec in args.topic:
        topic, typ = spec.split(':', 1)
        got[topic] = []

        def cb(data, info, _l=got[topic]):
            # the middleware's reception time: no executor jitter of this process
            _l.append((info.get('received_timestamp') or time.time_ns(), data))
            total[0] += 1
            last[0] = time.monotonic()
        node.create_subscription(get_message(typ), topic, cb, qos, raw=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + args.timeout
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            if args.expect and total[0] >= args.expect:
                break
            if args.idle_exit and total[0] and time.monotonic() - last[0] > args.idle_exit:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    with open(args.out + '.tmp', 'wb') as f:
        pickle.dump(got, f)
    os.replace(args.out + '.tmp', args.out)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
