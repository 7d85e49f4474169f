"""Payload on an elastic rope from the crane tip: eq. (2), (7)-(9), tension, slack.

The derivation; the laws themselves are written once, in `kernels.py` (`rope_tension`,
`plant_step`, and the swing angles in `truth_series`).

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
eq. (2); note the paper's printed eq. (7) uses L' S_alpha C_beta where the derivative of
L C_alpha is L' C_alpha - L alpha' S_alpha. The plant integrates the Cartesian form
below, so it evaluates neither form of eq. (7)-(9).

Equations of motion in (alpha, beta, L) follow from the Lagrangian of the point mass
with the constraint d = L; we integrate the equivalent Cartesian form above (no
coordinate singularity at alpha or beta = 0 and the elastic rope is a force, not a
constraint), and report alpha, beta, L from it. Small-swing check: period
2 pi sqrt(L/g) (test_pendulum).
"""
