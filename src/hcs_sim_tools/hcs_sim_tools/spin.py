"""Spin an rclpy executor from a background thread (in-process node tests)."""
from __future__ import annotations

import threading
from typing import Callable


def spin_in_background(executor, period_s: float = 0.01) -> Callable[[], None]:
    """Spin `executor` (spin_once every `period_s` at most) from a daemon thread until the
    returned stop() is called; stop() waits for the thread (up to 5 s), so that nodes can
    be destroyed after it without racing the executor."""
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=period_s)

    th = threading.Thread(target=spin, name='test-spin', daemon=True)
    th.start()

    def stop_spinning():
        stop.set()
        th.join(5.0)

    return stop_spinning
