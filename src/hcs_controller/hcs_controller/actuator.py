"""Is the actuator doing what the controller commands? (ROS-free)

The servo driver publishes its own state and the amplifier's feedback (hcs_msgs/
ServoStatus, from SERVO_STATUS frames). `ActuatorMonitor.check(now, releasing)` names
what is wrong, '' when nothing is:
  - the status stopped (none for `status_timeout_s` after one was seen: the servo
    driver died or restarted), or the amplifier's SERVO_STATUS stopped after the servo
    driver had reported it (`amp_seen` fell);
  - the servo driver latched a trip (watchdog, E-stop, a refused command) or the
    amplifier latched its fault: spool 0 and brake engaged until RESET, whatever is
    commanded;
  - while the controller asks for the brake released (`releasing`) for longer than
    `grace_s`: the servo driver does not release it, or the amplifier reports its
    brake engaged.
Before the first status nothing is checked (a graph without a servo driver).
`blocking()` is what refuses COMPENSATING: a latch that only RESET clears.
The node turns a reason into FAULT with FAULT_ACTUATOR while compensating and makes the
law brake at once (its output then follows the held valve: 0), so re-entering
COMPENSATING primes the PID from the measured state, not from a stalled integrator.
"""
from __future__ import annotations

import math


class ActuatorMonitor:
    def __init__(self, status_timeout_s: float, grace_s: float):
        if not (status_timeout_s > 0 and grace_s >= 0):
            raise ValueError('status_timeout_s must be > 0 and grace_s >= 0')
        self.status_timeout_s = float(status_timeout_s)
        self.grace_s = float(grace_s)
        self.status: dict | None = None
        self.last_s: float | None = None
        self.statuses = 0
        self.amp_ever_seen = False
        self._release_since: float | None = None

    def on_status(self, status: dict, now_s: float) -> None:
        self.status = status
        self.last_s = float(now_s)
        self.statuses += 1
        self.amp_ever_seen |= bool(status['amp_seen'])

    def age(self, now_s: float) -> float:
        return math.inf if self.last_s is None else float(now_s) - self.last_s

    def blocking(self) -> str:
        st = self.status
        if st is None:
            return ''
        if st['latched']:
            return f"servo driver latched ({st['latch_reason']})"
        if st['amp_seen'] and st['amp_fault_latched']:
            return 'amplifier fault latched'
        return ''

    def check(self, now_s: float, releasing: bool) -> str:
        if self.status is None:
            return ''
        if self.age(now_s) > self.status_timeout_s:
            return f'servo status lost ({self.age(now_s):.3f} s)'
        why = self.blocking()
        if why:
            return why
        if self.amp_ever_seen and not self.status['amp_seen']:
            return 'amplifier status lost'
        if not releasing:
            self._release_since = None
            return ''
        if self._release_since is None:
            self._release_since = float(now_s)
        if now_s - self._release_since <= self.grace_s:
            return ''
        st = self.status
        if not st['brake_released_sent']:
            return f"servo driver holds the brake (sends {st['mode_sent']})"
        if st['amp_seen'] and st['amp_brake_engaged']:
            return 'amplifier brake engaged'
        return ''
