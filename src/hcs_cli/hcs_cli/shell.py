"""The rclpy side of `hcs`: one hidden node, graph look-ups that wait for discovery,
and type resolution. Imported only by the verbs that talk to the graph.

A fresh process sees the graph only once discovery has run: the other participants
answer with their periodic announcement (every 3 s, Fast DDS's default), later on a
loaded machine. A look-up of one name returns as soon as it is seen and concludes
"unknown" only after `spin_time_s` (default 5 s, --spin-time or HCS_SPIN_TIME); a
list waits `spin_time_s` and then until the graph has been quiet for QUIET_S.
"""
from __future__ import annotations

import importlib
import os
import re
import time

from hcs_cli.errors import Failed, Usage

# What scripts/env.sh sets; a shell that did not source it gets the same safe
# defaults (discovery stays on this machine).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')

import rclpy  # noqa: E402
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy)

QUIET_S = 1.0
_SRV_RE = re.compile(r'([a-z][a-z0-9_]*)/(?:srv/)?([A-Z][A-Za-z0-9]*)\Z')


def _check_ok() -> None:
    """rclpy's SIGINT handler shuts the context down: end the verb as Ctrl-C does."""
    if not rclpy.ok():
        raise KeyboardInterrupt


def absolute(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def _hidden(name: str) -> bool:
    return any(part.startswith('_') for part in name.split('/') if part)


class Session:
    """One hidden node on the caller's ROS_DOMAIN_ID; use as a context manager."""

    def __init__(self, spin_time_s: float = 5.0):
        self.spin_time_s = float(spin_time_s)
        self._t0 = time.monotonic()
        rclpy.init(args=[])
        self.node = rclpy.create_node(f'_hcs_cli_{os.getpid()}', start_parameter_services=False,
                                      enable_rosout=False)
        from hcs_common.executors import make_executor
        self.executor = make_executor('events')   # less CPU per callback: hz keeps up at 200 Hz
        self.executor.add_node(self.node)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            if rclpy.ok():
                rclpy.shutdown()

    # ------------------------------------------------------------ spinning
    def spin_for(self, duration_s: float) -> None:
        end = time.monotonic() + duration_s
        while True:
            _check_ok()
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def spin_until(self, predicate, timeout_s: float | None) -> bool:
        """Spin until predicate() is true (True) or timeout_s passed (False; None = never)."""
        end = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            _check_ok()
            if predicate():
                return True
            if end is not None and time.monotonic() >= end:
                return False
            self.executor.spin_once(timeout_sec=0.05 if end is None else
                                    max(0.0, min(0.05, end - time.monotonic())))

    def _graph_key(self):
        n = self.node
        return (tuple(sorted(t for t, _ in n.get_topic_names_and_types())),
                tuple(sorted(n.get_node_names_and_namespaces())),
                tuple(sorted(s for s, _ in n.get_service_names_and_types())))

    def discovered(self, quiet_s: float = QUIET_S) -> None:
        """Spin until spin_time_s since the session began and the graph has not changed
        for quiet_s (participants are discovered one by one, up to ~1 s apart under
        load), at most 3 * spin_time_s."""
        cap = self._t0 + 3 * self.spin_time_s
        key, changed = self._graph_key(), time.monotonic()
        while True:
            _check_ok()
            now = time.monotonic()
            if now >= cap or (now - self._t0 >= self.spin_time_s and now - changed >= quiet_s):
                return
            self.executor.spin_once(timeout_sec=0.05)
            k = self._graph_key()
            if k != key:
                key, changed = k, time.monotonic()

    def _look_up(self, find):
        """find() -> value or None, retried until spin_time_s since the session began."""
        found = [None]

        def pred():
            found[0] = find()
            return found[0] is not None
        self.spin_until(pred, max(0.0, self.spin_time_s - (time.monotonic() - self._t0)))
        return found[0] if found[0] is not None else find()

    # ------------------------------------------------------------ graph
    def topics(self, hidden: bool = False) -> dict[str, list[str]]:
        return {n: list(t) for n, t in self.node.get_topic_names_and_types()
                if hidden or not _hidden(n)}

    def topic_types(self, name: str) -> list[str]:
        """The types of topic `name` (some publisher or subscriber has it); Usage when
        none is seen within spin_time_s."""
        name = absolute(name)
        types = self._look_up(lambda: self.topics(hidden=True).get(name))
        if not types:
            raise Usage(f"unknown topic '{name}'; topics: {', '.join(sorted(self.topics())) or 'none seen'}")
        return types

    def nodes(self) -> list[tuple[str, str]]:
        """(name, namespace) of every visible node but this one."""
        own = self.node.get_name()
        return sorted((n, ns) for n, ns in self.node.get_node_names_and_namespaces()
                      if n != own and not n.startswith('_'))

    @staticmethod
    def full_name(name: str, ns: str) -> str:
        return (ns.rstrip('/') + '/' + name) if ns else '/' + name

    def resolve_node(self, name: str) -> tuple[str, str]:
        """(name, namespace) of node `name` ('controller' or '/controller'); Usage when
        no such node is seen within spin_time_s."""
        want = absolute(name)

        def find():
            for n, ns in self.nodes():
                if self.full_name(n, ns) == want:
                    return n, ns
            return None
        hit = self._look_up(find)
        if hit is None:
            known = ', '.join(self.full_name(n, ns) for n, ns in self.nodes()) or 'none seen'
            raise Usage(f"unknown node '{want}'; nodes: {known}")
        return hit

    def services(self, hidden: bool = False) -> dict[str, list[str]]:
        return {n: list(t) for n, t in self.node.get_service_names_and_types()
                if hidden or not _hidden(n)}

    def service_types(self, name: str) -> list[str]:
        name = absolute(name)
        types = self._look_up(lambda: self.services().get(name))
        if not types:
            raise Usage(f"unknown service '{name}'; services: "
                        f"{', '.join(sorted(self.services())) or 'none seen'}")
        return types

    def call(self, client, request, timeout_s: float):
        """The response of one service call; Failed when it does not come in timeout_s."""
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout_s):
            client.remove_pending_request(future)
            raise Failed(f'service {client.srv_name}: no response in {timeout_s:g} s')
        if future.exception() is not None:
            raise Failed(f'service {client.srv_name}: {future.exception()}')
        return future.result()

    def wait_for_service(self, client, timeout_s: float, code_if_missing: int = 2) -> None:
        if not self.spin_until(client.service_is_ready, timeout_s):
            raise (Usage if code_if_missing == 2 else Failed)(
                f"service '{client.srv_name}' is not offered on ROS_DOMAIN_ID="
                f"{os.environ.get('ROS_DOMAIN_ID', '0')}")


def message_class(type_name: str):
    """pkg/msg/Type -> class; Usage naming the type otherwise."""
    from hcs_bag.typesupport import get_message
    try:
        return get_message(type_name)
    except LookupError as exc:
        raise Usage(f'unknown message type: {exc}') from None


def service_class(type_name: str):
    """pkg/srv/Type -> class; Usage naming the type otherwise."""
    m = _SRV_RE.match(type_name or '')
    if not m:
        raise Usage(f"not a service type name: '{type_name}' (expected pkg/srv/Type)")
    try:
        return getattr(importlib.import_module(f'{m.group(1)}.srv'), m.group(2))
    except (ImportError, AttributeError):
        raise Usage(f"unknown service type '{type_name}': not installed") from None


def qos_for_publishers(session: Session, topic: str, depth: int = 100) -> QoSProfile:
    """A subscription QoS every publisher of `topic` can serve: reliable only when all
    are, transient local only when all are (what ros2 topic echo adapts to)."""
    infos = session.node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                  for i in infos)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
