"""Waits for a graph's readiness signals (graph_spec.Ready) on its domain, in the
caller's process: its own rclpy context, subscriptions to the signal topics (raw,
nothing deserialised but /diagnostics), a client per signal service. Everything is
torn down once the signals are seen, so the waiter adds no load to the running graph."""
from __future__ import annotations

import importlib
import os
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from hcs_common import paths
from hcs_sim_tools.graph_spec import Ready


def _interface(type_name: str):
    """'hcs_msgs/msg/PlantTruth' -> the class."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class SignalWaiter:
    def __init__(self, domain_id: int, signals: list[Ready], name: str = 'hcs_readiness'):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(paths.fastdds_profile()))
        self.signals = list(dict.fromkeys(signals))
        self._seen: set[Ready] = set()
        self._lock = threading.Lock()
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        # best effort matches reliable and best-effort publishers alike
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self._clients = {}
        diag = [s for s in self.signals if s.kind == 'diagnostic']
        for sig in self.signals:
            if sig.kind == 'topic':
                self.node.create_subscription(_interface(sig.type), sig.name,
                                              lambda _m, s=sig: self._see(s), qos, raw=True)
            elif sig.kind == 'service':
                self._clients[sig] = self.node.create_client(_interface(sig.type), sig.name)
        if diag:
            from diagnostic_msgs.msg import DiagnosticArray
            names = {s.name: s for s in diag}

            def on_diag(arr):
                for st in arr.status:
                    if st.name in names:
                        self._see(names[st.name])
            self.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True, name='readiness-spin')
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - shutdown races end the spin
                return

    def _see(self, sig: Ready):
        with self._lock:
            self._seen.add(sig)

    def missing(self) -> list[Ready]:
        for sig, client in self._clients.items():
            if client.service_is_ready():
                self._see(sig)
        with self._lock:
            return [s for s in self.signals if s not in self._seen]

    def close(self):
        self._stop.set()
        self._thread.join(5.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:  # noqa: BLE001
            pass
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)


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
