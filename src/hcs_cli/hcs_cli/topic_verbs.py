"""hcs topic list | echo | hz | info | pub (rclpy shell over msg_yaml and rate)."""
from __future__ import annotations

import time

from hcs_cli import msg_yaml
from hcs_cli.errors import Failed, Usage
from hcs_cli.rate import RateWindow
from hcs_cli.shell import Session, absolute, message_class, qos_for_publishers


def topic_list(args) -> int:
    with Session(args.spin_time) as s:
        s.discovered()
        topics = s.topics(hidden=args.include_hidden_topics)
    for name in sorted(topics):
        print(f"{name} [{', '.join(topics[name])}]" if args.show_types else name)
    return 0


def _wait_first_publisher(s: Session, topic: str) -> None:
    """Publishers are announced after the topic may be seen through a subscriber: give
    discovery its spin time so the subscription's QoS can match them."""
    s.spin_until(lambda: s.node.count_publishers(topic) > 0, s.spin_time_s)


def echo(args) -> int:
    topic = absolute(args.topic)
    with Session(args.spin_time) as s:
        types = [args.message_type] if args.message_type else s.topic_types(topic)
        cls = message_class(types[0])
        if args.field:
            try:
                msg_yaml.get_field(cls(), args.field)
            except KeyError as exc:
                raise Usage(f'--field {args.field}: {exc.args[0]}') from None
        _wait_first_publisher(s, topic)
        limit = 1 if args.once else args.n
        seen = [0]

        def on_msg(msg):
            if limit is not None and seen[0] >= limit:
                return
            seen[0] += 1
            value = msg_yaml.get_field(msg, args.field) if args.field else msg
            if args.csv:
                if seen[0] == 1 and args.csv_header:
                    print(msg_yaml.csv_header(value, args.field or ''))
                print(msg_yaml.to_csv(value), flush=True)
            else:
                print(msg_yaml.to_yaml(value), end='')
                print('---', flush=True)
        s.node.create_subscription(cls, topic, on_msg, qos_for_publishers(s, topic, 10))
        done = s.spin_until(lambda: limit is not None and seen[0] >= limit,
                            args.timeout if args.timeout else None)
        if limit is not None and not done and seen[0] < limit:
            raise Failed(f'{topic}: {seen[0]} of {limit} messages in {args.timeout:g} s')
    return 0


def hz(args) -> int:
    topic = absolute(args.topic)
    with Session(args.spin_time) as s:
        cls = message_class(s.topic_types(topic)[0])
        _wait_first_publisher(s, topic)
        window = RateWindow(args.window)
        # arrival time in this process; min/max/std carry its scheduling delays, the
        # average over the window does not (nothing is lost: depth 1000, reliable)
        s.node.create_subscription(cls, topic, lambda _raw: window.add(time.monotonic()),
                                   qos_for_publishers(s, topic, 1000), raw=True)
        end = None if args.duration is None else time.monotonic() + args.duration
        last_total, last = 0, None
        while True:
            step = 1.0 if end is None else max(0.0, min(1.0, end - time.monotonic()))
            s.spin_for(step)
            if window.total == last_total:
                print('no new messages', flush=True)
            else:
                last = window.stats()
                if last is not None:
                    print(last.text(), flush=True)
            last_total = window.total
            if end is not None and time.monotonic() >= end:
                break
    if last is None:
        raise Failed(f'{topic}: fewer than two messages in {args.duration:g} s')
    return 0


_QOS_NAMES = {'reliability': ('SYSTEM_DEFAULT', 'RELIABLE', 'BEST_EFFORT', 'UNKNOWN'),
              'durability': ('SYSTEM_DEFAULT', 'TRANSIENT_LOCAL', 'VOLATILE', 'UNKNOWN'),
              'history': ('SYSTEM_DEFAULT', 'KEEP_LAST', 'KEEP_ALL', 'UNKNOWN')}


def _qos_text(q) -> list[str]:
    def name(kind, v):
        try:
            return _QOS_NAMES[kind][int(v)]
        except (IndexError, ValueError):
            return str(v)
    return ['QoS profile:',
            f'  Reliability: {name("reliability", q.reliability)}',
            f'  History (Depth): {name("history", q.history)} ({q.depth})',
            f'  Durability: {name("durability", q.durability)}']


def info(args) -> int:
    topic = absolute(args.topic)
    with Session(args.spin_time) as s:
        types = s.topic_types(topic)
        s.discovered()
        pubs = s.node.get_publishers_info_by_topic(topic)
        subs = [i for i in s.node.get_subscriptions_info_by_topic(topic)
                if i.node_name != s.node.get_name()]
    print(f"Type: {', '.join(types)}")
    for label, infos in (('Publisher', pubs), ('Subscription', subs)):
        if args.verbose:
            print()
        print(f'{label} count: {len(infos)}')
        if args.verbose:
            for i in infos:
                print()
                print(f'Node name: {i.node_name}')
                print(f'Node namespace: {i.node_namespace}')
                print(f'Topic type: {i.topic_type}')
                print(f'Endpoint type: {i.endpoint_type.name}')
                print('\n'.join(_qos_text(i.qos_profile)))
    return 0


def pub(args) -> int:
    topic = absolute(args.topic)
    values = msg_yaml.parse_argument(args.values, 'values')
    times = 1 if args.once else args.times
    wait = args.wait_matching_subscriptions
    if wait is None:
        wait = 1 if times is not None else 0
    if args.rate <= 0 and times != 1:
        raise Usage(f'-r/--rate: {args.rate:g} Hz is not > 0')
    with Session(args.spin_time) as s:
        cls = message_class(args.message_type)
        try:
            msg = msg_yaml.set_fields(cls(), values)
        except ValueError as exc:
            raise Usage(f'{args.message_type}: {exc}') from None
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        publisher = s.node.create_publisher(cls, topic, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE))
        if wait:
            print(f'Waiting for at least {wait} matching subscription(s)...', flush=True)
            s.spin_until(lambda: publisher.get_subscription_count() >= wait, None)
        print('publisher: beginning loop', flush=True)
        count = 0
        period = 1.0 / args.rate if args.rate > 0 else 0.0
        next_t = time.monotonic()
        while times is None or count < times:
            count += 1
            publisher.publish(msg)
            print(f'publishing #{count}: {msg}', flush=True)
            if times is not None and count >= times:
                break
            next_t += period
            s.spin_for(max(0.0, next_t - time.monotonic()))
        publisher.wait_for_all_acked(_duration(1.0))
    return 0


def _duration(seconds: float):
    from rclpy.duration import Duration
    return Duration(nanoseconds=int(seconds * 1e9))
