"""The accepted PID gain range, from the delay margin of the loop (ROS-free).

Loop model (the one of config/controller.yaml "Default gains" and of config/tuner.yaml's
bounds): the law's command u (rope speed / K) drives the rope at K u; the payload on the
elastic rope follows through its axial mode, so from u to the relative velocity

    G(s) = K w0^2 / (s^2 + 2 z w0 s + w0^2)

with the PID of eq. (15) (derivative through the first-order filter tau_d)

    C(s) = kp + ki / s + kd s / (tau_d s + 1)

and the transport delay of the real graph (sensor frame -> CAN -> driver -> DDS ->
controller -> DDS -> servo driver -> CAN) as a Pade(4) approximant of exp(-s T). The
closed loop is stable when every root of

    s (tau_d s + 1)(s^2 + 2 z w0 s + w0^2) D(s) + K w0^2 N(s) (kp s (tau_d s + 1) + ki (tau_d s + 1) + kd s^2)

lies in the left half plane (N/D the Pade numerator/denominator). The stable region in
(kp, ki, kd) is not a box; `stable_box` gives its bounding box on a grid (each gain's
largest stable value with some choice of the other two), rounded up to the grid. That is
the range the controller accepts: every gain set the analysis calls stable passes, and a
set inside the box that is not stable is what the gain watch (gain_watch.py) rolls back.
kd is the gain at the kd reference rope length (the law schedules it ~ L, which keeps the
margin at every rope length), so w0 is the rope mode at that length.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LoopModel:
    loop_gain_mps: float          # K
    rope_mode_radps: float        # w0 at the kd reference rope length
    rope_damping_ratio: float     # z
    derivative_filter_tc_s: float
    delay_s: float


# The design point (sources): K 2.97 m/s = rope_speed_gain_mps (config/controller.yaml);
# w0 = sqrt(EA / (L m)) = sqrt(1.1e8 N / (20 m x 30 t)) = 13.5 rad/s (config/plant.yaml rope
# EA, paper Table 1 load mass, kd_rope_length_ref_m 20 m); z 0.03 (config/plant.yaml rope
# damping, ~3 % at 22 m); tau_d 0.04 s = derivative_filter_tc_s; T 15 ms: the tuner's search
# box (config/tuner.yaml), a margin above its 20 ms model delay and well above the few ms
# the loop benchmark measures.
DESIGN_ROPE_LENGTH_M = 20.0     # the rope length of DESIGN's w0 (kd_rope_length_ref_m)
DESIGN = LoopModel(loop_gain_mps=2.97, rope_mode_radps=13.5, rope_damping_ratio=0.03,
                   derivative_filter_tc_s=0.04, delay_s=0.015)
# the grid the box is searched on (its resolution is the rounding of the box)
KP_GRID = np.linspace(0.0, 3.0, 61)        # 0.05
KI_GRID = np.linspace(0.0, 60.0, 61)       # 1.0
KD_GRID = np.linspace(0.0, 0.6, 61)        # 0.01


@dataclass(frozen=True)
class GainBox:
    kp_max: float
    ki_max: float
    kd_max: float

    def contains(self, kp: float, ki: float, kd: float) -> bool:
        return 0.0 <= kp <= self.kp_max and 0.0 <= ki <= self.ki_max and 0.0 <= kd <= self.kd_max


def pade(delay_s: float, order: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """(numerator, denominator) of the Pade approximant of exp(-s T), highest power first."""
    c = [math.factorial(2 * order - k) * math.factorial(order)
         / (math.factorial(2 * order) * math.factorial(k) * math.factorial(order - k))
         for k in range(order + 1)]
    num = np.array([c[k] * (-delay_s) ** k for k in range(order + 1)])[::-1]
    den = np.array([c[k] * delay_s ** k for k in range(order + 1)])[::-1]
    return num, den


def _char_terms(m: LoopModel):
    """Coefficient vectors (A, Bp, Bi, Bd): char(s) = A + kp Bp + ki Bi + kd Bd."""
    num, den = pade(m.delay_s)
    w0, z, tau, k = m.rope_mode_radps, m.rope_damping_ratio, m.derivative_filter_tc_s, m.loop_gain_mps
    mode = np.array([1.0, 2.0 * z * w0, w0 * w0])
    filt = np.array([tau, 1.0])
    a = np.polymul(np.polymul(np.polymul([1.0, 0.0], filt), mode), den)
    kn = k * w0 * w0 * num
    bp = np.polymul(kn, np.polymul([1.0, 0.0], filt))
    bi = np.polymul(kn, filt)
    bd = np.polymul(kn, [1.0, 0.0, 0.0])
    n = len(a)
    return tuple(np.pad(v, (n - len(v), 0)) for v in (a, bp, bi, bd))


def stable(kp, ki, kd, model: LoopModel = DESIGN) -> np.ndarray:
    """Bool array (broadcast shape of the gains): the delayed loop is stable."""
    kp, ki, kd = np.broadcast_arrays(*(np.asarray(g, dtype=float) for g in (kp, ki, kd)))
    a, bp, bi, bd = _char_terms(model)
    coef = (a + kp[..., None] * bp + ki[..., None] * bi + kd[..., None] * bd).reshape(-1, len(a))
    lead = coef[:, 0]
    monic = coef[:, 1:] / lead[:, None]
    deg = monic.shape[1]
    comp = np.zeros((coef.shape[0], deg, deg))
    comp[:, 0, :] = -monic
    comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
    roots = np.linalg.eigvals(comp)
    return (roots.real.max(axis=1) < 0.0).reshape(kp.shape)


# stable_box(DESIGN), stated here so that importing the settings table costs nothing (the
# search takes seconds); test_gain_limits recomputes it from the model
ACCEPTED = GainBox(kp_max=0.55, ki_max=15.0, kd_max=0.12)


@functools.lru_cache(maxsize=8)
def stable_box(model: LoopModel = DESIGN) -> GainBox:
    """Bounding box of the stable region on the grid, each bound rounded up one step."""
    kp, ki, kd = np.meshgrid(KP_GRID, KI_GRID[1:], KD_GRID, indexing='ij')   # ki > 0: no drift
    ok = stable(kp, ki, kd, model)
    if not ok.any():
        raise ValueError(f'no stable gains on the grid for {model}')

    def bound(grid, values):
        top = float(values[ok].max())
        i = int(np.searchsorted(grid, top))
        return float(grid[min(i + 1, len(grid) - 1)])
    return GainBox(kp_max=bound(KP_GRID, kp), ki_max=bound(KI_GRID, ki), kd_max=bound(KD_GRID, kd))
