"""QoS profiles as rosbag2 stores them (ROS-free).

Channel metadata ``offered_qos_profiles`` is a YAML list with one entry per publisher,
enums in the integer form (rmw values), which both Humble and Jazzy ``ros2 bag play``
accept. Durations are ``{sec, nsec}``; infinite = 9223372036 s 854775807 ns.
"""
from __future__ import annotations

from dataclasses import dataclass

# rmw enum values
HISTORY_SYSTEM_DEFAULT, HISTORY_KEEP_LAST, HISTORY_KEEP_ALL = 0, 1, 2
RELIABILITY_SYSTEM_DEFAULT, RELIABILITY_RELIABLE, RELIABILITY_BEST_EFFORT = 0, 1, 2
DURABILITY_SYSTEM_DEFAULT, DURABILITY_TRANSIENT_LOCAL, DURABILITY_VOLATILE = 0, 1, 2
LIVELINESS_SYSTEM_DEFAULT, LIVELINESS_AUTOMATIC = 0, 1
INFINITE_NS = 2**63 - 1


@dataclass
class Qos:
    history: int = HISTORY_KEEP_LAST
    depth: int = 10
    reliability: int = RELIABILITY_RELIABLE
    durability: int = DURABILITY_VOLATILE
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: int = LIVELINESS_AUTOMATIC
    liveliness_lease_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False


def _dur(ns: int, indent: str) -> str:
    ns = max(0, int(ns))
    return f'\n{indent}  sec: {ns // 1_000_000_000}\n{indent}  nsec: {ns % 1_000_000_000}'


def qos_yaml(profiles: list[Qos]) -> str:
    """The ``offered_qos_profiles`` YAML text for a list of publisher profiles."""
    lines = []
    for q in profiles:
        lines.append(
            f'- history: {int(q.history)}\n'
            f'  depth: {int(q.depth)}\n'
            f'  reliability: {int(q.reliability)}\n'
            f'  durability: {int(q.durability)}\n'
            f'  deadline:{_dur(q.deadline_ns, "  ")}\n'
            f'  lifespan:{_dur(q.lifespan_ns, "  ")}\n'
            f'  liveliness: {int(q.liveliness)}\n'
            f'  liveliness_lease_duration:{_dur(q.liveliness_lease_ns, "  ")}\n'
            f'  avoid_ros_namespace_conventions: {"true" if q.avoid_ros_namespace_conventions else "false"}')
    return '\n'.join(lines)


def parse_qos_yaml(text: str) -> list[Qos]:
    """Inverse of :func:`qos_yaml` (also accepts the string enum form of Jazzy)."""
    import yaml
    names = {
        'history': {'system_default': 0, 'keep_last': 1, 'keep_all': 2},
        'reliability': {'system_default': 0, 'reliable': 1, 'best_effort': 2},
        'durability': {'system_default': 0, 'transient_local': 1, 'volatile': 2},
        'liveliness': {'system_default': 0, 'automatic': 1, 'manual_by_topic': 3},
    }
    out = []
    for item in yaml.safe_load(text) or []:
        def enum(key):
            v = item.get(key, 0)
            return names[key].get(str(v).lower(), 0) if isinstance(v, str) else int(v)

        def dur(key):
            d = item.get(key) or {}
            return int(d.get('sec', 0)) * 1_000_000_000 + int(d.get('nsec', 0))
        out.append(Qos(enum('history'), int(item.get('depth', 0)), enum('reliability'),
                       enum('durability'), dur('deadline'), dur('lifespan'), enum('liveliness'),
                       dur('liveliness_lease_duration'),
                       bool(item.get('avoid_ros_namespace_conventions', False))))
    return out


def adapt_to_offers(offers: list[Qos], depth: int) -> Qos:
    """Subscription QoS matching every publisher (what rosbag2 does): reliable only if
    all publishers are reliable, transient-local only if all are; keep-last ``depth``."""
    reliable = bool(offers) and all(o.reliability == RELIABILITY_RELIABLE for o in offers)
    transient = bool(offers) and all(o.durability == DURABILITY_TRANSIENT_LOCAL for o in offers)
    return Qos(history=HISTORY_KEEP_LAST, depth=depth,
               reliability=RELIABILITY_RELIABLE if reliable else RELIABILITY_BEST_EFFORT,
               durability=DURABILITY_TRANSIENT_LOCAL if transient else DURABILITY_VOLATILE)
