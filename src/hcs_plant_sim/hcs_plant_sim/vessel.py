"""Wave-driven 6-DOF vessel motion and points on the vessels: eq. (4)-(6).

Motion of a vessel, u = [x, y, z, phi, theta, psi] (surge, sway, heave, roll, pitch,
yaw; world frame, z up), is the linear response of each DOF to the sea `waves.Sea`
through an RAO-style transfer function per DOF j:

    H_j(omega) = g_j * omega_n^2 / (omega_n^2 - omega^2 + 2 i zeta omega_n omega) * exp(i eps_j)

(g_j = gain in m/m or rad/m of wave amplitude, eps_j = phase; omega_n = 0 means a flat
RAO H_j = g_j exp(i eps_j)). For a component a sin(omega t + phi) of the wave at the
vessel, DOF j moves |H_j| a sin(omega t + phi + arg H_j). The target vessel sees the
same long-crested sea with a phase lag `wave_phase_lag_rad` (its distance along the
wave direction). Simplification: linear, frequency-domain RAOs instead of the
force-driven eq. (6); no drift, no coupling back from the crane load to the vessel.

A point r_M fixed in the vessel frame I_M (crane tip A, deck point, MRU) is, eq. (4)-(5):

    r_G = [x, y, z]^T + T_O r_M,                                                  (4)
    T_O = [[1, -psi, theta], [-psi, 1, -phi], [-theta, phi, 1]]                   (5)

(T_O as printed in the paper, small angles). Since T_O is linear in u, every
coordinate of every point is again a sum of harmonics, so positions, velocities and
accelerations are evaluated exactly (analytic derivatives) from one sin/cos per
component: `PointSet`, with the compiled `kernels.harmonics`.

Eq. (6), M u'' = F, with the generalised mass matrix of a ship symmetric about its
longitudinal plane, is given by `mass_matrix` for a force-driven use
(`force_driven_acceleration`); the RAO mode above is the default.
"""
from __future__ import annotations

import numpy as np

from hcs_plant_sim import kernels

DOFS = ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')


def transform_TO(phi, theta, psi) -> np.ndarray:
    """Eq. (5): small-angle transform from I_M to I_G (as printed in the paper)."""
    return np.array([[1.0, -psi, theta],
                     [-psi, 1.0, -phi],
                     [-theta, phi, 1.0]])


def point_in_world(u6, r_m) -> np.ndarray:
    """Eq. (4): world position of the vessel point r_M for the motion u6 (6,)."""
    u6 = np.asarray(u6, dtype=float)
    return u6[:3] + transform_TO(u6[3], u6[4], u6[5]) @ np.asarray(r_m, dtype=float)


def mass_matrix(mass_kg, x_cm_m, z_cm_m, i4_kgm2, i5_kgm2, i6_kgm2, i46_kgm2) -> np.ndarray:
    """Eq. (6): generalised 6x6 mass matrix M of the ship."""
    m, x, z = mass_kg, x_cm_m, z_cm_m
    return np.array([
        [m, 0, 0, 0, m * z, 0],
        [0, m, 0, -m * z, 0, m * x],
        [0, 0, m, 0, -m * x, 0],
        [0, -m * z, 0, i4_kgm2, 0, -i46_kgm2],
        [m * z, 0, -m * x, 0, i5_kgm2, 0],
        [0, m * x, 0, -i46_kgm2, 0, i6_kgm2],
    ], dtype=float)


def force_driven_acceleration(mass: np.ndarray, force6) -> np.ndarray:
    """Eq. (6) solved for u'' given the generalised force F (6,) or (6, T)."""
    return np.linalg.solve(mass, np.asarray(force6, dtype=float))


def rao(omega, gain, phase_rad, omega_n_radps, zeta) -> np.ndarray:
    """Complex RAO H(omega) of one DOF (see module docstring)."""
    w = np.asarray(omega, dtype=float)
    h = np.full(w.shape, gain, dtype=complex) * np.exp(1j * phase_rad)
    if omega_n_radps > 0.0:
        wn = omega_n_radps
        h = h * wn ** 2 / (wn ** 2 - w ** 2 + 2j * zeta * wn * w)
    return h


def dof_response(sea, rao_params: dict, wave_phase_lag_rad: float = 0.0):
    """Complex amplitude of each DOF per wave component, shape (6, N, K).

    rao_params: {dof: {gain, phase_rad, omega_n_radps, zeta}} for every DOF in DOFS.
    Component k of DOF j is Re/Im part of c_jk * exp(i (omega_k t + phi_k)):
    DOF_j(t) = sum_k Im(c_jk exp(i(omega_k t + phi_k))).
    """
    out = []
    for dof in DOFS:
        p = rao_params[dof]
        h = rao(sea.omega_radps, p['gain'], p['phase_rad'], p['omega_n_radps'], p['zeta'])
        out.append(sea.amplitude_m * h * np.exp(-1j * wave_phase_lag_rad))
    return np.stack(out)


class PointSet:
    """Positions/velocities/accelerations of vessel points, exact, for N plants.

    `channels` maps an output name to a complex coefficient array (N, K) so that
    channel(t) = sum_k Im(c_k exp(i(omega_k t + phi_k))). Built from the DOF responses
    with eq. (4)-(5): e.g. z of point r = heave - theta x_r + phi y_r + z_r(const).
    Evaluated by the compiled `kernels.harmonics` (one row when every plant sees the
    same sea, else one row per plant).
    """

    def __init__(self, sea):
        self.sea = sea
        self._names = []
        self._coef = []
        self._const = []

    def add(self, name, coef, const=0.0):
        self._names.append(name)
        self._coef.append(np.broadcast_to(np.asarray(coef, dtype=complex), self.sea.omega_radps.shape))
        self._const.append(float(const))

    def add_point(self, prefix, resp6, r_m, origin=(0.0, 0.0, 0.0)):
        """Add x, y, z of the point r_M (vessel frame) of a vessel with DOF response resp6."""
        sx, sy, sz, phi, th, psi = resp6
        x, y, z = (float(v) for v in r_m)
        # eq. (4)-(5): r_G = u[:3] + T_O r_M
        self.add(prefix + 'x', sx - psi * y + th * z, origin[0] + x)
        self.add(prefix + 'y', sy - psi * x - phi * z, origin[1] + y)
        self.add(prefix + 'z', sz - th * x + phi * y, origin[2] + z)

    def add_acceleration(self, name, of):
        """A channel holding the second time derivative of the channel `of`."""
        c = self._coef[self._names.index(of)]
        self.add(name, -(self.sea.omega_radps ** 2) * c)

    def finalize(self):
        c = np.stack(self._coef, axis=-1)  # (N, K, C)
        self.names = tuple(self._names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.const = np.array(self._const)
        sea = self.sea
        # rows that are the same in every plant (the same sea, or only the phases differ)
        same = lambda a: bool(np.all(a == a[:1]))           # noqa: E731
        if same(sea.omega_radps) and same(c):
            c = c[:1]
        self._omega = np.ascontiguousarray(sea.omega_radps[:1] if same(sea.omega_radps) else sea.omega_radps)
        self._phase = np.ascontiguousarray(sea.phase_rad[:1] if same(sea.phase_rad) else sea.phase_rad)
        self.rows = max(self._omega.shape[0], self._phase.shape[0], c.shape[0])
        w = self._omega[:, :, None] if self._omega.shape[0] == c.shape[0] else self._omega[:1, :, None]
        # Im(c e^{ia}) = Re(c) sin a + Im(c) cos a; d/dt: Im(i w c e^{ia}); d2/dt2: Im(-w^2 c e^{ia})
        cv = 1j * w * c
        ca = -(w ** 2) * c
        # maps [sin a (K), cos a (K)] -> [positions (C), velocities (C)], and -> accelerations
        self._pv = np.ascontiguousarray(np.concatenate([
            np.concatenate([c.real, cv.real], axis=-1), np.concatenate([c.imag, cv.imag], axis=-1)],
            axis=-2))                                                   # (R|1, 2K, 2C)
        self._acc = np.ascontiguousarray(np.concatenate([ca.real, ca.imag], axis=-2))   # (R|1, 2K, C)
        self._c2 = np.concatenate([self.const, np.zeros_like(self.const)])
        self._nc = len(self.names)
        return self

    def kernel_args(self):
        """(omega, phase, coef, c0) as `kernels.harmonics` takes them."""
        return self._omega, self._phase, self._pv, self._c2

    def evaluate_pv(self, t_s: float) -> np.ndarray:
        """Positions and velocities of every channel at t: array (2, R, C) (R = 1 for a
        shared sea)."""
        return self.evaluate_pv_many(np.array([float(t_s)]))[0]

    def evaluate_pv_many(self, t_s) -> np.ndarray:
        """evaluate_pv at many times: array (T, 2, R, C)."""
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t_s, dtype=float)))
        out = np.empty((t.size, self.rows, 2 * self._nc))
        kernels.harmonics_series(t, self._omega, self._phase, self._pv, self._c2, out)
        return out.reshape(t.size, self.rows, 2, self._nc).transpose(0, 2, 1, 3)

    def evaluate(self, t_s: float, derivs=(0, 1)):
        """A tuple of arrays (R, C), one per derivative (0 position, 1 velocity, 2
        acceleration)."""
        pv = self.evaluate_pv(t_s)
        out = []
        for d in derivs:
            if d == 2:
                acc = np.empty((1, self.rows, self._nc))
                kernels.harmonics_series(np.array([float(t_s)]), self._omega, self._phase, self._acc,
                                         np.zeros(self._nc), acc)
                out.append(acc[0])
            else:
                out.append(np.ascontiguousarray(pv[d]))
        return tuple(out)
