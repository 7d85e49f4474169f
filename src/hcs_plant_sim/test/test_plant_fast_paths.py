"""The batch plant's shortcuts give the values of the plain computation they replace.

(precomputed mid-step tip table, StribeckFriction with 0-d coefficients, truth of a
subset of the fields, recording only the state those fields need)."""
import numpy as np

from hcs_plant_sim import hydraulics as hyd
from hcs_plant_sim.closed_loop import run_closed_loop
from hcs_plant_sim.plant import TRUTH_KEYS, BatchPlant
from hcs_plant_sim.scenario import load_scenario


def test_stribeck_friction_equals_stribeck_mu_bit_for_bit():
    f_s, f_d, v_s, v_d = 3000.0, 2000.0, 0.005, 0.02
    fr = hyd.StribeckFriction(f_s, f_d, v_s, v_d)
    rng = np.random.default_rng(1)
    v = np.concatenate([rng.normal(0.0, 0.03, 500), [0.0, -0.0, v_s, -v_s, v_d, -v_d, 1.0, -1.0]])
    f_ref, df_ref = hyd.stribeck_mu(v, f_s, f_d, v_s, v_d)
    f, df = fr(v)
    assert np.array_equal(f, f_ref) and np.array_equal(df, df_ref)
    # the slope is negative just off 0 (Stribeck), 0 in the sliding range
    near = (np.abs(v) > 0.0) & (np.abs(v) < 0.5 * v_s)
    assert near.any() and df[near].max() < 0.0 and np.all(df[np.abs(v) > v_d] == 0.0)


def _drive(pl, steps=1500, brake_until=200):
    """A varying command on a plant whose brake is released after `brake_until` steps."""
    pl.set_brake(True)
    amp = np.linspace(0.2, 0.9, pl.n)
    for i in range(steps):
        if i == brake_until:
            pl.set_brake(False)
        pl.step(amp * np.sin(0.02 * i), 0.005)
    return pl.get_state()


def test_kinematics_table_path_equals_the_evaluated_path():
    # per-plant seeds (tip differs per plant) and a shared sea (one tip row)
    for seed in ([0, 1, 2], 3):
        sc = load_scenario('jonswap_ss4')
        tab = BatchPlant(None, sc, n=3, seed=seed)
        assert tab.precompute_kinematics(1500 * 0.005, 0.005)
        ref = BatchPlant(None, sc, n=3, seed=seed)
        s_tab, s_ref = _drive(tab), _drive(ref)
        assert tab._ktab is not None and ref._ktab is None     # the table was used to the end
        for k in ('P', 'V', 'L', 'u', 'p', 'xs', 'vs', 'ps'):
            scale = np.abs(s_ref[k]).max() + 1e-30
            assert np.abs(s_tab[k] - s_ref[k]).max() <= 1e-9 * scale, (seed, k)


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
