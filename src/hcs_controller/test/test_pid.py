"""Reference vectors of hcs_controller.pid.Pid (control_toolbox semantics).

The back-calculation vector is control_toolbox's own (see the ros2-on-pypi notes);
the others are derived by hand in the comments next to them.
"""
import math

import numpy as np
import pytest

from hcs_controller.pid import Pid, parallel_to_standard, standard_to_parallel

ERRORS = [1, 2, 3, 1, 2, -1, 1]


def run(pid, errors, dt=1.0, **kw):
    return [pid.compute(e, dt, **kw) for e in errors]


def test_control_toolbox_back_calculation_reference_vector():
    pid = Pid(0.0, 1.0, 0.0, u_min=-5, u_max=5, antiwindup='back_calculation',
              tracking_time_constant_s=1.0)
    assert run(pid, ERRORS) == [0, 1, 3, 5, 5, 5, 4]


def test_no_antiwindup_vector():
    # i_term: 0 1 3 6 7 9 8 -> command (clamped to 5) uses the state before the update
    pid = Pid(0.0, 1.0, 0.0, u_min=-5, u_max=5, antiwindup='none')
    assert run(pid, ERRORS) == [0, 1, 3, 5, 5, 5, 5]
    assert pid.i_term == 9


def test_conditional_integration_vector():
    # saturated with e*u_unsat > 0 freezes the integral at 6; e = -1 unfreezes it (5);
    # the last step is unsaturated (5) and integrates again (6)
    pid = Pid(0.0, 1.0, 0.0, u_min=-5, u_max=5, antiwindup='conditional_integration')
    assert run(pid, ERRORS) == [0, 1, 3, 5, 5, 5, 5]
    assert pid.i_term == 6


def test_back_calculation_default_tracking_time_constant():
    # control_toolbox: t_t = kp/ki when kd = 0, sqrt(kd/ki) otherwise
    assert Pid(2.0, 4.0, 0.0, antiwindup='back_calculation').tracking_time_constant_s == 0.5
    assert Pid(2.0, 4.0, 1.0, antiwindup='back_calculation').tracking_time_constant_s == 0.5
    with pytest.raises(ValueError):
        Pid(0.0, 1.0, 0.0, antiwindup='back_calculation')  # p = d = 0: t_t would be 0


def test_derivative_on_error_and_filter():
    # p=2, d=1, dt=0.5, errors 1,2,2: d_raw = 2, 2, 0 -> 2+2, 4+2, 4+0
    assert run(Pid(2.0, 0.0, 1.0), [1, 2, 2], dt=0.5) == [4, 6, 4]
    # first-order filter t_f = dt: alpha = 1/2: d_f = 1, 1.5, 0.75
    pid = Pid(2.0, 0.0, 1.0, derivative_filter_tc_s=0.5)
    assert run(pid, [1, 2, 2], dt=0.5) == [3, 5.5, 4.75]


def test_derivative_on_measurement_has_no_setpoint_kick():
    # setpoint 1, measurement 0, 0.5, 1 -> e 1, 0.5, 0; d_raw = -(dy/dt) = 0, -1, -1
    pid = Pid(2.0, 0.0, 1.0, derivative_on='measurement')
    out = [pid.compute(1 - y, 0.5, measurement=y) for y in (0.0, 0.5, 1.0)]
    assert out == [2, 0, -1]
    with pytest.raises(ValueError):
        pid.compute(1.0, 0.5)  # measurement missing


def test_error_deadband_gates_only_the_integral():
    # |e| <= 0.5 does not integrate: i_term 0 -> 1 -> 1 -> 1 -> 3; p still acts
    pid = Pid(0.0, 1.0, 0.0, error_deadband=0.5)
    assert run(pid, [1, 0.4, -0.5, 2, 0]) == [0, 1, 1, 1, 3]
    pid = Pid(1.0, 0.0, 0.0, error_deadband=0.5)
    assert run(pid, [0.4]) == [0.4]


def test_integral_clamp():
    pid = Pid(0.0, 1.0, 0.0, i_min=-2, i_max=2)
    assert run(pid, [1, 1, 1, 1, -1]) == [0, 1, 2, 2, 2]
    assert pid.i_term == 1


def test_dt_zero_returns_previous_command_and_updates_nothing():
    pid = Pid(1.0, 1.0, 0.0)
    assert pid.compute(1.0, 1.0) == 1.0
    i_before = pid.i_term
    assert pid.compute(50.0, 0.0) == 1.0
    assert pid.i_term == i_before
    with pytest.raises(ValueError):
        pid.compute(1.0, -0.1)
    with pytest.raises(ValueError):
        pid.compute(1.0, math.nan)


def test_non_finite_error_returns_nan_and_keeps_state():
    pid = Pid(1.0, 1.0, 0.5)
    pid.compute(1.0, 1.0)
    state = (pid.i_term, pid.p_error_last, pid.d_error)
    assert math.isnan(pid.compute(math.nan, 1.0))
    assert not pid.finite
    assert (pid.i_term, pid.p_error_last, pid.d_error) == state
    assert math.isnan(pid.compute(math.inf, 1.0))
    # continues as if the bad samples never came: same as a fresh controller fed 1, 2
    ref = Pid(1.0, 1.0, 0.5)
    ref.compute(1.0, 1.0)
    assert pid.compute(2.0, 1.0) == ref.compute(2.0, 1.0)


def test_standard_form_eq15():
    ki, kd = standard_to_parallel(2.0, 4.0, 0.5)
    assert (ki, kd) == (0.5, 1.0)
    assert standard_to_parallel(2.0, math.inf, 0.0) == (0.0, 0.0)
    assert parallel_to_standard(2.0, 0.5, 1.0) == (4.0, 0.5)
    a, b = Pid.standard(2.0, 4.0, 0.5), Pid(2.0, 0.5, 1.0)
    assert run(a, ERRORS, dt=0.1) == run(b, ERRORS, dt=0.1)
    with pytest.raises(ValueError):
        standard_to_parallel(1.0, 0.0, 0.0)


@pytest.mark.parametrize('strategy', ['none', 'back_calculation', 'conditional_integration'])
@pytest.mark.parametrize('deriv', ['error', 'measurement'])
def test_arrays_equal_scalars(strategy, deriv):
    rng = np.random.default_rng(1)
    kp = np.array([0.5, 1.0, 2.0, 3.0])
    ki = np.array([1.0, 0.0, 4.0, 0.3])
    kd = np.array([0.0, 0.2, 0.1, 0.05])
    kw = dict(u_min=-1.0, u_max=1.0, i_min=-0.8, i_max=0.8, antiwindup=strategy,
              tracking_time_constant_s=0.2, error_deadband=0.01, derivative_on=deriv,
              derivative_filter_tc_s=0.02)
    batch = Pid(kp, ki, kd, **kw)
    singles = [Pid(float(kp[k]), float(ki[k]), float(kd[k]), **kw) for k in range(4)]
    y = np.zeros(4)
    for _ in range(300):
        e = rng.normal(0, 0.5, 4)
        y = y + rng.normal(0, 0.05, 4)
        out = batch.compute(e, 0.005, measurement=y)
        ref = [s.compute(float(e[k]), 0.005, measurement=float(y[k])) for k, s in enumerate(singles)]
        assert isinstance(ref[0], float)
        np.testing.assert_array_equal(out, ref)


def test_array_non_finite_element_is_isolated():
    pid = Pid(1.0, 1.0, 0.0)
    out = pid.compute(np.array([1.0, np.nan, 2.0]), 1.0)
    assert math.isnan(out[1]) and out[0] == 1.0 and out[2] == 2.0
    np.testing.assert_array_equal(pid.finite, [True, False, True])
    np.testing.assert_array_equal(pid.i_term, [1.0, 0.0, 2.0])


def test_bumpless_gain_change():
    pid = Pid(1.0, 2.0, 0.1)
    for _ in range(10):
        u = pid.compute(0.3, 0.01)
    pid.set_gains(5.0, 8.0, 0.4, bumpless=True)
    assert abs(pid.compute(0.3, 0.01) - u) < 0.3 * 8.0 * 0.01 + 1e-12  # only one step of integral
    jump = Pid(1.0, 2.0, 0.1)
    for _ in range(10):
        jump.compute(0.3, 0.01)
    jump.set_gains(5.0, 8.0, 0.4, bumpless=False)
    assert jump.compute(0.3, 0.01) - u > 1.0  # (5-1)*0.3 = 1.2 without bumpless transfer
    with pytest.raises(ValueError):
        pid.set_gains(math.nan, 1.0, 0.0)


def test_prime_removes_first_derivative_kick():
    pid = Pid(0.0, 0.0, 1.0)
    assert pid.compute(0.5, 0.01) == pytest.approx(50.0)  # control_toolbox: kick from e_last = 0
    pid.reset()
    pid.prime(0.5)
    assert pid.compute(0.5, 0.01) == 0.0


def test_invalid_configuration_is_rejected():
    with pytest.raises(ValueError):
        Pid(antiwindup='clamp')
    with pytest.raises(ValueError):
        Pid(derivative_on='setpoint')
    with pytest.raises(ValueError):
        Pid(u_min=1.0, u_max=-1.0)
    with pytest.raises(ValueError):
        Pid(error_deadband=-1.0)
