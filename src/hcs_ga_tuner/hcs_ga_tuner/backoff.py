"""Exponential back-off for retrying a rejected or unanswered gain update (ROS-free)."""
from __future__ import annotations

from hcs_ga_tuner.ga_base import check_float


class Backoff:
    """``ready(now)`` is False until ``initial_s * 2**(failures-1)`` (capped at max_s) has
    passed since the last failure; ``success()`` resets it."""

    def __init__(self, initial_s: float = 1.0, max_s: float = 30.0):
        self.initial_s = check_float(initial_s, 'retry_backoff_initial_s', 'tuner', 0.0, lo_exclusive=True)
        self.max_s = check_float(max_s, 'retry_backoff_max_s', 'tuner', self.initial_s)
        self.failures = 0
        self._not_before = float('-inf')

    @property
    def delay_s(self) -> float:
        if self.failures == 0:
            return 0.0
        return min(self.max_s, self.initial_s * 2.0 ** (self.failures - 1))

    def ready(self, now_s: float) -> bool:
        return now_s >= self._not_before

    def wait_s(self, now_s: float) -> float:
        return max(0.0, self._not_before - now_s)

    def failure(self, now_s: float) -> float:
        self.failures += 1
        self._not_before = now_s + self.delay_s
        return self.delay_s

    def success(self) -> None:
        self.failures = 0
        self._not_before = float('-inf')
