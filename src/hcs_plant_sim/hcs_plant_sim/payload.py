"""Payload on an elastic rope from the crane tip: eq. (2), (7)-(9), tension, slack.

The payload P is a 3-D point mass m hanging from the crane tip A (moving with the
crane vessel, eq. 4-5) on a rope whose unstretched paid-out length is L_u (set by the
winch, L_u' = u = rope speed). With d = |P - A| and e = (P - A)/d:

    stretch  s = d - L_u,   s' = e.(V - V_A) - u
    tension  T = max(0, k s + c s'),   k = EA / L_u,  c = eta EA / L_u   (Kelvin-Voigt)
    m P'' = -T e - m g z_hat                                            (Newton)

The rope cannot push: T = 0 whenever k s + c s' <= 0 (slack rope, reported).

Swing angles and length of eq. (2): P - A = [L C_alpha, L S_alpha C_beta, -L S_alpha S_beta]
with L = d, so alpha = arccos(dx / L) and beta = atan2(-dz, dy); hanging straight down
alpha = beta = pi/2 (the paper's convention). Eq. (7)-(9) are the time derivative of
eq. (2) (`payload_velocity`); note the paper's printed eq. (7) uses L' S_alpha C_beta
where the derivative of L C_alpha is L' C_alpha - L alpha' S_alpha: we implement the
derivative of eq. (2) exactly, which reduces to the printed eq. (8)-(9) up to the same
relabelling.

Equations of motion in (alpha, beta, L) follow from the Lagrangian of the point mass
with the constraint d = L; we integrate the equivalent Cartesian form above (no
coordinate singularity at alpha or beta = 0 and the elastic rope is a force, not a
constraint), and report alpha, beta, L from it. Small-swing check: period
2 pi sqrt(L/g) (test_pendulum).
"""
from __future__ import annotations

import numpy as np


def swing_angles(dx, dy, dz):
    """Eq. (2) inverted: (alpha, beta, L) from P - A."""
    length = np.sqrt(dx * dx + dy * dy + dz * dz)
    alpha = np.arccos(np.clip(dx / np.maximum(length, 1e-12), -1.0, 1.0))
    beta = np.arctan2(-dz, dy)
    return alpha, beta, length


def payload_offset(alpha, beta, length):
    """Eq. (2): P - A from the swing angles and the cable length."""
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    return np.array([length * ca, length * sa * cb, -length * sa * sb])


def payload_velocity(v_tip, alpha, beta, length, alpha_dot, beta_dot, length_dot):
    """Eq. (7)-(9): payload velocity as the time derivative of eq. (2)."""
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    vx = v_tip[0] + length_dot * ca - length * alpha_dot * sa
    vy = v_tip[1] + length_dot * sa * cb + length * alpha_dot * ca * cb - length * beta_dot * sa * sb
    vz = v_tip[2] - length_dot * sa * sb - length * alpha_dot * ca * sb - length * beta_dot * sa * cb
    return np.array([vx, vy, vz])


def rope_tension(stretch_m, stretch_rate_mps, ea_n, eta_s, unstretched_m):
    """Tension of the elastic rope; it cannot push (0 when slack)."""
    k = ea_n / unstretched_m
    return np.maximum(k * stretch_m + eta_s * k * stretch_rate_mps, 0.0)
