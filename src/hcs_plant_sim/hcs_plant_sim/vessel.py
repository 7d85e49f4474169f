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
component: `PointSet.evaluate`.

Eq. (6), M u'' = F, with the generalised mass matrix of a ship symmetric about its
longitudinal plane, is given by `mass_matrix` for a force-driven use
(`force_driven_acceleration`); the RAO mode above is the default.
"""
from __future__ import annotations

import numpy as np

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
    """

    def __init__(self, sea):
        self.sea = sea
        self._names = []
        self._coef = []
        self._const = []
        # same amplitudes and frequencies in every plant (only the seeded phases differ,
        # as for any seed list): one coefficient matrix serves all plants
        self._same_coef = bool(np.all(sea.amplitude_m == sea.amplitude_m[:1])
                               and np.all(sea.omega_radps == sea.omega_radps[:1]))
        self._shared = bool(self._same_coef and np.all(sea.phase_rad == sea.phase_rad[:1]))

    def add(self, name, coef, const=0.0):
        self._names.append(name)
        self._coef.append(np.asarray(coef, dtype=complex))
        self._const.append(float(const))

    def add_point(self, prefix, resp6, r_m, origin=(0.0, 0.0, 0.0)):
        """Add x, y, z of the point r_M (vessel frame) of a vessel with DOF response resp6."""
        sx, sy, sz, phi, th, psi = resp6
        x, y, z = (float(v) for v in r_m)
        # eq. (4)-(5): r_G = u[:3] + T_O r_M
        self.add(prefix + 'x', sx - psi * y + th * z, origin[0] + x)
        self.add(prefix + 'y', sy - psi * x - phi * z, origin[1] + y)
        self.add(prefix + 'z', sz - th * x + phi * y, origin[2] + z)

    def finalize(self):
        c = np.stack(self._coef, axis=-1)  # (N, K, C)
        self.names = tuple(self._names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.const = np.array(self._const)
        w = self.sea.omega_radps[:, :, None]
        if self._shared:
            c = c[:1]
            w = w[:1]
            self._omega = self.sea.omega_radps[0]
            self._phase = self.sea.phase_rad[0]
        elif self._same_coef:
            c = c[:1]
            w = w[:1]
            self._omega = self.sea.omega_radps[0]
            self._phase = self.sea.phase_rad
        else:
            self._omega = self.sea.omega_radps
            self._phase = self.sea.phase_rad
        # Im(c e^{i a}) = Re(c) sin a + Im(c) cos a
        # d/dt: Im(i w c e^{ia});  d2/dt2: Im(-w^2 c e^{ia})
        self._pos = (c.real, c.imag)
        cv = 1j * w * c
        self._vel = (cv.real, cv.imag)
        ca = -(w ** 2) * c
        self._acc = (ca.real, ca.imag)
        # fused position+velocity map: [sin, cos] (2K) -> [pos, vel] (2C)
        top = np.concatenate([self._pos[0], self._vel[0]], axis=-1)
        bot = np.concatenate([self._pos[1], self._vel[1]], axis=-1)
        self._pv = np.concatenate([top, bot], axis=-2)          # (N|1, 2K, 2C)
        self._pv0 = self._pv[0]
        self._c2 = np.concatenate([self.const, np.zeros_like(self.const)])
        self._nc = len(self.names)
        return self

    def evaluate_pv(self, t_s: float) -> np.ndarray:
        """Positions and velocities of every channel at t: array (2, N|1, C), fast path."""
        a = self._omega * t_s + self._phase
        sc = np.concatenate([np.sin(a), np.cos(a)], axis=-1)
        if self._shared:
            v = sc @ self._pv0 + self._c2
            return v.reshape(2, 1, self._nc)
        if self._same_coef:
            v = sc @ self._pv0 + self._c2
        else:
            v = np.matmul(sc[:, None, :], self._pv)[:, 0, :] + self._c2
        return v.reshape(v.shape[0], 2, self._nc).transpose(1, 0, 2)

    def evaluate_pv_many(self, t_s) -> np.ndarray:
        """evaluate_pv at many times: array (T, 2, N|1, C)."""
        t = np.asarray(t_s, dtype=float)
        rows = self._phase.shape[0] if self._phase.ndim == 2 else 1
        out = np.empty((t.size, 2, rows, self._nc))
        step = max(1, 2_000_000 // max(1, rows * self._pv.shape[1]))      # ~16 MB per chunk
        for i0 in range(0, t.size, step):
            tt = t[i0:i0 + step]
            if self._shared:
                a = np.outer(tt, self._omega) + self._phase            # (T, K)
                sc = np.concatenate([np.sin(a), np.cos(a)], axis=-1)  # (T, 2K)
                v = sc @ self._pv0 + self._c2                          # (T, 2C)
                out[i0:i0 + step] = v.reshape(tt.size, 2, 1, self._nc)
            elif self._same_coef:
                a = tt[:, None, None] * self._omega + self._phase[None]        # (T, N, K)
                sc = np.concatenate([np.sin(a), np.cos(a)], axis=-1)
                v = sc @ self._pv0 + self._c2                                   # (T, N, 2C)
                out[i0:i0 + step] = v.reshape(tt.size, -1, 2, self._nc).transpose(0, 2, 1, 3)
            else:
                a = tt[None, :, None] * self._omega[:, None, :] + self._phase[:, None, :]  # (N, T, K)
                sc = np.concatenate([np.sin(a), np.cos(a)], axis=-1)
                v = np.matmul(sc, self._pv) + self._c2                            # (N, T, 2C)
                out[i0:i0 + step] = v.reshape(v.shape[0], tt.size, 2, self._nc).transpose(1, 2, 0, 3)
        return out

    def evaluate(self, t_s: float, derivs=(0, 1)):
        """Returns a tuple of arrays (N, C) (or (1, C) for a shared sea), one per derivative."""
        a = self._omega * t_s + self._phase
        s, co = np.sin(a), np.cos(a)
        out = []
        for d in derivs:
            re, im = (self._pos, self._vel, self._acc)[d]
            if self._shared:
                v = s @ re[0] + co @ im[0]
                if d == 0:
                    v = v + self.const
                out.append(v[None, :])
            else:
                if self._same_coef:
                    v = s @ re[0] + co @ im[0]
                else:
                    v = np.einsum('nk,nkc->nc', s, re) + np.einsum('nk,nkc->nc', co, im)
                if d == 0:
                    v = v + self.const
                out.append(v)
        return tuple(out)
