"""What the operator's page shows, kept from the controller's status (ROS-free).

`update(...)` takes the fields of one ControllerStatus; the relative velocity and its
set speed are kept as samples at most every 1/`sample_hz` over the last `window_s`
(the plot), the mode, faults, gains and gains revision as the latest values.
`snapshot(since)` is the JSON the page polls or receives: the latest values and the
samples newer than `since` (a sequence number, so a page gets each sample once).
"""
from __future__ import annotations

import math
import threading
import time
from collections import deque


class OperatorState:
    def __init__(self, window_s: float, sample_hz: float):
        self.window_s = window_s
        self.period_s = 1.0 / sample_hz
        self._samples: deque = deque(maxlen=max(2, int(math.ceil(window_s * sample_hz)) + 2))
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._seq = 0
        self._last_sample_t = -math.inf
        self.latest: dict = {}
        self.updates = 0
        self.last_update_mono = 0.0

    def due(self, t_s: float) -> bool:
        """True when a sample at t_s would be kept (the caller can skip decoding otherwise)."""
        return t_s - self._last_sample_t >= self.period_s

    def update(self, t_s: float, *, mode: str, faults, fault_flags: int, setpoint_mps: float,
               measurement_mps: float, output: float, kp: float, ki: float, kd: float,
               gains_revision: int, compensating: bool) -> None:
        with self._lock:
            # a non-finite value is null (the page's JSON stays valid; it shows '-')
            self.latest = {'mode': mode, 'faults': list(faults), 'fault_flags': int(fault_flags),
                           'setpoint_mps': _finite(setpoint_mps),
                           'measurement_mps': _finite(measurement_mps), 'output': _finite(output),
                           'kp': _finite(kp), 'ki': _finite(ki), 'kd': _finite(kd),
                           'gains_revision': int(gains_revision), 'compensating': bool(compensating),
                           't_s': t_s}
            self.updates += 1
            self.last_update_mono = time.monotonic()
            if self.due(t_s):
                self._last_sample_t = t_s
                self._seq += 1
                self._samples.append((self._seq, t_s, _finite(measurement_mps), _finite(setpoint_mps)))
            self._changed.notify_all()

    def wait(self, seq: int, timeout_s: float) -> None:
        """Block until a sample newer than `seq` exists or timeout_s passed."""
        with self._changed:
            if self._seq <= seq:
                self._changed.wait(timeout_s)

    def snapshot(self, since: int = 0) -> dict:
        with self._lock:
            t_from = self._samples[-1][1] - self.window_s if self._samples else 0.0
            samples = [s for s in self._samples if s[0] > since and s[1] >= t_from]
            seq = self._seq
            latest = dict(self.latest)
            age = time.monotonic() - self.last_update_mono if self.updates else None
        return {'seq': seq, 'window_s': self.window_s, 'latest': latest,
                'status_age_s': None if age is None else round(age, 3),
                # [t_s, relative velocity, setpoint] (m/s)
                'samples': [[t, m, sp] for _, t, m, sp in samples]}


def _finite(x: float):
    return x if math.isfinite(x) else None
