"""The plant model as a plain ODE y' = f(t, y; spool command) for reference integrators.

The same laws as `plant.BatchPlant` (`kernels.plant_rhs`: one plant, brake released,
spool inside its end stops): state y = [P (3), V (3), L_u, u, p_f, x_s, v_s, V_g]. Used
by the benchmark and the tests to compare the fixed-step implicit integrator with
scipy.integrate.solve_ivp (Radau).
"""
from __future__ import annotations

import numpy as np

from hcs_plant_sim import kernels as kn


def state_vector(plant) -> np.ndarray:
    """y of plant 0 (order of the module docstring)."""
    return np.concatenate([plant.P[:, 0], plant.V[:, 0],
                           [plant.L[0], plant.u[0], plant.p[0], plant.xs[0], plant.vs[0], plant.vg[0]]])


def set_state_vector(plant, y, t_s):
    """Write y into plant 0 at time t_s (the supply pressure from the gas volume)."""
    plant.set_state({'P': y[0:3, None], 'V': y[3:6, None], 'L': y[6:7], 'u': y[7:8], 'p': y[8:9],
                     'xs': y[9:10], 'vs': y[10:11], 'vg': y[11:12],
                     'ps': [kn.accumulator_pressure(y[11], plant.v0, plant.p0, plant.n_poly)],
                     't_s': t_s})


def make_rhs(plant):
    """f(t, y, cmd) for plant (n = 1) with its current constants and kinematics."""
    kn.ensure_compiled(('plant_rhs',))
    cf = plant._coefficients(plant.max_step_s)
    om, ph, coef, c0 = plant.points.kernel_args()
    cols = plant._tip_cols

    def rhs(t, y, cmd):
        dy = np.empty(12)
        kn.plant_rhs(float(t), np.ascontiguousarray(y, dtype=float), float(cmd), cf, om, ph, coef, c0, cols, dy)
        return dy
    return rhs


def radau_states(scenario, duration_s: float, command, segment_s: float = 0.05):
    """The reference run: Radau (rtol 1e-8) on make_rhs's ODE of one plant of `scenario`,
    brake released, the spool command `command(t_s)` held over each segment. Returns the
    state vectors at every segment boundary, shape (n_segments + 1, 12), and the plant
    (its state set to the last one)."""
    from scipy.integrate import solve_ivp
    from hcs_plant_sim.plant import BatchPlant
    plant = BatchPlant(None, scenario, n=1)
    plant.set_brake(False)
    y = state_vector(plant)
    rhs = make_rhs(plant)
    out = [y]
    scale = np.abs(y) + 1e-3
    n_seg = int(round(duration_s / segment_s))
    for i in range(n_seg):
        c = command(i * segment_s)
        sol = solve_ivp(lambda t, yy: rhs(t, yy, c), (i * segment_s, (i + 1) * segment_s), y,
                        method='Radau', rtol=1e-8, atol=1e-9 * scale)
        if not sol.success:
            raise RuntimeError(f'reference integration failed at t = {i * segment_s:.2f} s: {sol.message}')
        y = sol.y[:, -1]
        out.append(y)
    set_state_vector(plant, y, n_seg * segment_s)
    return np.array(out), plant


def kernel_states(scenario, duration_s: float, command, step_s: float, segment_s: float = 0.05):
    """The same run on the compiled kernel at physics step `step_s`: state vectors at every
    segment boundary, shape (n_segments + 1, 12)."""
    from hcs_plant_sim.plant import BatchPlant
    plant = BatchPlant(None, scenario, n=1, max_step_s=step_s)
    plant.set_brake(False)
    out = [state_vector(plant)]
    for i in range(int(round(duration_s / segment_s))):
        plant.step(command(i * segment_s), segment_s)
        out.append(state_vector(plant))
    return np.array(out)
