"""Shared helpers of the hcs_plant_sim unit tests and scripts/bench/plant.py (no ROS)."""
import numpy as np

from hcs_common.metrics import compensating_window, compensation_ratio, rms
from hcs_plant_sim.scenario import validate_scenario


def make_scenario(**kw):
    """An in-memory scenario; keyword arguments override the calm defaults."""
    d = {
        'name': 'test', 'description': 'unit test', 'duration_s': 60.0, 'seed': 0,
        'sea': {'type': 'harmonic', 'height_m': 0.0, 'omega_radps': 1.0},
        'payload_mass_kg': 30000.0, 'initial_rope_length_m': 22.0, 'deck_clearance_m': 30.0,
        'setpoint_mps': 0.0, 'setpoint_ramp_mps2': 0.1,
        'controller_timeline': [{'t_s': 0.0, 'mode': 'COMPENSATING'}],
    }
    d.update(kw)
    return validate_scenario(d, '<test>')


class PiLaw:
    """Tiny local proportional-integral law on the relative velocity, so that the plant's
    tests and benchmark do not depend on hcs_controller."""

    def __init__(self, kp, ki, n=1, setpoint=0.0, ramp=0.15):
        self.kp, self.ki, self.n, self.sp, self.ramp = kp, ki, n, setpoint, ramp

    def reset(self):
        self.i = np.zeros(self.n)
        self.r = 0.0

    def step(self, sensors, dt_s, mode):
        if mode != 'COMPENSATING':
            self.i[:] = 0.0
            self.r = 0.0
            return np.zeros(self.n)
        step = self.ramp * dt_s
        self.r = self.r + float(np.clip(self.sp - self.r, -step, step))
        e = self.r - sensors['relative_velocity_mps']
        self.i += e * dt_s
        return np.clip(self.kp * e + self.ki * self.i, -1.0, 1.0)


def figures(r, sc) -> dict:
    """Scenario figures of plant 0 of a run_closed_loop result over the compensating
    window (hcs_common.metrics)."""
    m = compensating_window(r.t_s, r.compensating[0])
    tr = {k: v[0][m] for k, v in r.truth.items()}
    return {
        'compensation_ratio': float(compensation_ratio(tr['relative_velocity_mps'], sc.setpoint_mps,
                                                       tr['crane_tip_vz_mps'], tr['target_deck_vz_mps'])),
        'rms_error_mps': float(rms(tr['relative_velocity_mps'] - sc.setpoint_mps)),
        'max_tension_n': float(np.max(tr['rope_tension_n'])),
        'rms_rope_speed_mps': float(rms(tr['rope_speed_mps'])),
    }
