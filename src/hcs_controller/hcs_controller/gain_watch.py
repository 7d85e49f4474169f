"""Watch of the loop after a gain change, with rollback to the last good gains (ROS-free).

Every gain change while compensating (from the tuner or anyone else) is watched for
`window_s` of compensation. Two signs of a bad change trip it:
  - error growth: the RMS velocity error (a moving RMS over window_s / 5) rises above
    `growth_limit` x its RMS over the window before the change (and above
    `error_floor_mps`, so a well compensated loop's noise does not count);
  - a limit cycle at the rope mode: the spool command's energy in the band of the
    payload's axial mode w0 = w0_ref sqrt(L_ref / L) (a second-order band-pass centred
    there, Q = 2: the sea's 0.3-1.5 rad/s is an order below w0) rises above
    `band_ratio_limit` x its level before the change (and above `band_floor`). A
    change that takes the loop past its delay margin (gain_limits.py) rings exactly there.
The verdict comes as soon as either shows (from two rope-mode periods after the change:
the moving RMS starts as the plain mean of what it has seen), not only at the end of the
window. A trip hands back the last good
gains; surviving the window makes the new gains the good ones. A further change during a
watch is watched on its own, but the last good gains stay those from before the first.
Samples outside COMPENSATING neither count towards the window nor update the reference.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Verdict:
    rejected: tuple
    restore: tuple
    reason: str


class _BandPass:
    """RBJ band-pass (0 dB peak) at a centre frequency that may move, one sample at a time."""

    def __init__(self, q: float = 2.0):
        self.q = q
        self.z1 = self.z2 = 0.0
        self._key = None

    def _design(self, w0: float, dt: float):
        key = (round(w0, 1), round(dt, 5))
        if key != self._key:
            wd = min(w0 * dt, 0.9 * math.pi)
            alpha = math.sin(wd) / (2.0 * self.q)
            a0 = 1.0 + alpha
            self.b = (alpha / a0, 0.0, -alpha / a0)
            self.a = (-2.0 * math.cos(wd) / a0, (1.0 - alpha) / a0)
            self._key = key

    def step(self, x: float, w0: float, dt: float) -> float:
        self._design(w0, dt)
        b0, b1, b2 = self.b
        a1, a2 = self.a
        y = b0 * x + self.z1                     # transposed direct form II
        self.z1 = b1 * x - a1 * y + self.z2
        self.z2 = b2 * x - a2 * y
        return y


class _MovingMeanSquare:
    def __init__(self, tc_s: float):
        self.tc_s = tc_s
        self.value = 0.0
        self.time_s = 0.0

    def step(self, x2: float, dt: float) -> float:
        self.time_s += dt
        # first-order mean of x^2; starts as the plain mean until tc_s of samples
        a = dt / max(min(self.time_s, self.tc_s), dt)
        self.value += a * (x2 - self.value)
        return self.value

    def reset(self) -> None:
        self.value = 0.0
        self.time_s = 0.0


class GainWatch:
    def __init__(self, gains: tuple, *, window_s: float, growth_limit: float, error_floor_mps: float,
                 band_ratio_limit: float, band_floor: float, rope_mode_ref_radps: float,
                 rope_length_ref_m: float):
        for name, v in (('window_s', window_s), ('growth_limit', growth_limit),
                        ('band_ratio_limit', band_ratio_limit), ('rope_mode_ref_radps', rope_mode_ref_radps),
                        ('rope_length_ref_m', rope_length_ref_m)):
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f'gain watch: {name} must be finite and > 0, got {v}')
        self.window_s = float(window_s)
        self.growth_limit = float(growth_limit)
        self.error_floor_mps = float(error_floor_mps)
        self.band_ratio_limit = float(band_ratio_limit)
        self.band_floor = float(band_floor)
        self.w0_ref = float(rope_mode_ref_radps)
        self.length_ref_m = float(rope_length_ref_m)
        self.good = tuple(float(g) for g in gains)
        self.candidate: tuple | None = None
        self.watched_s = 0.0
        self.band = _BandPass()
        # reference levels (the window before a change) and the fast ones during a watch
        self.ref_e2 = _MovingMeanSquare(self.window_s)
        self.ref_b2 = _MovingMeanSquare(self.window_s)
        self.fast_e2 = _MovingMeanSquare(self.window_s / 5.0)
        self.fast_b2 = _MovingMeanSquare(self.window_s / 5.0)
        self.limits = (math.inf, math.inf)
        self.reference = (math.nan, math.nan)   # error and band RMS before the watched change
        # the first verdict: two periods of the rope mode (the band-pass and the moving RMS
        # see a ringing by then), or window_s / 5 if shorter
        self.min_verdict_s = min(self.window_s / 5.0, 2.0 * 2.0 * math.pi / self.w0_ref)
        self.watches = 0
        self.passed = 0
        self.rollbacks = 0
        self.last_verdict = ''

    @property
    def watching(self) -> bool:
        return self.candidate is not None

    def on_change(self, gains: tuple, compensating: bool) -> None:
        """New gains are active. While compensating they are watched; outside it they
        are the good gains (nothing to judge them on)."""
        gains = tuple(float(g) for g in gains)
        if not compensating and not self.watching:
            self.good = gains
            return
        if not self.watching:
            e_ref = math.sqrt(self.ref_e2.value)
            b_ref = math.sqrt(self.ref_b2.value)
            self.limits = (max(self.growth_limit * e_ref, self.error_floor_mps),
                           max(self.band_ratio_limit * b_ref, self.band_floor))
            self.reference = (e_ref, b_ref)
        self.candidate = gains
        self.watched_s = 0.0
        self.fast_e2.reset()
        self.fast_b2.reset()
        self.watches += 1

    def sample(self, error_mps: float, output: float, rope_length_m: float, compensating: bool,
               dt_s: float) -> Verdict | None:
        """One control period; a Verdict when the watched gains must be rolled back."""
        if not compensating or not (dt_s > 0) or not math.isfinite(error_mps) \
                or not math.isfinite(output):
            return None
        length = rope_length_m if math.isfinite(rope_length_m) and rope_length_m > 0 else self.length_ref_m
        w0 = self.w0_ref * math.sqrt(self.length_ref_m / length)
        b = self.band.step(output, w0, dt_s)
        if not self.watching:
            self.ref_e2.step(error_mps * error_mps, dt_s)
            self.ref_b2.step(b * b, dt_s)
            return None
        e2 = self.fast_e2.step(error_mps * error_mps, dt_s)
        b2 = self.fast_b2.step(b * b, dt_s)
        self.watched_s += dt_s
        if self.watched_s >= self.min_verdict_s:
            e_rms, b_rms = math.sqrt(e2), math.sqrt(b2)
            reason = None
            if e_rms > self.limits[0]:
                reason = (f'error growth: RMS {e_rms:.4f} m/s > {self.limits[0]:.4f} (RMS before '
                          f'{self.reference[0]:.4f})')
            elif b_rms > self.limits[1]:
                reason = (f'limit cycle at the rope mode ({w0:.1f} rad/s): band RMS {b_rms:.4f} '
                          f'> {self.limits[1]:.4f} (before {self.reference[1]:.4f})')
            if reason is not None:
                v = Verdict(self.candidate, self.good, reason + f' after {self.watched_s:.2f} s')
                self.candidate = None
                self.rollbacks += 1
                self.last_verdict = f'rolled back {_fmt(v.rejected)} -> {_fmt(v.restore)}: {v.reason}'
                # the reference restarts from the restored gains' behaviour
                self.ref_e2.reset()
                self.ref_b2.reset()
                return v
        if self.watched_s >= self.window_s:
            self.good = self.candidate
            self.candidate = None
            self.passed += 1
            self.last_verdict = f'kept {_fmt(self.good)} after {self.watched_s:.1f} s'
        return None


def _fmt(g: tuple) -> str:
    return 'kp={:g} ki={:g} kd={:g}'.format(*g)
