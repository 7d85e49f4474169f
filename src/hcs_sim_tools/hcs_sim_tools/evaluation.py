"""Control-quality evaluation of HeaveControlLaw on the plant core (ROS-free).

Used by the closed-loop tests and scripts/bench/control.py; every figure comes from
hcs_common.metrics (the one definition of each):

  compensation_ratio   metrics.compensation_ratio over metrics.compensating_window
                       (compensating, after the settling time)
  rms_tracking_error   metrics.rms_tracking_error(relative velocity, setpoint), same window
  overshoot            metrics.overshoot_fraction of the setpoint step response, from 0 to
                       the scenario setpoint, over the step transient: from the start of
                       compensation (where the setpoint ramp starts) to SETTLING_TIME_S
                       after the ramp has reached the setpoint. The sea keeps moving the
                       payload during the step, so the step response is isolated by
                       superposition: the same run (same sea realisation, same seed) with
                       setpoint 0 is subtracted from the run with the setpoint step. What
                       remains is the response to the setpoint alone (the plant is close to
                       linear around the operating point; the residual of the waves is what
                       the compensation ratio scores). The window is bounded because the
                       setpoint-0 run keeps reversing the winch at every wave, and the
                       valve/friction nonlinearity at those reversals (absent while paying
                       out) would otherwise show up as "overshoot" long after the step.
  overshoot_raw        the same on the raw relative velocity (waves included) from the
                       start of compensation: the step response plus the wave residual.
  steady_state_error   metrics.steady_state_error of the raw relative velocity (last 20 %).
  settling_time_s      metrics.settling_time_s (2 % band) of the isolated step response.
  saturated_fraction   share of the compensating time at full spool (|u| >= 0.999).

What the winch can do (a sea can ask for more rope speed than the drive has: the swing of
the payload near the pendulum's resonant length, level5_lowering, adds a vertical
component at twice its frequency that no tip or deck sensor sees):
  first_saturation_t_s, rope_length_at_first_saturation_m
                       the first compensating sample at full spool (NaN: never)
  compensation_ratio_within_capacity, rms_tracking_error_within_capacity_mps,
  steady_state_error_within_capacity
                       the figures above over the compensating window up to that sample
                       (the whole window when the spool never reaches full opening)
  error_above_4radps_rms_mps
                       RMS of the tracking error above 4 rad/s (zero-phase Butterworth
                       high-pass) over the compensating window: the waves and the swing's
                       vertical component lie below 3 rad/s, the rope's axial mode at 7-16
                       rad/s (20-75 m), so a loop that lost its rope-mode damping shows here
  max_swing_rad        largest angle of the rope from the vertical while compensating
                       (cos = sin(alpha) sin(beta), PlantTruth's swing angles)
"""
from __future__ import annotations

import dataclasses

import numpy as np

from hcs_common import metrics as M

from hcs_controller.law import HeaveControlLaw

SATURATED = 0.999          # |spool| at or above this is full opening


def law_settings_for(scenario, **overrides) -> dict:
    """Law settings of config/controller.yaml with the scenario's setpoint and ramp."""
    s = {'setpoint_mps': float(scenario.setpoint_mps),
         'setpoint_ramp_mps2': float(scenario.setpoint_ramp_mps2)}
    s.update(overrides)
    return s


def _gains_array(gains, law: HeaveControlLaw) -> np.ndarray:
    if gains is None:
        return np.array([[float(g) for g in law.gains]])
    g = np.atleast_2d(np.asarray(gains, dtype=float))
    if g.shape[1] != 3:
        raise ValueError('gains must be (kp, ki, kd) or an (N, 3) array')
    return g


def run(scenario, settings: dict | None = None, gains=None, duration_s=None, seeds=0,
        control_dt_s: float = 0.005, setpoint_mps: float | None = None):
    """Closed loop of HeaveControlLaw on N plants.

    gains: None (the settings' gains), (kp, ki, kd), or an (N, 3) array, one row per plant.
    seeds: an int (every plant the same sea) or a sequence, one sea realisation per plant
      (scenario.seed + seed, as BatchPlant). N = the number of gain rows or of seeds."""
    from hcs_plant_sim.closed_loop import run_closed_loop
    s = law_settings_for(scenario, **(settings or {}))
    if setpoint_mps is not None:
        s['setpoint_mps'] = float(setpoint_mps)
    probe = HeaveControlLaw(s)
    g = _gains_array(gains, probe)
    n_seeds = 1 if np.ndim(seeds) == 0 else len(seeds)
    n = max(len(g), n_seeds)
    if len(g) not in (1, n) or n_seeds not in (1, n):
        raise ValueError(f'{len(g)} gain rows and {n_seeds} seeds do not match')
    g = np.broadcast_to(g, (n, 3))
    seed_arg = seeds if np.ndim(seeds) == 0 or n_seeds == n else list(seeds) * n
    law = HeaveControlLaw(s, n=n)
    law.set_gains(g[:, 0].copy(), g[:, 1].copy(), g[:, 2].copy())
    return run_closed_loop(scenario, law, n=n, duration_s=duration_s,
                           control_dt_s=control_dt_s, seed=seed_arg)


def figures(result, scenario, reference=None) -> dict:
    """The figures of one closed-loop result (arrays over the N plants)."""
    comp = result.compensating[0]
    t = result.t_s
    rel = result.relative_velocity_mps
    sp = result.setpoint_mps
    win = M.compensating_window(t, comp)
    out = {}
    if win.any():
        out['compensation_ratio'] = M.compensation_ratio(
            rel[:, win], sp[:, win], result.crane_tip_vz_mps[:, win], result.target_deck_vz_mps[:, win])
        out['rms_tracking_error_mps'] = M.rms_tracking_error(rel[:, win], sp[:, win])
        out['max_abs_error_mps'] = M.max_abs_error(rel[:, win], sp[:, win])
    else:
        nan = np.full(rel.shape[0], np.nan)
        out.update(compensation_ratio=nan, rms_tracking_error_mps=nan, max_abs_error_mps=nan)
    final = float(scenario.setpoint_mps)
    if comp.any() and final != 0.0:  # a step of 0 has no overshoot or relative error
        t_on = t[comp][0]
        after = t >= t_on
        out['overshoot_raw'] = M.overshoot_fraction(rel[:, after], 0.0, final)
        out['steady_state_error'] = M.steady_state_error(rel[:, after], final)
        if reference is not None:
            t_end = t_on + abs(final) / float(scenario.setpoint_ramp_mps2) + M.SETTLING_TIME_S
            trans = after & (t <= t_end)
            step = rel[:, trans] - reference.relative_velocity_mps[:, trans]
            out['overshoot'] = M.overshoot_fraction(step, 0.0, final)
            out['settling_time_s'] = np.atleast_1d(
                M.settling_time_s(t[trans], step, final, band=0.02, t_step_s=t_on))
    out.update(_capacity_figures(result, scenario, win))
    out['max_abs_output'] = np.max(np.abs(result.output), axis=-1)
    # share of the compensating time at full spool opening (the winch at its capacity)
    sat = np.abs(result.output[:, comp]) >= SATURATED if comp.any() else np.zeros((rel.shape[0], 1), bool)
    out['saturated_fraction'] = np.mean(sat, axis=-1)
    out['max_output_step'] = np.max(np.abs(np.diff(result.output, axis=-1)), axis=-1)
    return out


HIGH_PASS_RADPS = 4.0


def _capacity_figures(result, scenario, win) -> dict:
    """The figures of the module doc's second list (arrays over the N plants)."""
    from scipy.signal import butter, sosfiltfilt
    t = result.t_s
    comp = result.compensating[0]
    rel, sp = result.relative_velocity_mps, result.setpoint_mps
    n = rel.shape[0]
    keys = ('first_saturation_t_s', 'rope_length_at_first_saturation_m',
            'compensation_ratio_within_capacity', 'rms_tracking_error_within_capacity_mps',
            'steady_state_error_within_capacity', 'error_above_4radps_rms_mps', 'max_swing_rad')
    out = {k: np.full(n, np.nan) for k in keys}
    if not comp.any():
        return out
    final = float(scenario.setpoint_mps)
    t_on = t[comp][0]
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    sos = butter(4, HIGH_PASS_RADPS / (2 * np.pi), 'highpass', fs=1.0 / dt, output='sos') if dt > 0 else None
    length = result.truth.get('rope_length_m')
    alpha, beta = result.truth.get('swing_alpha_rad'), result.truth.get('swing_beta_rad')
    for k in range(n):
        sat = comp & (np.abs(result.output[k]) >= SATURATED)
        if sat.any():
            i = int(np.argmax(sat))
            out['first_saturation_t_s'][k] = t[i]
            if length is not None:
                out['rope_length_at_first_saturation_m'][k] = length[k, i]
            within = win & (t < t[i])
        else:
            within = win
        if within.any():
            out['compensation_ratio_within_capacity'][k] = M.compensation_ratio(
                rel[k, within], sp[k, within], result.crane_tip_vz_mps[k, within],
                result.target_deck_vz_mps[k, within])
            out['rms_tracking_error_within_capacity_mps'][k] = M.rms_tracking_error(rel[k, within],
                                                                                    sp[k, within])
            if final != 0.0:
                after = (t >= t_on) & (t <= t[within][-1])
                out['steady_state_error_within_capacity'][k] = M.steady_state_error(rel[k, after], final)
        if sos is not None and win.sum() > 50:
            e = rel[k, win] - sp[k, win]
            out['error_above_4radps_rms_mps'][k] = M.rms(sosfiltfilt(sos, e))
        if alpha is not None and beta is not None:
            cos_swing = np.sin(alpha[k, comp]) * np.sin(beta[k, comp])
            out['max_swing_rad'][k] = float(np.max(np.arccos(np.clip(cos_swing, -1.0, 1.0))))
    return out


def evaluate(scenario, settings: dict | None = None, gains=None, duration_s=None, seeds=0,
             step_response: bool = True) -> dict:
    """figures() of a run, with the superposed setpoint-0 reference run when asked (and
    the scenario has a setpoint step at all)."""
    res = run(scenario, settings, gains, duration_s, seeds)
    step_response = step_response and float(scenario.setpoint_mps) != 0.0
    ref = run(scenario, settings, gains, duration_s, seeds, setpoint_mps=0.0) if step_response else None
    return figures(res, scenario, ref)


def with_duration(scenario, duration_s: float):
    return dataclasses.replace(scenario, duration_s=float(duration_s))
