"""Playback schedule (ROS-free): which message goes out when.

Messages are ordered by log time (stable: equal times keep file order). The wall time
of message i is ``start + (log_i - log_first - start_offset) / rate``; messages before
the start offset are skipped. ``/clock`` ticks at ``clock_rate_hz`` of *bag* time.

Actuator topics (the servo command, the E-stop, the controller's set_mode service and
its rosbag2 service-event topics) move the valve or change its mode: a replay of them
beside a live graph would drive the winch. They are left out of a plan unless asked for
(``actuators=True``), and then only while no controller is on the graph
(:func:`controller_evidence`).
"""
from __future__ import annotations

from dataclasses import dataclass

from hcs_bag.bag_reader import Bag, RawMessage
from hcs_bag.qos import DURABILITY_TRANSIENT_LOCAL, RELIABILITY_BEST_EFFORT, parse_qos_yaml
from hcs_bag.topic_filter import TopicFilter


ACTUATOR_TOPICS = ('/hcs/servo/command', '/hcs/safety/estop')
SET_MODE_SERVICE = '/hcs/controller/set_mode'
CONTROLLER_NODE_NAMES = ('controller',)


def is_actuator_topic(topic: str) -> bool:
    """True for a topic whose messages move the valve or change the controller's mode."""
    return topic in ACTUATOR_TOPICS or topic == SET_MODE_SERVICE \
        or topic.startswith(SET_MODE_SERVICE + '/')


def controller_evidence(node_names, publishers, services, own_node: str) -> str:
    """Why a controller is on the graph ('' when nothing says so): a node named
    ``controller`` (any namespace), another node publishing an actuator topic, or the
    set_mode service offered. node_names: [(name, namespace)]; publishers:
    {topic: [node_name, ...]}; services: [service name]."""
    for name, ns in node_names:
        if name in CONTROLLER_NODE_NAMES:
            return f'node {ns.rstrip("/")}/{name} is on the graph'
    for topic, names in sorted(publishers.items()):
        others = sorted(n for n in names if n != own_node)
        if others:
            return f'{", ".join(others)} publishes {topic}'
    if SET_MODE_SERVICE in services:
        return f'the service {SET_MODE_SERVICE} is offered'
    return ''


@dataclass
class TopicPlan:
    topic: str
    type: str
    reliable: bool
    transient_local: bool
    count: int = 0


def load_plan(path: str, topic_filter: TopicFilter, start_offset_s: float = 0.0,
              actuators: bool = False, left_out: list | None = None):
    """(messages sorted by log time, {topic: TopicPlan}, first log time ns) of a file;
    actuator topics only when ``actuators``, else their names are appended to
    ``left_out`` (when given)."""
    bag = Bag(path)

    def wanted(topic):
        return topic_filter(topic) and (actuators or not is_actuator_topic(topic))
    msgs: list[RawMessage] = [m for m in bag.messages() if wanted(m.topic)]
    msgs.sort(key=lambda m: m.log_time_ns)
    topics: dict[str, TopicPlan] = {}
    for ch in bag.channels.values():
        if left_out is not None and not actuators and is_actuator_topic(ch.topic) \
                and ch.topic not in left_out:
            left_out.append(ch.topic)
        if not wanted(ch.topic) or ch.topic in topics:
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

