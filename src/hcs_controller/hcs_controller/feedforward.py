"""Feedforward of the crane tip's vertical motion relative to the target deck.

Crane tip position in the world frame, eq. (4) with the small-angle transform T_O of
eq. (5):  z_AG = z_OM - theta * x_AM + phi * y_AM + z_AM, so its vertical velocity is

    vz_tip = heave_rate - pitch_rate * x_A + roll_rate * y_A               (d/dt of eq. 4)

with (x_A, y_A) the crane tip's lever arm from the MRU reference point in the vessel
frame (x to the bow, z up; roll phi about x, pitch theta about y).

The payload hangs from the tip, so with rope speed s (> 0 paying out) its vertical
velocity is vz_tip - s. The spool command u moves the rope at s = -K u (K = rope speed
at full spool opening, `rope_speed_gain_mps`; +u hoists, CONTRACTS.md), so the
command that cancels the tip motion is

    u_ff = -gain * vz_tip / K.

Sources (setting `feedforward_source`):
- 'mru': vz_tip above. The target deck's own motion is not known to the crane
  vessel's MRU: the feedback on the relative-velocity sensor removes it (and whatever
  the feedforward misses), so between two moving vessels this leaves the deck's share
  to the PID.
- 'deck_range': the boom-tip range sensor's rate d/dt (z_tip - z_deck) =
  vz_tip - vz_deck (sensor key `tip_deck_rate_mps`; DBC frame DECK_RANGE). It is what
  the payload must follow relative to the deck, and it does not depend on the winch
  (the sensor sits on the boom tip, not on the payload), so feeding it forward closes
  no loop: u_ff = -gain * (vz_tip - vz_deck) / K. Where it is not finite (sensor
  absent, stale or faulty: the controller passes NaN) the MRU value is used instead
  and counted in `fallbacks`.
"""
from __future__ import annotations

import numpy as np


def crane_tip_vz_mps(sensors: dict, lever_x_m: float, lever_y_m: float) -> np.ndarray:
    """Vertical velocity of the crane tip from MRU rates (d/dt of eq. 4-5)."""
    heave_rate = np.asarray(sensors['heave_rate_mps'], dtype=float)
    vz = heave_rate
    if lever_x_m:
        vz = vz - np.asarray(sensors['pitch_rate_radps'], dtype=float) * lever_x_m
    if lever_y_m:
        vz = vz + np.asarray(sensors['roll_rate_radps'], dtype=float) * lever_y_m
    return vz


SOURCES = ('mru', 'deck_range')


def tip_deck_vz_mps(sensors: dict, lever_x_m: float, lever_y_m: float, source: str) -> tuple:
    """(velocity the feedforward cancels, number of elements that fell back to the MRU)."""
    if source == 'deck_range':
        rate = sensors.get('tip_deck_rate_mps')
        if rate is not None:
            rate = np.asarray(rate, dtype=float)
            if np.isfinite(rate.sum()):          # every element valid: the MRU is not needed
                return rate, 0
            ok = np.isfinite(rate)
            vz_tip = crane_tip_vz_mps(sensors, lever_x_m, lever_y_m)
            return np.where(ok, rate, vz_tip), int(np.size(ok) - np.count_nonzero(ok))
        vz_tip = crane_tip_vz_mps(sensors, lever_x_m, lever_y_m)
        return vz_tip, int(np.size(vz_tip))
    return crane_tip_vz_mps(sensors, lever_x_m, lever_y_m), 0


class Feedforward:
    """u_ff = -gain * v / K (v from `source`, see above), optionally low-pass filtered
    (time constant tc_s)."""

    def __init__(self, rope_speed_gain_mps: float, lever_x_m: float = 0.0,
                 lever_y_m: float = 0.0, gain: float = 1.0, filter_tc_s: float = 0.0,
                 source: str = 'mru'):
        if not rope_speed_gain_mps > 0:
            raise ValueError(f'rope_speed_gain_mps must be > 0, got {rope_speed_gain_mps}')
        if source not in SOURCES:
            raise ValueError(f'feedforward source must be one of {SOURCES}, got {source!r}')
        self.source = source
        self.fallbacks = 0
        self.k_mps = float(rope_speed_gain_mps)
        self.lever_x_m = float(lever_x_m)
        self.lever_y_m = float(lever_y_m)
        self.gain = float(gain)
        self.filter_tc_s = float(filter_tc_s)
        self._state = None

    def reset(self) -> None:
        self._state = None

    def __call__(self, sensors: dict, dt_s: float) -> np.ndarray:
        v, fell_back = tip_deck_vz_mps(sensors, self.lever_x_m, self.lever_y_m, self.source)
        self.fallbacks += fell_back
        u = -self.gain * v / self.k_mps
        if self.filter_tc_s > 0.0:
            if self._state is None:
                self._state = np.where(np.isfinite(u), u, 0.0)
            else:
                a = float(dt_s) / (self.filter_tc_s + float(dt_s))
                self._state = np.where(np.isfinite(u), self._state + a * (u - self._state), self._state)
            u = np.where(np.isfinite(u), self._state, u)
        return u
