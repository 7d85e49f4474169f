"""Servo command path and the servo driver's own watchdog (ROS-free).

`ServoCommandCore.command(spool, mode, t_s)` turns a controller command into the
signals of a SERVO_CMD frame, never an unsafe one:
  - non-finite spool -> 0 (counted `non_finite`), otherwise clamped to [-1, 1]
    (counted `clamped`);
  - unknown mode name -> FAULT with spool 0 (counted `unknown_mode`);
  - the brake is released only in COMPENSATING; in every other mode the spool is
    forced to 0 (counted `forced_zero` when the controller asked for non-zero),
    as CONTRACTS.md states for HOLD/FAULT/STOP and the brake implies otherwise.
`set_estop(active)`: while an E-stop frame on the bus says active, every command
becomes spool 0 / STOP / brake engaged (counted `estop_overrides`), whatever the
controller sends: a second path to a safe output, independent of the controller.
`check(t_s)` is the watchdog: when no command arrived for `timeout_s` (also from
start-up), it trips and yields a spool-0/HOLD/brake-engaged frame every
`resend_period_s` until a command arrives again. Servo_Cmd_Status is always 0
(OK): every frame this core yields is a valid, safe command, and an amplifier may
(the simulated one does) reject command frames with a non-zero status. The trip
and the alterations are reported on /diagnostics (stats()).
"""
from __future__ import annotations

import math

from hcs_common.modes import MODE_ENUM, MODES

STATUS_OK = 0  # Servo_Cmd_Status of every frame sent


def cmd_signals(spool: float, mode: int, brake_release: bool) -> dict:
    return {'Servo_SpoolCommand': float(spool), 'Servo_Mode': int(mode),
            'Servo_BrakeRelease': 1 if brake_release else 0}


class ServoCommandCore:
    def __init__(self, timeout_s: float, resend_period_s: float, t0_s: float):
        if not (timeout_s > 0 and resend_period_s > 0):
            raise ValueError('servo watchdog: timeout_s and resend_period_s must be > 0')
        self.timeout_s = float(timeout_s)
        self.resend_period_s = float(resend_period_s)
        self._last_cmd_t = float(t0_s)
        self._last_resend_t = -math.inf
        self.tripped = False
        self.commands = 0
        self.non_finite = 0
        self.clamped = 0
        self.unknown_mode = 0
        self.forced_zero = 0
        self.watchdog_trips = 0
        self.watchdog_frames = 0
        self.last_spool = 0.0
        self.last_mode = 'IDLE'
        self.estop_active = False
        self.estop_overrides = 0

    def set_estop(self, active: bool) -> tuple[dict, int] | None:
        """E-stop state from the bus; on activation, the STOP frame to send now."""
        was, self.estop_active = self.estop_active, bool(active)
        if self.estop_active and not was:
            self.last_spool = 0.0
            self.last_mode = 'STOP'
            return cmd_signals(0.0, MODE_ENUM['STOP'], False), STATUS_OK
        return None

    def command(self, spool, mode: str, t_s: float) -> tuple[dict, int]:
        """(SERVO_CMD signals, status nibble) for one controller command."""
        self.commands += 1
        try:
            u = float(spool)
        except (TypeError, ValueError):
            u = math.nan
        if not math.isfinite(u):
            self.non_finite += 1
            u = 0.0
        elif u > 1.0 or u < -1.0:
            self.clamped += 1
            u = 1.0 if u > 1.0 else -1.0
        m = MODE_ENUM.get(mode)
        if m is None:
            self.unknown_mode += 1
            m = MODE_ENUM['FAULT']
        if self.estop_active:
            if u != 0.0 or m != MODE_ENUM['STOP']:
                self.estop_overrides += 1
            u, m = 0.0, MODE_ENUM['STOP']
        release = m == MODE_ENUM['COMPENSATING']
        if not release and u != 0.0:
            self.forced_zero += 1
            u = 0.0
        self._last_cmd_t = float(t_s)
        self.tripped = False
        self.last_spool = u
        self.last_mode = MODES[m]
        return cmd_signals(u, m, release), STATUS_OK

    def check(self, t_s: float) -> tuple[dict, int] | None:
        """Watchdog tick: a safe frame to send now, or None."""
        if t_s - self._last_cmd_t < self.timeout_s:
            return None
        if not self.tripped:
            self.tripped = True
            self.watchdog_trips += 1
            self._last_resend_t = -math.inf
        if t_s - self._last_resend_t < self.resend_period_s:
            return None
        self._last_resend_t = t_s
        self.watchdog_frames += 1
        self.last_spool = 0.0
        self.last_mode = 'HOLD'
        return cmd_signals(0.0, MODE_ENUM['HOLD'], False), STATUS_OK

    def next_deadline(self, t_s: float) -> float:
        """Seconds until check() may have something to do."""
        if not self.tripped:
            return max(0.0, self._last_cmd_t + self.timeout_s - t_s)
        return max(0.0, self._last_resend_t + self.resend_period_s - t_s)

    def stats(self) -> dict:
        return {'commands': self.commands, 'non_finite_commands': self.non_finite,
                'clamped_commands': self.clamped, 'unknown_mode_commands': self.unknown_mode,
                'forced_zero_commands': self.forced_zero, 'estop_active': self.estop_active,
                'estop_overrides': self.estop_overrides, 'watchdog_tripped': self.tripped,
                'watchdog_trips': self.watchdog_trips, 'watchdog_frames': self.watchdog_frames,
                'last_spool': self.last_spool, 'last_mode': self.last_mode}
