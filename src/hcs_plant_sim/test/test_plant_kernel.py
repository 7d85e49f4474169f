"""The compiled plant kernel against an independent reference, and its bad-input paths.

The one implementation of the step (kernels.advance, used by the node, the batch and the
GA alike) is compared with scipy's Radau integrator on the same laws (reference.py); the
truth of a subset of fields equals the full truth; a NaN state propagates (the node
reports FAULT on it); a kernel that fails to compile is named."""
import numpy as np
import pytest

from hcs_plant_sim import kernels as kn
from hcs_plant_sim.closed_loop import run_closed_loop
from hcs_plant_sim.plant import TRUTH_KEYS, BatchPlant
from hcs_plant_sim.reference import kernel_states, radau_states
from hcs_plant_sim.scenario import load_scenario

_SEG = 0.05


def _command(t):
    return 0.25 * np.sin(0.7 * t) + 0.1 * np.sin(3.1 * t) - 0.1


def _radau(sc, duration):
    return radau_states(sc, duration, _command, _SEG)[0]


def _ours(sc, duration, h):
    return kernel_states(sc, duration, _command, h, _SEG)


def test_kernel_matches_radau_and_converges_at_second_order():
    for name in ('paper_case1', 'jonswap_ss4'):
        sc = load_scenario(name)
        ref = _radau(sc, 2.0)
        rng = np.ptp(ref, axis=0)
        rng[rng == 0.0] = 1.0
        err = {h: (np.abs(_ours(sc, 2.0, h) - ref).max(axis=0) / rng) for h in (0.002, 0.001)}
        # every state within 1 % of its range at the default 1 ms step
        assert err[0.001].max() < 0.01, (name, err[0.001])
        # halving the step divides the worst error by ~4 (2nd order): at least by 2.5
        assert err[0.001].max() < err[0.002].max() / 2.5, (name, err)


def test_batch_plants_step_independently_through_the_one_kernel():
    # plant j of a batch of 3 is the single plant of its seed and command (same kernel)
    sc = load_scenario('jonswap_ss4')
    batch = BatchPlant(None, sc, n=3, seed=[0, 1, 2])
    single = BatchPlant(None, sc, n=1, seed=1)
    for p in (batch, single):
        p.set_brake(False)
    for i in range(400):
        cmd = np.array([0.3, -0.4, 0.2]) * np.sin(0.02 * i)
        batch.step(cmd, 0.005)
        single.step(cmd[1], 0.005)
    assert np.array_equal(batch.S[:, 1], single.S[:, 0])
    assert not np.array_equal(batch.S[:, 0], batch.S[:, 1])


def test_truth_of_a_subset_and_partial_recording_equal_the_full_truth():
    sc = load_scenario('paper_case1')
    law_cmds = np.array([0.3, -0.2])

    class Law:
        def reset(self):
            self.i = 0

        def step(self, sensors, dt_s, mode):
            self.i += 1
            return law_cmds * np.sin(0.01 * self.i)

    full = run_closed_loop(sc, Law(), 2, duration_s=6.0)
    keys = ('relative_velocity_mps', 'load_pressure_pa', 'rope_speed_mps')
    part = run_closed_loop(sc, Law(), 2, duration_s=6.0, record=keys)
    assert set(part.truth) == set(keys) and set(full.truth) == set(TRUTH_KEYS)
    for k in keys:
        assert np.array_equal(part.truth[k], full.truth[k]), k
    assert np.array_equal(part.output, full.output)
    # truth_from_states with only tension/swing keys (needs P, V, L, u; not p, xs)
    pl = BatchPlant(None, sc, n=2)
    pl.set_brake(False)
    t, P, V, L, u = [], [], [], [], []
    for i in range(50):
        pl.step(law_cmds, 0.005)
        t.append(pl.t_s)
        P.append(pl.P.copy())
        V.append(pl.V.copy())
        L.append(pl.L.copy())
        u.append(pl.u.copy())
    args = (np.array(t), np.array(P), np.array(V), np.array(L), np.array(u))
    sub = pl.truth_from_states(*args, None, None, keys=('rope_tension_n', 'swing_alpha_rad', 'rope_slack'))
    all_ = pl.truth_from_states(*args, np.zeros((50, 2)), np.zeros((50, 2)))
    for k, v in sub.items():
        assert np.array_equal(v, all_[k]), k
    last = pl.truth()
    assert np.allclose(sub['rope_tension_n'][:, -1], last['rope_tension_n'], rtol=1e-12)


def test_friction_law_eq11_12_levels_and_slope():
    f_s, f_d, v_s, v_d = 3000.0, 2000.0, 0.005, 0.02
    assert kn.friction(v_s, f_s, f_d, v_s, v_d)[0] == pytest.approx(-f_s)
    assert kn.friction(-v_d, f_s, f_d, v_s, v_d)[0] == pytest.approx(f_d)
    assert kn.friction(0.0, f_s, f_d, v_s, v_d)[0] == 0.0
    assert kn.friction(1.0, f_s, f_d, v_s, v_d) == (-f_d, 0.0)
    # slope < 0 just off 0 (|F| rises), > 0 in the Stribeck drop (|F| falls to f_d)
    assert kn.friction(0.5 * v_s, f_s, f_d, v_s, v_d)[1] < 0.0
    assert kn.friction(0.5 * (v_s + v_d), f_s, f_d, v_s, v_d)[1] > 0.0


def test_spool_command_is_clipped_and_non_finite_is_zero():
    sc = load_scenario('paper_case1')
    pl = BatchPlant(None, sc, n=4)
    pl.set_brake(False)
    pl.step(np.array([np.nan, np.inf, -np.inf, 5.0]), 0.1)
    xs = pl.xs
    assert abs(xs[0]) < 1e-12 and abs(xs[1]) < 1e-12 and abs(xs[2]) < 1e-12
    assert 0.5 < xs[3] <= 1.0


def test_nan_state_propagates_without_raising():
    pl = BatchPlant(None, load_scenario('paper_case1'), n=2)
    pl.set_brake(False)
    pl.P[2, 0] = np.nan                      # as the node's fault injection does
    pl.step(0.1, 0.01)
    assert pl.finite().tolist() == [False, True]
    assert np.isnan(pl.truth()['payload_z_m'][0]) and np.isfinite(pl.truth()['payload_z_m'][1])


def test_a_kernel_that_fails_to_compile_is_named(monkeypatch):
    monkeypatch.setattr(kn, '_status', {})
    # a real typing failure inside numba: advance given a string for its state
    monkeypatch.setattr(kn, '_entry_calls', lambda: {'advance': lambda: kn.advance(
        'not an array', None, None, None, 1, 0.0, None, None, None, None, None, None, None, None)})
    with pytest.raises(kn.KernelError, match=r'hcs_plant_sim\.kernels\.advance: compile failed'):
        kn.ensure_compiled()
