"""Message rate over a window of arrival times, as `ros2 topic hz` reports it (ROS-free)."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class RateStats:
    rate_hz: float
    min_s: float
    max_s: float
    std_s: float
    window: int        # arrival times the figures are from

    def text(self) -> str:
        return (f'average rate: {self.rate_hz:.3f}\n\tmin: {self.min_s:.3f}s max: '
                f'{self.max_s:.3f}s std dev: {self.std_s:.5f}s window: {self.window}')


class RateWindow:
    """The last `window` arrival times (seconds, any monotonic clock)."""

    def __init__(self, window: int = 10_000):
        if window < 2:
            raise ValueError(f'window: {window} arrivals give no interval (at least 2)')
        self.times: deque[float] = deque(maxlen=window)
        self.total = 0

    def add(self, t_s: float) -> None:
        self.times.append(t_s)
        self.total += 1

    def stats(self) -> RateStats | None:
        """None until two arrivals were seen. The rate is intervals over their span
        (mean interval inverted), as ros2 prints it."""
        if len(self.times) < 2:
            return None
        t = list(self.times)
        d = [b - a for a, b in zip(t, t[1:])]
        mean = (t[-1] - t[0]) / len(d)
        std = math.sqrt(sum((x - mean) ** 2 for x in d) / len(d))
        return RateStats(1.0 / mean if mean > 0 else math.inf, min(d), max(d), std, len(t))
