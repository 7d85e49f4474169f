"""Sea surface elevation at the vessels: eq. (2) and irregular seas (JONSWAP / PM).

Every sea is held as a finite sum of harmonic components

    eta(t) = sum_k a_k sin(omega_k t + phi_k),

so that the (linear) vessel response of each degree of freedom is the same sum with
each component scaled and phase-shifted by the RAO (see `vessel.py`).

Eq. (2) of the paper (wave disturbance split into a harmonic at the dominant
frequency and a small random term):

    s_w(t) = f_a sin(Omega t + epsilon) + B xi(t)                               (2)

`harmonic_sea` builds the first term with f_a = height_m / 2 (the paper's "wave
height" h_w is taken as crest-to-trough, so the amplitude is half of it), and B xi
as a band-limited zero-mean Gaussian process: `random_components` harmonics with
equal amplitude and seeded uniform phases spread over
[Omega - band/2, Omega + band/2], scaled so that the RMS of B xi is B (`random_B_m`).

Irregular seas: a one-sided spectrum S(omega) [m^2 s / rad] discretised on
`n_components` equal bins of width d_omega on [omega_min, omega_max]; component
amplitude a_k = sqrt(2 S(omega_k) d_omega), phases phi_k ~ U[0, 2 pi) from the seed.
With omega_p = 2 pi / Tp and sigma = 0.07 (omega <= omega_p) / 0.09 (omega > omega_p):

    S_PM(omega) = (5/16) Hs^2 omega_p^4 omega^-5 exp(-5/4 (omega_p/omega)^4)
    S_J(omega)  = C(gamma) S_PM(omega) gamma^r,  r = exp(-(omega-omega_p)^2 / (2 sigma^2 omega_p^2))
    C(gamma)    = 1 - 0.287 ln(gamma)        (DNV-RP-C205, eq. 3.5.5.4)

gamma = 1 gives Pierson-Moskowitz. Hs = 4 sqrt(m0) with m0 = integral of S.
Simplification: long-crested sea, no directional spreading; the wave at the target
vessel is the same sea delayed by a fixed phase lag (see `vessel.py`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hcs_plant_sim import kernels

# Sea-state presets (WMO sea state code, significant wave height upper bound of the
# band, a typical peak period for the North Sea; source: WMO code 3700 and DNV-RP-C205
# table of Tp ranges). Values are for defaults in scenarios, not limits.
SEA_STATE_PRESETS = {
    'calm': {'hs_m': 0.1, 'tp_s': 3.0, 'gamma': 1.0},
    'sea_state_2': {'hs_m': 0.5, 'tp_s': 4.5, 'gamma': 3.3},
    'sea_state_3': {'hs_m': 1.25, 'tp_s': 6.5, 'gamma': 3.3},
    'sea_state_4': {'hs_m': 2.5, 'tp_s': 8.0, 'gamma': 3.3},
    'sea_state_5': {'hs_m': 4.0, 'tp_s': 10.0, 'gamma': 3.3},
    'sea_state_6': {'hs_m': 6.0, 'tp_s': 12.0, 'gamma': 3.3},
}


@dataclass(frozen=True)
class Sea:
    """Harmonic components of a sea, one realisation per plant.

    amplitude_m, omega_radps, phase_rad: arrays of shape (N, K) (N plants, K components).
    """
    amplitude_m: np.ndarray
    omega_radps: np.ndarray
    phase_rad: np.ndarray

    @property
    def n(self) -> int:
        return self.amplitude_m.shape[0]

    def elevation(self, t_s) -> np.ndarray:
        """eta(t) for every plant, shape (N,) (t scalar) or (N, T) (t array)."""
        t = np.asarray(t_s, dtype=float)
        ts = np.ascontiguousarray(np.atleast_1d(t))
        # eta = sum_k a_k sin(omega_k t + phi_k): the sin columns carry a_k, the cos columns 0
        coef = np.concatenate([self.amplitude_m, np.zeros_like(self.amplitude_m)], axis=1)[:, :, None]
        out = np.empty((ts.size, self.n, 1))
        kernels.harmonics_series(ts, np.ascontiguousarray(self.omega_radps), np.ascontiguousarray(self.phase_rad),
                                 np.ascontiguousarray(coef), np.zeros(1), out)
        eta = out[:, :, 0].T
        return eta[:, 0] if t.ndim == 0 else np.ascontiguousarray(eta)


def _rngs(seeds):
    return [np.random.default_rng(int(s)) for s in seeds]


def harmonic_sea(height_m: float, omega_radps: float, phase_rad: float = 0.0,
                 random_B_m: float = 0.0, random_band_radps: float = 0.0,
                 random_components: int = 0, seeds=(0,)) -> Sea:
    """Eq. (2): f_a sin(Omega t + epsilon) + B xi, one realisation of xi per seed."""
    n = len(seeds)
    k = 1 + (int(random_components) if random_B_m > 0.0 else 0)
    amp = np.zeros((n, k))
    om = np.zeros((n, k))
    ph = np.zeros((n, k))
    amp[:, 0] = 0.5 * height_m
    om[:, 0] = omega_radps
    ph[:, 0] = phase_rad
    if k > 1:
        kr = k - 1
        lo = max(omega_radps - 0.5 * random_band_radps, 0.05)
        hi = max(omega_radps + 0.5 * random_band_radps, lo + 1e-3)
        w = np.linspace(lo, hi, kr)
        # equal amplitudes with RMS of the sum = B: kr * a^2 / 2 = B^2
        a = random_B_m * np.sqrt(2.0 / kr)
        for i, rng in enumerate(_rngs(seeds)):
            amp[i, 1:] = a
            om[i, 1:] = w
            ph[i, 1:] = rng.uniform(0.0, 2.0 * np.pi, kr)
    return Sea(amp, om, ph)


def pm_spectrum(omega, hs_m: float, tp_s: float) -> np.ndarray:
    """Pierson-Moskowitz one-sided spectrum S(omega) [m^2 s/rad]."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * np.pi / tp_s
    with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
        s = 5.0 / 16.0 * hs_m ** 2 * wp ** 4 * w ** -5 * np.exp(-1.25 * (wp / w) ** 4)
    return np.where(w > 0, s, 0.0)


def jonswap_spectrum(omega, hs_m: float, tp_s: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP spectrum (DNV-RP-C205 3.5.5); gamma = 1 is Pierson-Moskowitz."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * np.pi / tp_s
    sigma = np.where(w <= wp, 0.07, 0.09)
    r = np.exp(-((w - wp) ** 2) / (2.0 * sigma ** 2 * wp ** 2))
    return (1.0 - 0.287 * np.log(gamma)) * pm_spectrum(w, hs_m, tp_s) * gamma ** r


def spectrum_sea(hs_m: float, tp_s: float, gamma: float = 3.3, n_components: int = 128,
                 omega_min_radps: float | None = None, omega_max_radps: float | None = None,
                 seeds=(0,)) -> Sea:
    """Irregular long-crested sea from a JONSWAP (or PM, gamma=1) spectrum."""
    wp = 2.0 * np.pi / tp_s
    lo = 0.4 * wp if omega_min_radps is None else omega_min_radps
    hi = 3.0 * wp if omega_max_radps is None else omega_max_radps
    k = int(n_components)
    dw = (hi - lo) / k
    w = lo + dw * (np.arange(k) + 0.5)
    a = np.sqrt(2.0 * jonswap_spectrum(w, hs_m, tp_s, gamma) * dw)
    n = len(seeds)
    ph = np.empty((n, k))
    for i, rng in enumerate(_rngs(seeds)):
        ph[i] = rng.uniform(0.0, 2.0 * np.pi, k)
    return Sea(np.tile(a, (n, 1)), np.tile(w, (n, 1)), ph)


def estimate_hs_tp(eta: np.ndarray, dt_s: float, n_bins: int | None = None):
    """Hs = 4 sqrt(m0) and Tp from the periodogram of a record (for tests/reports).

    Returns (hs_m, tp_s, d_omega_radps): d_omega is the periodogram's frequency bin.
    """
    x = np.asarray(eta, dtype=float) - np.mean(eta)
    hs = 4.0 * np.std(x)
    spec = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(x.size, dt_s)
    i = int(np.argmax(spec[1:])) + 1
    return hs, 1.0 / f[i], 2.0 * np.pi * (f[1] - f[0])
