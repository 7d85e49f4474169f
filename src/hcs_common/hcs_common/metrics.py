"""The one definition of each control-quality figure.

Arrays are time series along the last axis: shape (T,) for one run or (N, T) for a
batch. Signs follow CONTRACTS.md (z up, lowering setpoint negative).

compensation_ratio = 1 - RMS(relative_velocity - setpoint) / RMS(crane_tip_vz - target_deck_vz)
over the compensating window after SETTLING_TIME_S: the share of the relative
crane-tip/deck velocity that the HCS removes (1 = perfect, 0 = no better than a
winch that does nothing, < 0 = worse).
"""
from __future__ import annotations

import numpy as np

SETTLING_TIME_S = 10.0


def rms(x, axis=-1):
    x = np.asarray(x, dtype=float)
    return np.sqrt(np.mean(np.square(x), axis=axis))


def compensating_window(t_s, compensating, settling_time_s: float = SETTLING_TIME_S):
    """Mask of samples at least settling_time_s after compensation (re)started.

    `compensating` is a bool series; the window restarts its settling time at every
    rising edge, so a HOLD in the middle of a run is not scored as compensation.
    """
    t = np.asarray(t_s, dtype=float)
    comp = np.asarray(compensating, dtype=bool)
    mask = np.zeros_like(comp)
    start = None
    for k in range(comp.shape[-1]):
        if comp[..., k].all() if comp.ndim > 1 else comp[k]:
            if start is None:
                start = t[k]
            if t[k] - start >= settling_time_s:
                mask[..., k] = True
        else:
            start = None
    return mask


def compensation_ratio(relative_velocity_mps, setpoint_mps, crane_tip_vz_mps, target_deck_vz_mps):
    rel = np.asarray(relative_velocity_mps, dtype=float)
    sp = np.asarray(setpoint_mps, dtype=float)
    disturbance = np.asarray(crane_tip_vz_mps, dtype=float) - np.asarray(target_deck_vz_mps, dtype=float)
    denom = rms(disturbance)
    with np.errstate(divide='ignore', invalid='ignore'):
        return 1.0 - rms(rel - sp) / denom


def rms_tracking_error(measurement, setpoint):
    return rms(np.asarray(measurement, dtype=float) - np.asarray(setpoint, dtype=float))


def max_abs_error(measurement, setpoint):
    return np.max(np.abs(np.asarray(measurement, dtype=float) - np.asarray(setpoint, dtype=float)), axis=-1)


def overshoot_fraction(response, initial, final):
    """Peak excursion beyond `final`, as a fraction of the step |final - initial|.

    Works for steps in either direction; 0 when the response never passes final.
    """
    y = np.asarray(response, dtype=float)
    y0 = np.asarray(initial, dtype=float)
    yf = np.asarray(final, dtype=float)
    step = yf - y0
    direction = np.sign(step)
    beyond = (y - yf[..., None] if np.ndim(yf) else y - yf) * (direction[..., None] if np.ndim(direction) else direction)
    peak = np.max(beyond, axis=-1)
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.maximum(peak, 0.0) / np.abs(step)


def steady_state_error(response, final, tail_fraction: float = 0.2):
    """|mean(response over the last tail_fraction) - final| / |final| (relative)."""
    y = np.asarray(response, dtype=float)
    n = y.shape[-1]
    tail = y[..., max(0, int(n * (1.0 - tail_fraction))):]
    yf = np.asarray(final, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.abs(np.mean(tail, axis=-1) - yf) / np.abs(yf)


def settling_time_s(t_s, response, final, band: float = 0.02, t_step_s: float | None = None):
    """Time after the step until the response stays within ±band·|final| of final.

    Returns NaN where it never settles. `t_step_s` defaults to the first sample.
    """
    t = np.asarray(t_s, dtype=float)
    y = np.atleast_2d(np.asarray(response, dtype=float))
    yf = np.broadcast_to(np.asarray(final, dtype=float), y.shape[:-1])
    t0 = t[0] if t_step_s is None else t_step_s
    out = np.full(y.shape[:-1], np.nan)
    for idx in np.ndindex(y.shape[:-1]):
        tol = band * abs(yf[idx])
        outside = np.nonzero(np.abs(y[idx] - yf[idx]) > tol)[0]
        if outside.size == 0:
            out[idx] = 0.0
        elif outside[-1] < y.shape[-1] - 1:
            out[idx] = t[outside[-1] + 1] - t0
    return out if np.ndim(response) > 1 else float(out[0])
