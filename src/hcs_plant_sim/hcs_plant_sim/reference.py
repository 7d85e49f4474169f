"""The plant model as a plain ODE y' = f(t, y; spool command) for reference integrators.

Same equations as `plant.BatchPlant` (one plant, brake released, spool inside its end
stops): state y = [P (3), V (3), L_u, u, p_f, x_s, v_s, V_g]. Used by the benchmark to
compare the fixed-step implicit integrator with scipy.integrate.solve_ivp (Radau) and
by tests; not meant to be fast.
"""
from __future__ import annotations

import math

import numpy as np


def state_vector(plant) -> np.ndarray:
    return np.concatenate([plant.P[:, 0], plant.V[:, 0],
                           [plant.L[0], plant.u[0], plant.p[0], plant.xs[0], plant.vs[0], plant.vg[0]]])


def make_rhs(plant):
    """f(t, y, cmd) for plant (n = 1) with its current constants and kinematics."""
    m, g, ea, eta = plant.m, plant.g, plant.ea, plant.eta
    c_r, c_h, m_w, b_r, c_s = plant.c_r, plant.c_h, plant.m_w, plant.b_r, plant.c_s
    f_s, f_d, v_s, v_d = plant.f_s, plant.f_d, plant.v_s, plant.v_d
    k_v, p_bv, p_lam = plant.k_v, plant.p_bv, plant.p_lam
    q_pump, p_cut, p_band = plant.q_pump, plant.p_cut, plant.p_band
    v0, p0, n_poly = plant.v0, plant.p0, plant.n_poly
    wv = 2.0 * math.pi * plant.valve_fn
    zv = plant.valve_zeta
    points = plant.points

    def rhs(t, y, cmd):
        kin = points.evaluate_pv(t)
        a = kin[0, 0, 0:3]
        va = kin[1, 0, 0:3]
        P, V = y[0:3], y[3:6]
        L, u, p, xs, vs, vg = y[6:12]
        D = P - a
        d = math.sqrt(float(D @ D))
        e = D / d
        srate = float(e @ (V - va)) - u
        k = ea / L
        T = max(k * (d - L) + eta * k * srate, 0.0)
        au = abs(u)
        r1 = min(au / v_s, 1.0)
        r2 = min(max((au - v_s) / (v_d - v_s), 0.0), 1.0)
        mag = f_s * r1 * r1 * (3.0 - 2.0 * r1) + (f_d - f_s) * r2 * r2 * (3.0 - 2.0 * r2)
        ff = -math.copysign(mag, u) if u != 0.0 else 0.0
        ps = p0 * (v0 / vg) ** n_poly
        dp_v = ps - p if xs >= 0.0 else ps + p - p_bv
        dp_v = max(dp_v, 0.0)
        q = k_v * xs * dp_v / math.sqrt(max(dp_v, p_lam))
        qp = q_pump * min(max((p_cut - ps) / p_band, 0.0), 1.0)
        dy = np.empty(12)
        dy[0:3] = V
        dy[3:6] = -(T / m) * e
        dy[5] -= g
        dy[6] = u
        dy[7] = (T - c_r * p - b_r * u + ff) / m_w
        dy[8] = (q + c_r * u - c_s * p) / c_h
        dy[9] = vs
        dy[10] = wv * wv * (cmd - xs) - 2.0 * zv * wv * vs
        dy[11] = abs(q) - qp
        return dy
    return rhs
