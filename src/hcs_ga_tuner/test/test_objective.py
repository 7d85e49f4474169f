"""The objective's terms and the acceptance checks on synthetic closed-loop arrays."""
import numpy as np
import pytest

from hcs_common.config import ConfigError
from hcs_ga_tuner.objective import AcceptanceLimits, ObjectiveWeights, penalised_objective, score_arrays

DT = 0.01
T = np.arange(0, 40, DT)


def step_response(final, zeta, wn=1.5, t0=5.0):
    """Second-order step from 0 to `final` at t0 (underdamped for zeta < 1)."""
    tt = np.clip(T - t0, 0, None)
    wd = wn * np.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * tt) * (np.cos(wd * tt) + zeta * wn / wd * np.sin(wd * tt))
    return final * y


def arrays(final=-0.3, zetas=(0.4, 0.9), t0=5.0):
    comp = T >= t0
    sp = np.where(comp, final, 0.0)
    y = np.stack([step_response(final, z, t0=t0) for z in zetas])
    sp = np.broadcast_to(sp, y.shape)
    u = 0.3 * np.ones_like(y)
    return sp, y, comp, u


def test_terms_match_their_definitions():
    sp, y, comp, u = arrays()
    w = ObjectiveWeights(abs_error=1.0, abs_error_rate=0.1, iae=0.2, overshoot=3.0)
    s = score_arrays(T, sp, y, comp, u, w)
    e = (sp - y)[:, comp]
    mae = np.abs(e).mean(axis=1)
    mder = (np.abs(np.diff(e, axis=1)) / DT).mean(axis=1)
    iae = np.abs(e).sum(axis=1) * DT
    over = (np.where(e > 0, np.abs(e), 0) * DT).sum(axis=1)   # lowering: e > 0 is overshoot
    np.testing.assert_allclose(s.mean_abs_error, mae)
    np.testing.assert_allclose(s.mean_abs_error_rate, mder)
    np.testing.assert_allclose(s.iae, iae, rtol=1e-9)
    np.testing.assert_allclose(s.overshoot_iae, over, rtol=1e-9)
    np.testing.assert_allclose(s.objective, mae + 0.1 * mder + 0.2 * iae + 3.0 * over, rtol=1e-9)


@pytest.mark.parametrize('final', [-0.3, 0.3])
def test_overshoot_direction_follows_the_step_sign(final):
    sp, y, comp, u = arrays(final=final, zetas=(0.3, 1.0 - 1e-6))
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights(0, 0, 0, 1.0))
    # the underdamped response overshoots (penalised), the critically damped one does not
    assert s.overshoot_iae[0] > 0.01
    assert s.overshoot_iae[1] == pytest.approx(0.0, abs=1e-6)
    z = 0.3
    expect = np.exp(-z * np.pi / np.sqrt(1 - z ** 2))
    assert s.overshoot_fraction[0] == pytest.approx(expect, rel=0.02)
    assert not s.accepted[0] and 'overshoot' in s.reasons[0]
    assert s.accepted[1] and s.reasons[1] == ''


def test_non_finite_growing_and_saturated_runs_are_rejected():
    sp, y, comp, u = arrays(zetas=(0.9, 0.9, 0.9, 0.9))
    y = y.copy()
    u = u.copy()
    y[1, 2000] = np.nan
    y[2] += 0.01 * np.exp(0.15 * T) * np.sin(3 * T) * comp       # growing oscillation
    u[3, comp] = 1.0                                               # saturated throughout
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights())
    assert s.accepted.tolist() == [True, False, False, False]
    assert np.isinf(s.objective[1]) and np.isfinite(s.objective[[0, 2, 3]]).all()
    assert 'non-finite' in s.reasons[1]
    assert 'unstable' in s.reasons[2]
    assert 'saturated' in s.reasons[3]


def test_lower_objective_for_the_better_damped_response():
    sp, y, comp, u = arrays(zetas=(0.2, 0.8))
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights())
    assert s.objective[1] < s.objective[0]


@pytest.mark.parametrize('kw, key', [({'abs_error': -1.0}, 'weights.abs_error'),
                                     ({'overshoot': float('nan')}, 'weights.overshoot'),
                                     ({'abs_error': 0, 'abs_error_rate': 0, 'iae': 0, 'overshoot': 0},
                                      'weights')])
def test_bad_weights(kw, key):
    with pytest.raises(ConfigError) as err:
        ObjectiveWeights(**kw)
    assert err.value.key == key


def test_bad_limits_and_unknown_weight():
    with pytest.raises(ConfigError):
        AcceptanceLimits(max_overshoot=-0.1)
    with pytest.raises(ConfigError) as err:
        ObjectiveWeights.from_mapping({'iea': 1.0})
    assert err.value.key == 'weights.iea'


def test_fault_limits_of_the_controller_reject_candidates():
    sp, y, comp, u = arrays(zetas=(0.9, 0.9, 0.9))
    p = np.full(y.shape, 1.0e7)
    v = np.full(y.shape, 0.5)
    p[1, comp] = 3.4e7                 # above 90 % of a 35 MPa limit
    v[2, -10] = 2.9                    # above 90 % of 3 m/s
    lim = AcceptanceLimits(max_load_pressure_pa=3.5e7, max_rope_speed_mps=3.0)
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights(), lim, load_pressure_pa=p, rope_speed_mps=v)
    assert s.accepted.tolist() == [True, False, False]
    assert 'load pressure' in s.reasons[1] and 'rope speed' in s.reasons[2]


def test_graded_violation_orders_infeasible_candidates_by_instability():
    """V is 0 for an accepted run and grows with how unstable a run is: faster growing
    oscillations, larger overshoot, longer saturation, higher peak pressure."""
    sp, y, comp, u = arrays(zetas=(0.9,) * 4)
    y = y.copy()
    for k, rate in enumerate((0.0, 0.05, 0.1, 0.2)):               # growth rate of an oscillation
        y[k] += 0.002 * np.exp(rate * T) * np.sin(3 * T) * comp
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights())
    assert s.accepted.tolist() == [True, False, False, False]
    assert s.violation[0] == 0.0
    assert np.all(np.diff(s.violation) > 0)
    assert np.all(np.diff(s.growth_ratio) > 0)

    sp, y, comp, u = arrays(zetas=(0.9, 0.5, 0.3, 0.1))             # overshoot 0.2 %, 16 %, 37 %, 73 %
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights())
    assert s.violation[0] == 0.0 and np.all(np.diff(s.violation) > 0)
    np.testing.assert_allclose(s.violation[1:], s.overshoot_fraction[1:] - 0.02, rtol=1e-9)
    # not checked -> not counted
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights(), check_overshoot=False)
    assert np.all(s.violation == 0.0)

    sp, y, comp, u = arrays(zetas=(0.9,) * 3)
    u = u.copy()
    n = comp.sum()
    u[1, np.nonzero(comp)[0][:n // 4]] = 1.0                       # saturated 25 % / 50 % of the window
    u[2, np.nonzero(comp)[0][:n // 2]] = 1.0
    p = np.full(y.shape, 1.0e7)
    p[2, comp] = 4.0e7                                             # and beyond the pressure fault margin
    lim = AcceptanceLimits(max_load_pressure_pa=3.5e7)
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights(), lim, load_pressure_pa=p)
    assert s.violation[0] == 0.0
    assert s.violation[1] == pytest.approx(0.25 - 0.05, abs=0.01)
    assert s.violation[2] == pytest.approx((0.5 - 0.05) + (4.0e7 / (0.9 * 3.5e7) - 1.0), abs=0.01)

    sp, y, comp, u = arrays(zetas=(0.9, 0.9))
    y = y.copy()
    y[1, 2000] = np.nan
    assert np.isinf(score_arrays(T, sp, y, comp, u, ObjectiveWeights()).violation[1])


def test_penalised_objective_keeps_accepted_and_grades_the_rest():
    j = np.array([0.5, 2.0, 2.0, 1.0, np.inf])
    acc = np.array([True, False, False, False, False])
    v = np.array([0.0, 0.5, 3.0, 0.1, np.inf])
    pen = penalised_objective(j, acc, v, infeasible_penalty=1.0, violation_penalty=10.0)
    np.testing.assert_allclose(pen[:4], [0.5, 2 * 2.0 + 5.0, 2 * 2.0 + 30.0, 2 * 1.0 + 1.0])
    assert np.isinf(pen[4])
    # a flat J in the infeasible region is ordered by V alone
    assert pen[1] < pen[2]
    # without the graded term: the old flat factor J x (1 + infeasible_penalty)
    np.testing.assert_allclose(penalised_objective(j, acc, v, 1.0, 0.0)[:4], [0.5, 4.0, 4.0, 2.0])
    np.testing.assert_allclose(penalised_objective(j, acc, None, 0.5)[:4], [0.5, 3.0, 3.0, 1.5])


def test_delayed_law_shifts_the_command_by_whole_periods():
    from hcs_ga_tuner.objective import DelayedLaw

    class Ramp:
        def __init__(self):
            self.k = 0

        def reset(self):
            self.k = 0

        def step(self, sensors, dt_s, mode):
            self.k += 1
            return np.full(2, float(self.k))
    d = DelayedLaw(Ramp(), 3)
    d.reset()
    out = [d.step({}, 0.005, 'COMPENSATING')[0] for _ in range(6)]
    assert out == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]


def test_a_small_residual_is_not_growth_but_a_growing_error_is():
    sp, y, comp, u = arrays(zetas=(0.9, 0.9, 0.9))
    y = y.copy()
    ramp = np.clip((T - 5.0) / 35.0, 0.0, 1.0)
    y[0] += 0.002 * ramp * np.sin(1.2 * T) * comp     # a swing beat growing to 2 mm/s
    y[1] += 0.05 * ramp * np.sin(1.2 * T) * comp      # the same shape at 5 cm/s
    lim = AcceptanceLimits(growth_floor_mps=0.005)
    s = score_arrays(T, sp, y, comp, u, ObjectiveWeights(), lim)
    assert s.stable.tolist() == [True, False, True]
    assert s.violation[0] == 0.0 and s.violation[1] > 0.0
    strict = score_arrays(T, sp, y, comp, u, ObjectiveWeights(), AcceptanceLimits(growth_floor_mps=0.0))
    assert not strict.stable[0]                        # without the floor the beat counts
    with pytest.raises(ConfigError, match='growth_floor_mps'):
        AcceptanceLimits(growth_floor_mps=-1.0)
