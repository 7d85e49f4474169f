"""Vessel kinematics: eq. (4)-(5) points, RAO responses, eq. (6) mass matrix."""
import numpy as np

from hcs_plant_sim import vessel, waves


def test_point_set_matches_eq4_transform_and_derivatives():
    sea = waves.harmonic_sea(2.0, 0.6, 0.3, seeds=[0])
    rao = {d: {'gain': g, 'phase_rad': 0.2 * i, 'omega_n_radps': 0.8, 'zeta': 0.3}
           for i, (d, g) in enumerate(zip(vessel.DOFS, (0.3, 0.2, 1.0, 0.02, 0.03, 0.01)))}
    resp = vessel.dof_response(sea, rao)
    ps = vessel.PointSet(sea)
    r = (25.0, -4.0, 35.0)
    ps.add_point('tip_', resp, r)
    for j, d in enumerate(vessel.DOFS):
        ps.add(d, resp[j])
    ps.finalize()
    for t in (0.0, 1.3, 7.7):
        kin = ps.evaluate_pv(t)[:, 0]
        u6 = kin[0, 3:9]
        assert np.allclose(kin[0, 0:3], vessel.point_in_world(u6, r), atol=1e-12)
        h = 1e-5
        fd = (ps.evaluate_pv(t + h)[0, 0] - ps.evaluate_pv(t - h)[0, 0]) / (2 * h)
        assert np.allclose(kin[1], fd, atol=1e-6)
        (acc,) = ps.evaluate(t, (2,))
        fd2 = (ps.evaluate_pv(t + h)[1, 0] - ps.evaluate_pv(t - h)[1, 0]) / (2 * h)
        assert np.allclose(acc[0], fd2, atol=1e-5)


def test_rao_low_frequency_gain_and_resonance():
    h = vessel.rao(np.array([1e-4, 1.0]), 1.0, 0.0, 1.0, 0.2)
    assert abs(abs(h[0]) - 1.0) < 1e-6 and abs(abs(h[1]) - 1.0 / 0.4) < 1e-9


def test_mass_matrix_eq6_symmetric_positive_definite():
    m = vessel.mass_matrix(8e6, 0.0, 2.0, 3e9, 5e9, 5.5e9, 0.0)
    assert np.allclose(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    f = np.array([0, 0, 8e6 * 0.5, 0, 0, 0])
    assert np.allclose(vessel.force_driven_acceleration(m, f)[2], 0.5)
