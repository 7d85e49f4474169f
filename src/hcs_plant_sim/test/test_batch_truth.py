"""Batch == N singles; ground-truth consistency; convergence of the scenario figures."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from plant_test_helpers import PiLaw, figures  # noqa: E402

from hcs_plant_sim.closed_loop import run_closed_loop  # noqa: E402
from hcs_plant_sim.plant import BatchPlant  # noqa: E402
from hcs_plant_sim.scenario import load_scenario  # noqa: E402


def test_batch_of_n_equals_n_single_runs():
    sc = load_scenario('jonswap_ss4')
    n = 4
    seeds = [0, 1, 2, 3]
    batch = BatchPlant(None, sc, n=n, seed=seeds)
    singles = [BatchPlant(None, sc, n=1, seed=s) for s in seeds]
    for p in [batch] + singles:
        p.set_brake(False)
    amp = np.array([0.3, -0.2, 0.1, 0.5])
    for i in range(1000):
        cmd = amp * np.sin(0.01 * i)
        batch.step(cmd, 0.005)
        for j, p in enumerate(singles):
            p.step(cmd[j:j + 1], 0.005)
    tb = batch.truth()
    sb = batch.sensors()
    for j, p in enumerate(singles):
        ts, ss = p.truth(), p.sensors()
        for k in tb:
            assert np.allclose(tb[k][j], ts[k][0], rtol=1e-12, atol=1e-12), k
        for k in sb:
            assert np.allclose(sb[k][j], ss[k][0], rtol=1e-12, atol=1e-12), k
    # a shared sea (int seed) is the same as giving every plant that seed
    shared = BatchPlant(None, sc, n=2, seed=5)
    per = BatchPlant(None, sc, n=2, seed=[5, 5])
    assert np.array_equal(shared.truth()['crane_tip_z_m'], per.truth()['crane_tip_z_m'])


def _run(sc, max_step, duration=60.0):
    law = PiLaw(0.3, 0.3, n=1, setpoint=sc.setpoint_mps, ramp=sc.setpoint_ramp_mps2)
    return run_closed_loop(sc, law, 1, duration_s=duration, control_dt_s=0.005, max_step_s=max_step)


def test_truth_consistency_payload_z_is_integral_of_vz():
    sc = load_scenario('paper_case1')
    r = _run(sc, 0.005, duration=30.0)
    z, vz, t = r.truth['payload_z_m'][0], r.truth['payload_vz_mps'][0], r.t_s
    integral = z[0] + np.concatenate([[0.0], np.cumsum(0.5 * (vz[1:] + vz[:-1]) * np.diff(t))])
    assert np.max(np.abs(z - integral)) < 1e-6
    rel = r.truth['relative_velocity_mps'] - (r.truth['payload_vz_mps'] - r.truth['target_deck_vz_mps'])
    assert np.all(rel == 0.0)
    assert np.all(np.isfinite(np.concatenate([v.ravel().astype(float) for v in r.truth.values()])))


def test_convergence_halving_the_step():
    for name in ('paper_case1', 'paper_case2'):
        sc = load_scenario(name)
        f1 = figures(_run(sc, 0.005), sc)
        f2 = figures(_run(sc, 0.0025), sc)
        for k in f1:
            assert abs(f1[k] - f2[k]) <= 0.005 * abs(f2[k]), (name, k, f1[k], f2[k])
