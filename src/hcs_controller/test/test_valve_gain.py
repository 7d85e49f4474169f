"""valve_gain.ValveGain and its use in HeaveControlLaw: the spool command that gives the
asked rope speed hoisting and paying out (the valve's flow gain differs by direction)."""
import numpy as np
import pytest

from hcs_controller.law import HeaveControlLaw
from hcs_controller.valve_gain import ValveGain

DT = 0.005
V_HOIST, V_PAYOUT, K = 2.0, 3.0, 3.0
VALVE = {'spool_hoist_speed_mps': V_HOIST, 'spool_payout_speed_mps': V_PAYOUT, 'rope_speed_gain_mps': K}


def sensors(y, heave_rate=0.0):
    return {'relative_velocity_mps': y, 'heave_rate_mps': heave_rate,
            'roll_rate_radps': 0.0, 'pitch_rate_radps': 0.0}


def test_map_and_inverse():
    v = ValveGain(K, V_HOIST, V_PAYOUT)
    c = np.linspace(-1.0, 1.0, 41)
    x = v.to_spool(c)
    # hoisting (c > 0) the spool opens K / v_hoist = 1.5 x as far; paying out 1 x
    np.testing.assert_allclose(x, np.where(c >= 0, 1.5 * c, c))
    np.testing.assert_allclose(v.from_spool(x), c, rtol=0, atol=1e-15)
    assert np.all(np.diff(x) > 0) and v.to_spool(0.0) == 0.0
    same = ValveGain(2.6, 0.0, 0.0)
    assert same.identity and same.to_spool(-0.4) == -0.4
    with pytest.raises(ValueError):
        ValveGain(0.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        ValveGain(1.0, -1.0, 1.0)


@pytest.mark.parametrize('setpoint', [-0.3, 0.3])
def test_open_loop_moves_the_rope_at_the_setpoint_speed_both_ways(setpoint):
    law = HeaveControlLaw({'open_loop': True, 'setpoint_mps': setpoint, **VALVE})
    for _ in range(int(10 / DT)):
        u = law.step(sensors(0.0), DT, 'COMPENSATING')[0]
    speed = V_HOIST if setpoint > 0 else V_PAYOUT
    assert u * speed == pytest.approx(setpoint)        # spool x full-spool speed = rope speed
    assert law.command[0] * K == pytest.approx(setpoint)


@pytest.mark.parametrize('tip_vz', [0.2, -0.2])
def test_feedforward_cancels_the_tip_velocity_both_ways(tip_vz):
    law = HeaveControlLaw({'feedforward_enabled': True, 'feedforward_source': 'mru', 'kp': 0.0,
                           'ki': 0.0, 'kd': 0.0, 'max_output_step': 0.02, **VALVE})
    s = sensors(0.0, heave_rate=tip_vz)
    law.step(s, DT, 'ARMED')
    for _ in range(20):                   # the rate limit: 0.02 a period
        u = law.step(s, DT, 'COMPENSATING')[0]
    # the tip rising pays out (u < 0), sinking hoists; the rope speed is the tip's either way
    speed = V_HOIST if u > 0 else V_PAYOUT
    assert -u * speed == pytest.approx(tip_vz)


def test_limits_hold_on_the_spool_and_the_pid_sees_them():
    """Full hoisting command: the spool stops at the output limit (not beyond, though
    the map asks for 1.5 x), the rate limit holds on the spool, and the PID's clamp is
    the command that opens the spool fully (what its anti-windup sees)."""
    law = HeaveControlLaw({'kp': 0.55, 'ki': 15.0, 'kd': 0.0, 'max_output_step': 0.02,
                           'setpoint_ramp_mps2': 1.0, 'setpoint_filter_tc_s': 0.0,
                           'setpoint_mps': 1.5, **VALVE})
    prev, us = 0.0, []
    for _ in range(800):
        u = law.step(sensors(0.0), DT, 'COMPENSATING')[0]
        assert abs(u - prev) <= 0.02 + 1e-12 and abs(u) <= 1.0
        prev = u
        us.append(u)
    assert us[-1] == pytest.approx(1.0)
    assert law.command[0] == pytest.approx(V_HOIST / K)   # the command at full hoisting spool
    # the setpoint drops below the measurement: the spool leaves the stop within 2 s (the
    # setpoint ramps down from 1.5 m/s at 1 m/s^2)
    law.set_setpoint(0.0)
    for _ in range(400):
        u = law.step(sensors(0.05), DT, 'COMPENSATING')[0]
    assert u < 0.9


def test_entering_compensation_continues_from_the_spool_position():
    """Bumpless: the integral starts at the command that gives the current spool."""
    law = HeaveControlLaw({'kp': 0.0, 'ki': 1.0, 'kd': 0.0, **VALVE})
    law.output = np.array([0.3])                          # spool held open hoisting
    law.step(sensors(0.0), DT, 'COMPENSATING')
    assert law.output[0] == pytest.approx(0.3, abs=1e-9)
