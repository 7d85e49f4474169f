"""Controlled stop of the winch (ROS-free): the rope speed command ramps to 0 at a
fixed deceleration before the brake closes.

The law's command u is the rope speed asked for divided by K (`rope_speed_gain_mps`,
the loop gain both ways through the valve map), so a rope deceleration a is a ramp of u
at a / K per second. A step of the spool to 0 instead stops the drum within the valve's
few ms: hoisting, the payload flies on and the rope goes slack (then snatches); paying
out, the rope takes the payload's momentum as a tension peak.

Why the deceleration is bounded (the default in config/controller.yaml is sized there):
the payload of mass m hangs on the elastic rope, axial mode w0 = sqrt(EA / (L m)). A
deceleration a of the drum that starts as a step drives the payload's acceleration as
a (1 - cos w0 t): up to 2 a (the rope mode is 2-5 % damped). While hoisting, the rope
tension is m (g - a_payload,down); it reaches 0 (slack) when the payload's downward
acceleration reaches g. With the crane tip's own heave acceleration a_tip on top, the
rope stays taut while 2 a + a_tip < g.
"""
from __future__ import annotations

import math

import numpy as np


class StopRamp:
    """u -> 0 at `deceleration_mps2` of rope speed, for (N,) arrays of commands."""

    def __init__(self, deceleration_mps2: float, rope_speed_gain_mps: float):
        a, k = float(deceleration_mps2), float(rope_speed_gain_mps)
        if not (a > 0.0 and math.isfinite(a)):
            raise ValueError(f'stop_deceleration_mps2 must be finite and > 0, got {deceleration_mps2}')
        if not (k > 0.0 and math.isfinite(k)):
            raise ValueError(f'rope_speed_gain_mps must be finite and > 0, got {rope_speed_gain_mps}')
        self.deceleration_mps2 = a
        self.rate_per_s = a / k          # of u (rope speed / K)

    def step(self, command: np.ndarray, dt_s: float) -> np.ndarray:
        """The command one period later: |u| reduced by rate * dt, exactly 0 at the end
        (never past 0: no reversal)."""
        u = np.asarray(command, dtype=float)
        left = np.maximum(np.abs(u) - self.rate_per_s * float(dt_s), 0.0)
        return np.sign(u) * left

    def duration_s(self, command) -> float:
        """Time the stop from `command` takes (the largest element)."""
        return float(np.max(np.abs(np.asarray(command, dtype=float)))) / self.rate_per_s
