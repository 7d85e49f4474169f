"""Waits for a graph's readiness signals (graph_spec.Ready) on its domain, in the
caller's process: a Probe (its own rclpy context and spinning thread) with
/diagnostics for the diagnostic signals, raw subscriptions (nothing deserialised) to
the signal topics and a client per signal service. All of it is torn down once the
signals are seen, so the waiter adds no load to the running graph."""
from __future__ import annotations

import importlib
import threading
import time

from rclpy.qos import QoSProfile, ReliabilityPolicy

from hcs_sim_tools.graph_spec import Ready
from hcs_sim_tools.probe import Probe


def _interface(type_name: str):
    """'hcs_msgs/msg/PlantTruth' -> the class."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class SignalWaiter:
    def __init__(self, domain_id: int, signals: list[Ready], name: str = 'hcs_readiness'):
        self.signals = list(dict.fromkeys(signals))
        diag = any(s.kind == 'diagnostic' for s in self.signals)
        self.probe = Probe(domain_id, name=name, topics=('diagnostics',) if diag else ())
        self._seen: set[Ready] = set()
        self._lock = threading.Lock()
        # best effort matches reliable and best-effort publishers alike
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self._clients = {}
        for sig in self.signals:
            if sig.kind == 'topic':
                self.probe.node.create_subscription(_interface(sig.type), sig.name,
                                                    lambda _m, s=sig: self._see(s), qos, raw=True)
            elif sig.kind == 'service':
                self._clients[sig] = self.probe.node.create_client(_interface(sig.type), sig.name)

    def _see(self, sig: Ready):
        with self._lock:
            self._seen.add(sig)

    def missing(self) -> list[Ready]:
        for sig in self.signals:
            if sig.kind == 'diagnostic' and sig.name in self.probe.diag_times:
                self._see(sig)
            elif sig.kind == 'service' and self._clients[sig].service_is_ready():
                self._see(sig)
        with self._lock:
            return [s for s in self.signals if s not in self._seen]

    def close(self):
        self.probe.close()


def _tail(graph, name: str, n: int = 1500) -> str:
    proc = graph.procs.get(name)
    return proc.log_text()[-n:] if proc else ''


def wait_for_signals(graph, signals: list[tuple[str, Ready]], timeout_s: float,
                     interval_s: float = 0.1) -> None:
    """Until every (node, signal) was seen; NodeDied when a node of `graph` exits
    first, TimeoutError after timeout_s: both name the nodes and their logs."""
    from hcs_sim_tools.graph import NodeDied
    waiter = SignalWaiter(graph.domain.domain_id, [s for _n, s in signals]) if signals else None
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            failed = graph.failed()
            if failed:
                raise NodeDied('; '.join(
                    f'node {n!r} exited (code {rc}) before the graph was up; log: '
                    f'{graph.procs[n].log_path}\n{_tail(graph, n)}' for n, rc in failed))
            missing = set(waiter.missing()) if waiter else set()
            if not missing:
                return
            if time.monotonic() > deadline:
                late = [(n, s) for n, s in signals if s in missing]
                raise TimeoutError(f'graph not up after {timeout_s:.0f} s: ' + '; '.join(
                    f'{n} ({s} never seen; log: {graph.procs[n].log_path})' for n, s in late))
            time.sleep(interval_s)
    finally:
        if waiter is not None:
            waiter.close()
