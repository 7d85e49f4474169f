"""HeaveControlLaw: limits, modes, bumpless transfer, feedforward, batch = singles."""
import math

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from hcs_common.config import ConfigError
from hcs_controller.feedforward import crane_tip_vz_mps
from hcs_controller.law import HeaveControlLaw
from hcs_controller.settings import LAW_KEYS, settings_from_yaml
from hcs_controller.setpoint import SetpointRamp

DT = 0.005
# a valve with the same flow gain both ways (the toy plant below has one K); the
# direction-dependent valve map is tested in test_valve_gain.py
SYMMETRIC = {'spool_hoist_speed_mps': 0.0, 'spool_payout_speed_mps': 0.0}


def sensors(y, heave_rate=0.0, roll_rate=0.0, pitch_rate=0.0):
    return {'relative_velocity_mps': y, 'heave_rate_mps': heave_rate,
            'roll_rate_radps': roll_rate, 'pitch_rate_radps': pitch_rate}


class FirstOrderWinch:
    """Toy plant for unit tests only: y = d(t) + v, dv/dt = (K u - v) / tau."""

    def __init__(self, n=1, k=1.0, tau=0.05):
        self.v = np.zeros(n)
        self.k, self.tau = k, tau

    def step(self, u, dt):
        self.v = self.v + dt / self.tau * (self.k * u - self.v)


def run(law, seconds, mode_at, n=1, amp=0.35, w=1.4):
    plant = FirstOrderWinch(n, k=law.settings['rope_speed_gain_mps'])
    ys, us = [], []
    for k in range(int(seconds / DT)):
        t = k * DT
        tip = amp * np.cos(w * t)
        y = tip + plant.v
        u = law.step(sensors(y, heave_rate=tip), DT, mode_at(t))
        plant.step(u, DT)
        ys.append(np.array(y, dtype=float))
        us.append(u)
    return np.array(ys), np.array(us)


def comp_after(t0):
    return lambda t: 'ARMED' if t < t0 else 'COMPENSATING'


def test_settings_come_from_the_yaml_and_are_validated():
    s = settings_from_yaml()
    assert set(s) == set(LAW_KEYS)
    assert HeaveControlLaw().settings == s
    with pytest.raises(ConfigError, match='unknown law setting'):
        HeaveControlLaw({'kpp': 1.0})
    with pytest.raises(ConfigError, match='kp'):
        HeaveControlLaw({'kp': math.nan})
    with pytest.raises(ConfigError, match='antiwindup'):
        HeaveControlLaw({'antiwindup': 'clamping'})
    with pytest.raises(ConfigError, match='output_limit'):
        HeaveControlLaw({'output_limit': 1.5})


def test_tracks_setpoint_and_rejects_disturbance_with_feedforward():
    for ff, tol in ((False, 0.05), (True, 0.005)):
        law = HeaveControlLaw({'feedforward_enabled': ff})
        ys, _ = run(law, 40, comp_after(2.0))
        tail = ys[-int(10 / DT):, 0]
        assert abs(tail.mean() + 0.3) < 0.003
        assert np.abs(tail + 0.3).max() < tol


def test_output_and_rate_limits_hold_always():
    law = HeaveControlLaw({'kp': 0.55, 'ki': 15.0, 'max_output_step': 0.02, 'output_limit': 0.8})
    _, us = run(law, 20, comp_after(1.0), amp=2.0)
    assert np.abs(us).max() <= 0.8 + 1e-12
    assert np.abs(np.diff(us[:, 0])).max() <= 0.02 + 1e-12


def test_bumpless_entry_and_gain_change():
    law = HeaveControlLaw({'max_output_step': 0.01})
    # large error at entry: the output may only ramp
    law.step(sensors(0.4), DT, 'ARMED')
    u1 = law.step(sensors(0.4), DT, 'COMPENSATING')
    assert abs(u1[0]) <= 0.01 + 1e-12
    # steady state, then change gains: the output keeps going smoothly
    ys, us = run(law := HeaveControlLaw(), 20, comp_after(1.0), amp=0.0)
    before = law.output.copy()
    law.set_gains(0.5, 14.0, 0.01)
    u = law.step(sensors(ys[-1]), DT, 'COMPENSATING')
    assert abs(u[0] - before[0]) < 0.01


def _moving(law, u=0.5):
    """A law in COMPENSATING with the rope speed command u (rope speed / K)."""
    law.step(sensors(0.0), DT, 'ARMED')
    law.step(sensors(0.0), DT, 'COMPENSATING')
    law.command = np.array([u])
    law.output = law.valve.to_spool(law.command)
    return law


@pytest.mark.parametrize('mode', ['HOLD', 'STOP', 'FAULT', 'ARMED', 'IDLE'])
@pytest.mark.parametrize('u0', [0.5, -0.7])
def test_every_stop_ramps_the_rope_speed_to_0_at_the_configured_deceleration(mode, u0):
    law = _moving(HeaveControlLaw({'stop_deceleration_mps2': 3.0}), u0)
    k = law.settings['rope_speed_gain_mps']
    commands, released = [], []
    for _ in range(int(2.0 / DT)):
        x = law.step(sensors(0.0), DT, mode)
        assert np.isfinite(x).all() and abs(x[0]) <= law.output_limit
        commands.append(law.command[0])
        released.append(bool(law.brake_release[0]))
    rope_speed = k * np.array(commands)
    decel = -np.diff(np.abs(np.r_[k * u0, rope_speed])) / DT
    assert decel.max() <= 3.0 + 1e-9                      # never faster than configured
    n_ramp = int(np.argmax(rope_speed == 0.0))
    assert n_ramp * DT == pytest.approx(abs(u0) * k / 3.0, abs=DT)   # and not slower
    assert np.all(np.sign(rope_speed[:n_ramp]) == np.sign(u0))    # no reversal
    assert all(released[:n_ramp]) and not any(released[n_ramp:])  # brake only at 0
    assert not law.compensating and law.output[0] == 0.0


def test_an_actuator_fault_brakes_at_once():
    law = _moving(HeaveControlLaw(), 0.8)
    assert law.step(sensors(0.0), DT, 'FAULT', actuator_fault=True)[0] == 0.0
    assert not law.brake_release[0]


def test_re_entering_compensation_during_a_stop_is_bumpless():
    law = _moving(HeaveControlLaw({'max_output_step': 0.02}), 0.6)
    for _ in range(20):
        law.step(sensors(0.0), DT, 'ARMED')
    x_stop = law.output[0]
    x = law.step(sensors(0.0), DT, 'COMPENSATING')[0]
    assert abs(x - x_stop) <= 0.02 + 1e-12 and law.brake_release[0]


def test_a_law_at_rest_brakes_at_once_and_unknown_modes_raise():
    law = HeaveControlLaw()
    for mode in ('HOLD', 'STOP', 'FAULT', 'ARMED', 'IDLE'):
        assert law.step(sensors(0.0), DT, mode)[0] == 0.0
        assert not law.brake_release[0]
    with pytest.raises(ValueError):
        law.step(sensors(0.0), DT, 'TURBO')


def test_open_loop_pays_out_at_the_setpoint_speed():
    law = HeaveControlLaw({'open_loop': True, 'rope_speed_gain_mps': 0.75, **SYMMETRIC})
    for _ in range(int(10 / DT)):
        u = law.step(sensors(0.123), DT, 'COMPENSATING')
    assert u[0] == pytest.approx(-0.3 / 0.75)
    assert law.step(sensors(0.0), DT, 'ARMED')[0] > u[0]  # ramps back towards 0


def test_setpoint_ramp():
    ramp = SetpointRamp(-0.3, 0.15, n=1)  # no corner filter
    vals = [ramp.step(0.1)[0] for _ in range(30)]
    assert vals[0] == pytest.approx(-0.015)
    assert vals[19] == pytest.approx(-0.3) and vals[-1] == -0.3
    assert np.all(np.diff(vals) <= 0)
    with pytest.raises(ValueError):
        ramp.set_target(math.nan)
    law = HeaveControlLaw()
    with pytest.raises(ValueError):
        law.set_setpoint(math.inf)
    # the corner filter: first-order after the rate limit, continuous acceleration
    smooth = SetpointRamp(-0.3, 0.15, n=1, filter_tc_s=0.3)
    v = np.array([smooth.step(0.005)[0] for _ in range(2000)])
    acc = np.diff(v) / 0.005
    assert np.abs(np.diff(acc)).max() < 0.15 * 0.005 / 0.3 + 1e-9  # no jump of the acceleration
    assert v[-1] == pytest.approx(-0.3, abs=1e-6) and v.min() >= -0.3 - 1e-12


def test_feedforward_tip_velocity_and_sign():
    s = sensors(0.0, heave_rate=0.2, roll_rate=0.01, pitch_rate=0.02)
    # eq. 4-5: vz = heave_rate - pitch_rate * x + roll_rate * y
    assert crane_tip_vz_mps(s, 10.0, 5.0) == pytest.approx(0.2 - 0.2 + 0.05)
    law = HeaveControlLaw({'feedforward_enabled': True, 'kp': 0.0, 'ki': 0.0, 'kd': 0.0,
                           'rope_speed_gain_mps': 0.5, 'ff_lever_arm_x_m': 10.0,
                           'max_output_step': 0.02, **SYMMETRIC})
    law.step(s, DT, 'ARMED')
    u = law.step(s, DT, 'COMPENSATING')
    # pitch cancels heave at the tip (x = 10 m): no feedforward
    assert law.terms['ff'][0] == pytest.approx(-(0.2 - 0.2) / 0.5)
    s2 = sensors(0.0, heave_rate=0.1)
    for _ in range(20):                   # the rate limit: 0.02 a period
        u = law.step(s2, DT, 'COMPENSATING')  # tip going up 0.1 m/s: pay out at 0.1 / K
    assert u[0] == pytest.approx(-0.1 / 0.5)


def test_non_finite_input_outputs_zero_and_is_flagged():
    law = HeaveControlLaw(n=3)
    y = np.array([0.0, 0.0, 0.0])
    for _ in range(100):
        law.step(sensors(y + 0.1), DT, 'COMPENSATING')
    i_before = law.pid.i_term.copy()
    u = law.step(sensors(np.array([0.1, np.nan, np.inf])), DT, 'COMPENSATING')
    assert np.all(np.isfinite(u)) and u[1] == 0.0 and u[2] == 0.0
    np.testing.assert_array_equal(law.nonfinite, [False, True, True])
    assert law.pid.i_term[1] == i_before[1]
    ff = HeaveControlLaw({'feedforward_enabled': True})
    u = ff.step(sensors(0.0, heave_rate=math.nan), DT, 'COMPENSATING')
    assert u[0] == 0.0 and ff.nonfinite[0]


def test_batch_equals_single_runs():
    kp = np.array([0.1, 0.3, 0.5])
    ki = np.array([5.0, 10.0, 15.0])
    kd = np.array([0.0, 0.01, 0.02])
    batch = HeaveControlLaw({'feedforward_enabled': True}, n=3)
    batch.set_gains(kp, ki, kd)
    ys, us = run(batch, 10, comp_after(1.0), n=3)
    for k in range(3):
        single = HeaveControlLaw({'feedforward_enabled': True, 'kp': kp[k], 'ki': ki[k], 'kd': kd[k]})
        ys1, us1 = run(single, 10, comp_after(1.0))
        np.testing.assert_allclose(us1[:, 0], us[:, k], rtol=0, atol=1e-12)


@hsettings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-5, 5)),
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-5, 5)),
    st.sampled_from(['IDLE', 'ARMED', 'COMPENSATING', 'COMPENSATING', 'HOLD', 'FAULT', 'STOP']),
    st.sampled_from([0.0, 0.001, 0.005, 0.05])), min_size=1, max_size=60),
    st.booleans())
def test_never_nan_never_beyond_limits(samples, ff):
    law = HeaveControlLaw({'feedforward_enabled': ff, 'kp': 0.55, 'ki': 15.0, 'kd': 0.12,
                           'max_output_step': 0.02})
    prev = 0.0
    for y, hr, mode, dt in samples:
        u = law.step(sensors(y, heave_rate=hr), dt, mode)[0]
        assert math.isfinite(u) and abs(u) <= 1.0
        if mode == 'COMPENSATING':
            if u != 0.0:  # only the cut to 0 of a non-finite input may exceed the step
                assert abs(u - prev) <= 0.02 + 1e-12
        else:             # a stop: towards 0, never past it
            assert abs(u) <= abs(prev) + 1e-12 and u * prev >= 0.0
        prev = u


def test_feedforward_from_the_deck_range_sensor_falls_back_to_the_mru():
    base = {'feedforward_enabled': True, 'kp': 0.0, 'ki': 0.0, 'kd': 0.0, 'rope_speed_gain_mps': 0.5,
            'max_output_step': 0.02, **SYMMETRIC}
    law = HeaveControlLaw(dict(base, feedforward_source='deck_range'), n=2)
    s = sensors(np.zeros(2), heave_rate=np.array([0.1, 0.1]))
    s['tip_deck_rate_mps'] = np.array([0.3, np.nan])   # element 1: range sensor not valid
    law.step(s, DT, 'ARMED')
    for _ in range(40):                                # the rate limit: 0.02 a period
        u = law.step(s, DT, 'COMPENSATING')
    # tip rising 0.3 m/s away from the deck: pay out at 0.3 / K; element 1 uses the MRU
    np.testing.assert_allclose(u, [-0.3 / 0.5, -0.1 / 0.5])
    assert law.ff.fallbacks == 40                     # one element, 40 compensating steps
    assert not law.nonfinite.any()                    # an absent range sensor is not a fault
    mru = HeaveControlLaw(dict(base, feedforward_source='mru'), n=2)
    mru.step(s, DT, 'ARMED')
    for _ in range(40):
        u = mru.step(s, DT, 'COMPENSATING')
    np.testing.assert_allclose(u, [-0.1 / 0.5, -0.1 / 0.5])
    with pytest.raises(ConfigError, match='feedforward_source'):
        HeaveControlLaw({'feedforward_source': 'radar'})
