"""Test/benchmark publisher: N topics at a fixed rate, counts reported as JSON.

    python -m hcs_sim_tools.load_publisher --prefix /t --topics 3 --rate 100 --duration 3 \
        --type string --wait-subscribers 1 --report out.json

Each message carries its sequence number (String: "SEQ payload..."; PlantTruth:
``sim_time_s`` = seq and a header stamp), so a reader can check for holes.
Publishes pre-serialized bytes, so the cost per message is the middleware's, not Python's.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--prefix', default='/t')
    ap.add_argument('--topics', type=int, default=1)
    ap.add_argument('--rate', type=float, default=100.0, help='messages per second per topic')
    ap.add_argument('--duration', type=float, default=3.0)
    ap.add_argument('--type', choices=('string', 'truth'), default='string')
    ap.add_argument('--size', type=int, default=100, help='approximate serialized size (string)')
    ap.add_argument('--wait-subscribers', type=int, default=1,
                    help='start once every topic has this many subscribers')
    ap.add_argument('--wait-timeout', type=float, default=60.0)
    ap.add_argument('--start-delay', type=float, default=0.0, help='create the topics this late')
    ap.add_argument('--start-at', type=float, default=0.0,
                    help='wall time (epoch s) of the first message, to synchronise publishers')
    ap.add_argument('--depth', type=int, default=1000, help='publisher history depth (keep last)')
    ap.add_argument('--report', default='')
    ap.add_argument('--node-name', default='testing_pub')
    args = ap.parse_args(argv)

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message
    stop = {'now': False}
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    node = Node(args.node_name)
    if args.type == 'string':
        from std_msgs.msg import String as Cls

        def make(seq):
            head = f'{seq} '
            return serialize_message(Cls(data=head + 'x' * max(0, args.size - 12 - len(head))))
    else:
        from hcs_msgs.msg import PlantTruth as Cls

        def make(seq):
            m = Cls()
            m.header.stamp = node.get_clock().now().to_msg()
            m.sim_time_s = float(seq)
            return serialize_message(m)
    time.sleep(args.start_delay)
    topics = [f'{args.prefix}{i}' for i in range(args.topics)]
    pubs = [node.create_publisher(Cls, t, QoSProfile(depth=args.depth)) for t in topics]
    counts = {t: 0 for t in topics}
    first_wall = last_wall = None
    try:
        deadline = time.monotonic() + args.wait_timeout
        while args.wait_subscribers and not stop['now']:
            if all(p.get_subscription_count() >= args.wait_subscribers for p in pubs):
                break
            if time.monotonic() > deadline:
                print(f'testing_pub: no subscribers after {args.wait_timeout} s', file=sys.stderr)
                return 3
            time.sleep(0.02)
        if args.type == 'string':
            payloads = None
        if args.start_at:
            while not stop['now'] and time.time() < args.start_at:
                time.sleep(min(0.05, max(0.0, args.start_at - time.time())))
        period = 1.0 / args.rate
        n_rounds = int(round(args.duration * args.rate))
        t0 = time.monotonic()
        first_wall = time.time_ns()
        for k in range(n_rounds):
            if stop['now']:
                break
            due = t0 + k * period
            wait = due - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            data = make(k)
            for t, p in zip(topics, pubs):
                p.publish(data)
                counts[t] += 1
            last_wall = time.time_ns()
        elapsed = time.monotonic() - t0
        # reliable readers that lag behind still get the tail before the writers go away
        from rclpy.duration import Duration
        for p in pubs:
            p.wait_for_all_acked(Duration(seconds=10.0))
    except (KeyboardInterrupt, ExternalShutdownException):
        elapsed = 0.0
    rep = {'published': counts, 'first_wall_ns': first_wall, 'last_wall_ns': last_wall,
           'elapsed_s': elapsed, 'type': Cls.__module__ + '.' + Cls.__name__}
    if args.report:
        with open(args.report + '.tmp', 'w') as f:
            json.dump(rep, f)
        import os
        os.replace(args.report + '.tmp', args.report)
    print(json.dumps(rep), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
