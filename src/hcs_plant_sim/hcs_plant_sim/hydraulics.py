"""Electro-hydraulic winch drive: servo valve, eq. (13)-(14), supply, balance valve, friction.

All quantities of the drive are expressed at the rope (drum circumference), which keeps
the coupled integrator in `plant.py` scalar per plant:

    c_r = i_g D_m / r_d        rope-side displacement [m^3 per m of rope]
    M_w = (J_drum + i_g^2 J_1) / r_d^2              equivalent winch mass [kg]
    B_r = i_g^2 B_t / r_d^2                          viscous damping at the rope [N s/m]
    u   = r_d omega_drum        rope speed, > 0 paying out;  theta_m' = -i_g u / r_d
                                (motor turning in the hoisting direction is positive)

Servo valve (Table 1: 80 Hz, 0.8), spool position x in [-1, 1] (+1 = full hoist):

    x'' = omega_v^2 (x_cmd - x) - 2 zeta_v omega_v x',   |x| <= 1 (end stops)

integrated exactly over a step with the command held (zero-order hold, `ValveZoh`),
then clipped to the stops (the velocity is zeroed at a stop).

Orifice law of a critically-centred 4-way valve with load pressure p_f = p_A - p_B,
supply p_s, tank 0 (K_v = Q_rated / sqrt(dp_rated)):

    x >= 0:  Q_f = K_v x sqrt(p_s - p_f)                           (hoist)
    x <  0:  Q_f = K_v x sqrt(p_s + p_f - p_bv)                     (pay out)

The balance (counterbalance) valve, Table 1 20 bar, sits in the load-holding line: paying
out, the oil leaving the loaded chamber has to open it, so p_bv is lost across it; a
load-holding check keeps the flow from reversing into the supply (the square root's
argument is clipped at 0, so with the spool open towards hoisting and p_f > p_s the load
cannot run back). Below `laminar_pressure_pa` the root is replaced by a linear law with
the same value at the joint (laminar leakage region) so that dQ/dp is bounded.

Flow continuity, eq. (13), with theta_m' = -i_g u / r_d:

    Q_f = D_m theta_m' + V_t/(4 beta_e) p_f' + C_s1 p_f
    =>  C_h p_f' = Q_f + c_r u - C_s1 p_f,   C_h = V_t / (4 beta_e)

Torque balance, eq. (14), at the motor shaft, D_m p_f = J_1 theta_m'' + B_t theta_m' + T_w,
with the drum (inertia, rope tension T, friction) behind the gear, at the rope:

    M_w u' = T - c_r p_f - B_r u - F_f(u)

Friction F_f, eq. (11)-(12): Coulomb friction with the Stribeck-type velocity law of
ADAMS (cubic step from 0 to mu_s f_n at v_s, then to mu_d f_n at v_d); mu f_n is lumped
into `friction_static_n` / `friction_dynamic_n` at the rope (drum bearings, gear, sheave).
The rope is fixed on the drum (dead wraps), so rope-drum slip of eq. (11) is not
modelled; the brake is an ideal lock up to `brake_holding_force_n` (the rope-side pull
it can hold); beyond it the drum slips with the dynamic friction of the brake
(reported). The contact law eq. (10) (`contact_force`) is provided for payload-deck
landing but not enabled in the default scenarios (the payload stays above the deck).

Supply: pressure-compensated pump of `pump_flow_m3ps` (Table 1: 1000 l/min) into a gas
accumulator (Table 1: 1000 l), polytropic gas law p V_g^n = p_0 V_0^n (V_0 = total
volume at precharge p_0); the valve draws |Q_f| from it:

    V_g' = |Q_f| - Q_pump(p_s),   p_s = p_0 (V_0 / V_g)^n
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm


class ValveZoh:
    """Exact zero-order-hold discretisation of the 2nd-order servo valve for step h."""

    def __init__(self, natural_frequency_hz: float, damping_ratio: float, h_s: float):
        w = 2.0 * math.pi * natural_frequency_hz
        a = np.array([[0.0, 1.0], [-w * w, -2.0 * damping_ratio * w]])
        b = np.array([0.0, w * w])
        # augmented exponential: [[A, b], [0, 0]] gives Phi and Gamma
        m = np.zeros((3, 3))
        m[:2, :2] = a
        m[:2, 2] = b
        e = expm(m * h_s)
        self.phi = e[:2, :2]
        self.gam = e[:2, 2]
        self.h_s = h_s

    def step(self, x, v, cmd):
        """(x, v) -> (x+, v+) for command `cmd` held over h; spool clipped to [-1, 1]."""
        p, g = self.phi, self.gam
        xn = p[0, 0] * x + p[0, 1] * v + g[0] * cmd
        vn = p[1, 0] * x + p[1, 1] * v + g[1] * cmd
        if isinstance(xn, np.ndarray):
            hit = np.abs(xn) > 1.0
            if hit.any():
                xn = np.minimum(np.maximum(xn, -1.0), 1.0)
                vn = np.where(hit, 0.0, vn)
        elif abs(xn) > 1.0:
            xn, vn = max(-1.0, min(1.0, xn)), 0.0
        return xn, vn


def orifice_flow(x, p_f, p_s, k_v, p_bv, p_lam):
    """Valve load flow Q_f [m^3/s] and K_c = -dQ_f/dp_f >= 0 (module docstring)."""
    # hoist (x >= 0): dp = p_s - p_f ; pay out: dp = p_s + p_f - p_bv
    dp = np.maximum(np.where(x >= 0.0, p_s - p_f, p_s + p_f - p_bv), 0.0)
    # sqrt law above p_lam; below it linear with the same value at p_lam:
    # root = dp / sqrt(max(dp, p_lam)) is both
    sq = np.sqrt(np.maximum(dp, p_lam))
    kx = k_v * x
    q = kx * dp / sq
    # d root / d dp = 0.5 / sqrt(dp) above p_lam, 1 / sqrt(p_lam) below
    kc = np.abs(kx) * np.where(dp < p_lam, 1.0, 0.5) / sq   # >= 0: flow falls towards stall
    return q, kc


def stribeck_mu(v, f_s, f_d, v_s, v_d):
    """Eq. (11)-(12): friction force F (opposing v) and its slope dF/dv (<= 0 near 0).

    f_s = mu_s f_n, f_d = mu_d f_n. |F| rises as the cubic step 0 -> f_s on [0, v_s]
    and goes f_s -> f_d on [v_s, v_d]; both pieces written as one expression (the
    unused piece is 0 or saturated)."""
    a = np.abs(v)
    r1 = np.minimum(a * (1.0 / v_s), 1.0)
    r2 = np.minimum(np.maximum((a - v_s) * (1.0 / (v_d - v_s)), 0.0), 1.0)
    mag = f_s * r1 * r1 * (3.0 - 2.0 * r1) + (f_d - f_s) * r2 * r2 * (3.0 - 2.0 * r2)
    dmag = (6.0 / v_s) * f_s * r1 * (1.0 - r1) + (6.0 / (v_d - v_s)) * (f_d - f_s) * r2 * (1.0 - r2)
    return -np.sign(v) * mag, -dmag


class StribeckFriction:
    """`stribeck_mu` for fixed scalar f_s, f_d, v_s, v_d, its coefficients precomputed as
    0-d arrays (numpy combines an array with a 0-d array faster than with a Python
    float; the arithmetic, and so every result, is the same as stribeck_mu's)."""

    def __init__(self, f_s: float, f_d: float, v_s: float, v_d: float):
        c = np.asarray
        self.f_s = c(float(f_s))
        self.inv_v_s = c(1.0 / v_s)
        self.v_s = c(float(v_s))
        self.inv_dv = c(1.0 / (v_d - v_s))
        self.df = c(f_d - f_s)
        self.slope_s = c((6.0 / v_s) * f_s)
        self.slope_d = c((6.0 / (v_d - v_s)) * (f_d - f_s))
        self.zero, self.one, self.two, self.three = c(0.0), c(1.0), c(2.0), c(3.0)

    def __call__(self, v, abs_v=None):
        """Eq. (11)-(12): (F, dF/dv) as stribeck_mu(v, f_s, f_d, v_s, v_d); abs_v: |v| if
        the caller has it."""
        one, two, three = self.one, self.two, self.three
        a = np.abs(v) if abs_v is None else abs_v
        r1 = np.minimum(a * self.inv_v_s, one)
        r2 = np.minimum(np.maximum((a - self.v_s) * self.inv_dv, self.zero), one)
        mag = self.f_s * r1 * r1 * (three - two * r1) + self.df * r2 * r2 * (three - two * r2)
        dmag = self.slope_s * r1 * (one - r1) + self.slope_d * r2 * (one - r2)
        return -np.sign(v) * mag, -dmag


def contact_force(x, xdot, x1, k, n_exp, c_max, d):
    """Eq. (10): impact contact force of ADAMS (penetration x1 - x, step-ramped damping)."""
    pen = np.maximum(x1 - x, 0.0)
    s = np.clip(pen / d, 0.0, 1.0)
    step = c_max * s * s * (3.0 - 2.0 * s)
    f = k * pen ** n_exp - step * xdot
    return np.where(x < x1, np.maximum(f, 0.0), 0.0)


def pump_flow(p_s, q_max, p_cut, band):
    """Pressure-compensated pump: full flow below p_cut - band, 0 at p_cut."""
    return q_max * np.clip((p_cut - p_s) / band, 0.0, 1.0)


def accumulator_pressure(v_gas, v0, p0, n):
    return p0 * (v0 / v_gas) ** n


def accumulator_gas_volume(p, v0, p0, n):
    return v0 * (p0 / p) ** (1.0 / n)
