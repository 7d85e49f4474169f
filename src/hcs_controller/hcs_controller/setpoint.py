"""Setpoint of the heave-compensation loop: desired relative velocity with a ramp.

The setpoint is the payload's vertical velocity relative to the target deck
(CONTRACTS.md: lowering at 0.3 m/s is -0.3). It moves from its start value towards
the target at no more than `ramp_mps2` (a rate limit, no overshoot), so a change of the
lowering speed never asks the winch for a velocity step. An optional first-order filter
(`filter_tc_s`) after the rate limit rounds the ramp's corners: the acceleration of the
setpoint then changes continuously instead of jumping by `ramp_mps2`, which would
excite the rope's axial mode (the payload on the elastic rope rings at
sqrt(EA / (L m)), ~13 rad/s at 20 m and 30 t, with only a few % damping).
"""
from __future__ import annotations

import math

import numpy as np


class SetpointRamp:
    """Rate-limited setpoint for N parallel loops (arrays of shape (N,))."""

    def __init__(self, target_mps: float, ramp_mps2: float, n: int = 1, filter_tc_s: float = 0.0):
        self.n = int(n)
        if not (filter_tc_s >= 0.0) or not math.isfinite(filter_tc_s):
            raise ValueError(f'setpoint_filter_tc_s must be finite and >= 0, got {filter_tc_s}')
        self.filter_tc_s = float(filter_tc_s)
        self._coef = None
        self.set_ramp(ramp_mps2)
        self.set_target(target_mps)
        self.reset(0.0)

    def set_target(self, target_mps: float) -> None:
        t = float(target_mps)
        if not math.isfinite(t):
            raise ValueError(f'setpoint_mps must be finite, got {target_mps}')
        self.target_mps = t

    def set_ramp(self, ramp_mps2: float) -> None:
        r = float(ramp_mps2)
        if not (r > 0.0) or math.isnan(r):
            raise ValueError(f'setpoint_ramp_mps2 must be > 0 (inf = a step), got {ramp_mps2}')
        self.ramp_mps2 = r

    def reset(self, value_mps=0.0) -> None:
        self.limited = np.broadcast_to(np.asarray(value_mps, dtype=float), (self.n,)).copy()
        self.value = self.limited.copy()

    def step(self, dt_s: float) -> np.ndarray:
        dt = float(dt_s)
        target, max_change, neg_change, alpha = self._coefficients(dt)
        # rate limit: clip(target - limited, -max_change, max_change) (np.clip without its wrapper)
        self.limited = self.limited + np.minimum(np.maximum(target - self.limited, neg_change), max_change)
        if self.filter_tc_s > 0.0:
            self.value = self.value + alpha * (self.limited - self.value)
        else:
            self.value = self.limited.copy()
        return self.value

    def _coefficients(self, dt: float):
        """(target, ramp * dt, -ramp * dt, dt / (t_f + dt)) as 0-d arrays (numpy is faster
        with them than with Python floats; same values), cached while the inputs stay."""
        key = (self.target_mps, self.ramp_mps2, self.filter_tc_s, dt)
        c = self._coef
        if c is None or c[0] != key:
            max_change = self.ramp_mps2 * dt
            alpha = dt / (self.filter_tc_s + dt) if self.filter_tc_s > 0.0 else 0.0
            c = self._coef = (key, tuple(np.asarray(v) for v in (self.target_mps, max_change,
                                                                  -max_change, alpha)))
        return c[1]

    @property
    def settled(self) -> bool:
        return bool(np.all(np.abs(self.value - self.target_mps) <= 1e-9))
