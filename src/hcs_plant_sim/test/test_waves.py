"""Sea realisations: JONSWAP Hs/Tp recovered, eq. (2) harmonic + B xi."""
import math

import numpy as np

from hcs_plant_sim import waves


def test_jonswap_realisation_recovers_hs_and_tp():
    hs, tp = 2.5, 8.0
    sea = waves.spectrum_sea(hs, tp, gamma=3.3, n_components=128, seeds=[11])
    d_omega = sea.omega_radps[0, 1] - sea.omega_radps[0, 0]
    dt = 0.25
    t = np.arange(0.0, 3 * 3600.0, dt)    # 3 h record
    eta = sea.elevation(t)[0]
    hs_est, tp_est, _ = waves.estimate_hs_tp(eta, dt)
    assert abs(hs_est / hs - 1.0) < 0.05, hs_est
    w_est, w_p = 2 * math.pi / tp_est, 2 * math.pi / tp
    assert abs(w_est - w_p) <= d_omega, (w_est, w_p, d_omega)


def test_pierson_moskowitz_is_jonswap_gamma_1():
    w = np.linspace(0.2, 3.0, 50)
    assert np.allclose(waves.jonswap_spectrum(w, 3.0, 9.0, 1.0), waves.pm_spectrum(w, 3.0, 9.0))


def test_harmonic_sea_eq2_amplitude_and_random_rms():
    sea = waves.harmonic_sea(0.5, 1.4, 0.0, random_B_m=0.05, random_band_radps=0.4,
                             random_components=16, seeds=[1, 2])
    t = np.arange(0.0, 2000.0, 0.05)
    eta = sea.elevation(t)
    harmonic = 0.25 * np.sin(1.4 * t)
    rnd = eta - harmonic
    assert np.allclose(np.sqrt(np.mean(rnd ** 2, axis=1)), 0.05, rtol=0.1)
    assert not np.allclose(rnd[0], rnd[1])          # seeds differ
    again = waves.harmonic_sea(0.5, 1.4, 0.0, 0.05, 0.4, 16, seeds=[1]).elevation(t)[0]
    assert np.array_equal(again, eta[0])            # seeded: reproducible
