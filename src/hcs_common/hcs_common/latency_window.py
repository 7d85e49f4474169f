"""A rolling window of latency samples and its percentiles (ROS-free).

The servo driver keeps one: the time from a sensor frame's receive in the driver to the
servo frame computed from it leaving for the bus (ServoCommand.measurement_stamp_ns),
reported on /diagnostics. Samples are seconds; figures are ms."""
from __future__ import annotations

import math
from collections import deque

import numpy as np


class LatencyWindow:
    def __init__(self, size: int = 2000):
        if size < 1:
            raise ValueError(f'latency window size must be >= 1, got {size}')
        self._samples: deque[float] = deque(maxlen=size)
        self.total = 0          # samples ever added
        self.rejected = 0       # negative or non-finite (clock stepped, bad stamp)

    def add(self, latency_s: float) -> bool:
        if not math.isfinite(latency_s) or latency_s < 0.0:
            self.rejected += 1
            return False
        self._samples.append(latency_s)
        self.total += 1
        return True

    def stats(self, prefix: str = '') -> dict:
        """{prefix}p50_ms, p99_ms, max_ms over the window (NaN when empty), {prefix}n
        (window), {prefix}total, {prefix}rejected."""
        a = np.fromiter(self._samples, float, len(self._samples)) * 1e3
        if a.size:
            p50, p99 = np.percentile(a, [50, 99])
            figs = (float(p50), float(p99), float(a.max()))
        else:
            figs = (math.nan,) * 3
        out = dict(zip(('p50_ms', 'p99_ms', 'max_ms'), (round(f, 3) for f in figs)))
        out.update(n=int(a.size), total=self.total, rejected=self.rejected)
        return {prefix + k: v for k, v in out.items()}
