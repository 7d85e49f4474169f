"""Setpoint of the heave-compensation loop: desired relative velocity with a ramp.

The setpoint is the payload's vertical velocity relative to the target deck
(CONTRACTS.md: lowering at 0.3 m/s is -0.3). It moves from its start value towards
the target at no more than `ramp_mps2` (a first-order rate limit, no overshoot), so a
change of the lowering speed never asks the winch for a velocity step.
"""
from __future__ import annotations

import math

import numpy as np


class SetpointRamp:
    """Rate-limited setpoint for N parallel loops (arrays of shape (N,))."""

    def __init__(self, target_mps: float, ramp_mps2: float, n: int = 1):
        self.n = int(n)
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
        self.value = np.broadcast_to(np.asarray(value_mps, dtype=float), (self.n,)).copy()

    def step(self, dt_s: float) -> np.ndarray:
        max_change = self.ramp_mps2 * float(dt_s)
        self.value = self.value + np.clip(self.target_mps - self.value, -max_change, max_change)
        return self.value

    @property
    def settled(self) -> bool:
        return bool(np.all(self.value == self.target_mps))
