"""Shared helpers of the hcs_plant_sim unit tests (no ROS)."""
import numpy as np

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
    """Tiny local proportional-integral law on the relative velocity (tests only)."""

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
