"""Playback schedule (ROS-free): which message goes out when.

Messages are ordered by log time (stable: equal times keep file order). The wall time
of message i is ``start + (log_i - log_first - start_offset) / rate``; messages before
the start offset are skipped. ``/clock`` ticks at ``clock_rate_hz`` of *bag* time.
"""
from __future__ import annotations

from dataclasses import dataclass

from hcs_bag.bag_reader import Bag, RawMessage
from hcs_bag.qos import DURABILITY_TRANSIENT_LOCAL, RELIABILITY_BEST_EFFORT, parse_qos_yaml
from hcs_bag.topic_filter import TopicFilter


@dataclass
class TopicPlan:
    topic: str
    type: str
    reliable: bool
    transient_local: bool
    count: int = 0


def load_plan(path: str, topic_filter: TopicFilter, start_offset_s: float = 0.0):
    """(messages sorted by log time, {topic: TopicPlan}, first log time ns) of a file."""
    bag = Bag(path)
    msgs: list[RawMessage] = [m for m in bag.messages() if topic_filter(m.topic)]
    msgs.sort(key=lambda m: m.log_time_ns)
    topics: dict[str, TopicPlan] = {}
    for ch in bag.channels.values():
        if not topic_filter(ch.topic) or ch.topic in topics:
            continue
        try:
            offers = parse_qos_yaml(ch.metadata.get('offered_qos_profiles', ''))
        except Exception:  # noqa: BLE001 - unreadable QoS metadata: use defaults
            offers = []
        sch = bag.schemas.get(ch.schema_id)
        topics[ch.topic] = TopicPlan(
            ch.topic, sch.name if sch else '',
            reliable=not offers or all(o.reliability != RELIABILITY_BEST_EFFORT for o in offers),
            transient_local=bool(offers) and all(o.durability == DURABILITY_TRANSIENT_LOCAL for o in offers))
    first = msgs[0].log_time_ns if msgs else 0
    if start_offset_s > 0:
        cut = first + int(start_offset_s * 1e9)
        msgs = [m for m in msgs if m.log_time_ns >= cut]
        first = cut
    for m in msgs:
        topics[m.topic].count += 1
    return msgs, topics, first


def due_wall_ns(log_ns: int, first_log_ns: int, start_wall_ns: int, rate: float) -> int:
    return start_wall_ns + int((log_ns - first_log_ns) / rate)
