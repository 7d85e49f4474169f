"""Physics checks of the plant core (issue 3, 'Tests that must exist')."""
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from plant_test_helpers import make_scenario  # noqa: E402

from hcs_plant_sim.params import load_plant_params  # noqa: E402
from hcs_plant_sim.plant import BatchPlant  # noqa: E402


def _crossings(t, x):
    s = np.signbit(x)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    # linear interpolation of the zero crossing
    return t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])


def test_small_swing_pendulum_period():
    sc = make_scenario(initial_rope_length_m=22.0)
    pl = BatchPlant(None, sc, n=1)
    pl.set_brake(True)                    # winch locked
    tip_x = pl.P[0].copy()
    pl.P[0] += 0.3                        # 0.8 deg swing in x
    d_rest = 22.0 * (1.0 + pl.m * pl.g / pl.ea)
    t, x = [], []
    for _ in range(12000):                # 60 s
        pl.step(0.0, 0.005)
        t.append(pl.t_s)
        x.append(pl.P[0, 0] - tip_x[0])
    c = _crossings(np.array(t), np.array(x))
    period = 2.0 * np.mean(np.diff(c))
    expected = 2.0 * math.pi * math.sqrt(d_rest / pl.g)
    assert abs(period / expected - 1.0) < 0.01, (period, expected)


def test_locked_winch_tension_and_payload_follows_tip():
    # at rest in calm water: T = m g
    pl = BatchPlant(None, make_scenario(), n=1)
    pl.set_brake(True)
    for _ in range(2000):
        pl.step(0.0, 0.005)
    tr = pl.truth()
    assert abs(tr['rope_tension_n'][0] / (pl.m * pl.g) - 1.0) < 0.005
    # a long, slow crane-vessel heave: the payload follows the tip, mean tension m g
    sc = make_scenario(sea={'type': 'harmonic', 'height_m': 2.0, 'omega_radps': 0.3},
                       vessels={'crane': {d: {'gain': 0.0} for d in
                                          ('surge', 'sway', 'roll', 'pitch', 'yaw')}})
    pl = BatchPlant(None, sc, n=1)
    pl.set_brake(True)
    tip_vz, pay_vz, ten, gap = [], [], [], []
    for _ in range(8400):                 # 42 s = 2 wave periods
        pl.step(0.0, 0.005)
        tr = pl.truth()
        tip_vz.append(tr['crane_tip_vz_mps'][0])
        pay_vz.append(tr['payload_vz_mps'][0])
        ten.append(tr['rope_tension_n'][0])
        gap.append(tr['crane_tip_z_m'][0] - tr['payload_z_m'][0])
    tip_vz, pay_vz = np.array(tip_vz), np.array(pay_vz)
    assert np.std(tip_vz) > 0.1
    assert np.sqrt(np.mean((pay_vz - tip_vz) ** 2)) < 0.02 * np.sqrt(np.mean(tip_vz ** 2))
    assert np.ptp(gap) < 0.01
    assert abs(np.mean(ten) / (pl.m * pl.g) - 1.0) < 0.005


def test_hydraulic_natural_frequency_linearised_vs_simulated():
    # stiff rope: the payload rides on the drum; eq. (13)-(14) linearised with the valve
    # closed: omega_h^2 = (4 beta_e / V_t) c_r^2 / (M_w + m)
    params = load_plant_params()
    params['rope']['axial_stiffness_n'] = 1.0e12
    pl = BatchPlant(params, make_scenario(initial_rope_length_m=20.0), n=1, max_step_s=2e-4)
    pl.set_losses(False)
    pl.set_brake(False)
    expected = pl.derived['hydraulic_natural_frequency_rigid_hz']
    pl.step(0.05, 0.02)                   # 20 ms spool pulse, then closed
    t, u = [], []
    for _ in range(5000):                 # 1 s
        pl.step(0.0, 2e-4)
        t.append(pl.t_s)
        u.append(pl.u[0])
    u = np.array(u) - np.mean(u)
    c = _crossings(np.array(t), u)
    f_sim = 1.0 / (2.0 * np.mean(np.diff(c)))
    assert abs(f_sim / expected - 1.0) < 0.05, (f_sim, expected)
    assert expected > 5.0 * 0.25          # well above the wave frequencies (< 0.25 Hz)


def test_energy_conserved_without_losses():
    pl = BatchPlant(None, make_scenario(initial_rope_length_m=22.0), n=1, max_step_s=0.001)
    pl.set_losses(False)
    pl.set_brake(False)                   # drum free, held by the trapped oil only
    pl.P[0] += 1.0                        # swing
    pl.P[2] -= 0.005                      # and an axial (rope + hydraulic) oscillation
    e0 = pl.mechanical_energy()[0]
    es, ke = [], []
    for _ in range(60000):                # 60 s at 1 ms
        pl.step(0.0, 0.001)
        es.append(pl.mechanical_energy()[0])
        ke.append(0.5 * pl.m * float(np.sum(pl.V[:, 0] ** 2)))
    ref = max(ke)                         # the energy being exchanged
    drift = np.max(np.abs(np.array(es) - e0))
    assert drift < 0.001 * ref, (drift, ref)


def test_brake_holds_against_full_spool_and_rope_end_stops():
    pl = BatchPlant(None, make_scenario(initial_rope_length_m=5.0), n=2)
    pl.set_brake(True)
    pl.step(np.array([1.0, -1.0]), 2.0)          # full hoist / full pay-out on the brake
    assert np.all(pl.u == 0.0) and np.all(pl.L == 5.0)
    pl.set_brake(False)
    pl.step(np.array([1.0, 0.0]), 5.0)           # hoist into the two-block stop
    assert pl.L[0] == pl.l_min and pl.finite().all()
    assert pl.truth()['rope_tension_n'][0] > 0.0
