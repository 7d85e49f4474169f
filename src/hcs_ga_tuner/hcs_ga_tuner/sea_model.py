"""The tuner's batch model for an estimated sea state (ROS-free).

The base scenario (config/scenarios/NAME.yaml) supplies the vessels, payload, rope,
set point and plant overrides; its sea is replaced by a harmonic sea (eq. 2, no
random part) at the estimated dominant frequency, whose wave amplitude is the
estimated MRU heave amplitude divided by the crane vessel's RAO from wave elevation
to the vertical motion of the MRU point at that frequency (vessel.py, eq. 4-5:
z_MRU = heave - pitch * x_MRU + roll * y_MRU). The model's controller timeline is
ARMED at 0 and COMPENSATING from ``compensate_at_s``: each evaluation scores the
setpoint step and the disturbance rejection over the horizon. ``delay_s`` delays the
command by whole control periods (the real loop's CAN/DDS transport delay): without
it the model accepts gains that drive the real loop into OVER_PRESSURE.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from hcs_common.config import ConfigError

from hcs_ga_tuner.ga_base import check_float
from hcs_ga_tuner.objective import AcceptanceLimits, ObjectiveWeights, PopulationEvaluator
from hcs_ga_tuner.sea_state import SeaState

SOURCE = 'tuner'


def _rao_params(plant: dict, scenario, vessel: str = 'crane') -> dict:
    key = 'crane_vessel' if vessel == 'crane' else 'target_vessel'
    out = {dof: dict(plant[key][dof]) for dof in ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')}
    for dof, over in (scenario.vessels or {}).get(vessel, {}).items():
        out[dof].update(over)
    return out


def mru_heave_rao(omega_radps: float, plant: dict, scenario) -> complex:
    """Complex transfer from wave amplitude to the MRU point's vertical motion."""
    from hcs_plant_sim.vessel import rao
    p = _rao_params(plant, scenario)
    x, y, _z = plant['crane_vessel']['mru_m']
    w = np.asarray(omega_radps, float)

    def h(dof):
        q = p[dof]
        return rao(w, q['gain'], q['phase_rad'], q['omega_n_radps'], q['zeta'])
    return complex(h('heave') - x * h('pitch') + y * h('roll'))


def with_controller_fault_limits(limits: AcceptanceLimits | None, controller_params_file=None):
    """Acceptance limits carrying the real loop's FAULT limits (load pressure, rope
    speed) from the controller params file, unless they are set already."""
    from hcs_controller.settings import load_parameters
    limits = limits or AcceptanceLimits()
    if limits.max_load_pressure_pa == float('inf') and limits.max_rope_speed_mps == float('inf'):
        node = load_parameters(controller_params_file)
        limits = dataclasses.replace(limits, max_load_pressure_pa=node['load_pressure_max_pa'],
                                     max_rope_speed_mps=node['rope_speed_max_mps'])
    return limits


class ModelBuilder:
    def __init__(self, scenario, controller_params_file=None, weights: ObjectiveWeights | None = None,
                 limits: AcceptanceLimits | None = None, horizon_s: float = 30.0,
                 control_dt_s: float = 0.005, seed: int = 0, compensate_at_s: float = 1.0,
                 delay_s: float = 0.0):
        from hcs_controller.settings import settings_from_yaml
        from hcs_plant_sim.params import load_plant_params, merge_overrides
        from hcs_plant_sim.scenario import load_scenario
        self.base = load_scenario(scenario) if isinstance(scenario, str) else scenario
        self.law_settings = settings_from_yaml(controller_params_file)
        self.plant = merge_overrides(load_plant_params(), self.base.plant_overrides, self.base.source)
        self.weights = weights or ObjectiveWeights()
        self.limits = with_controller_fault_limits(limits, controller_params_file)
        self.horizon_s = check_float(horizon_s, 'horizon_s', SOURCE, 0.0, lo_exclusive=True)
        self.compensate_at_s = check_float(compensate_at_s, 'compensate_at_s', SOURCE, 0.0)
        if self.compensate_at_s >= self.horizon_s:
            raise ConfigError(SOURCE, 'horizon_s', f'must exceed compensate_at_s ({compensate_at_s})')
        self.control_dt_s = control_dt_s
        self.seed = int(seed)
        self.delay_s = check_float(delay_s, 'model_delay_s', SOURCE, 0.0)

    def wave_height_m(self, sea: SeaState) -> float:
        """Crest-to-trough wave height (the scenario's `height_m`) for the estimate."""
        gain = abs(mru_heave_rao(sea.dominant_freq_radps, self.plant, self.base))
        if not gain > 1e-6:
            raise ValueError(f'crane RAO ~0 at {sea.dominant_freq_radps} rad/s: cannot invert the heave')
        return 2.0 * sea.amplitude / gain

    def scenario_for(self, sea: SeaState):
        if not (math.isfinite(sea.dominant_freq_radps) and sea.dominant_freq_radps > 0):
            raise ValueError(f'no dominant frequency in the sea estimate: {sea}')
        harmonic = {'type': 'harmonic', 'height_m': self.wave_height_m(sea),
                    'omega_radps': float(sea.dominant_freq_radps), 'phase_rad': 0.0,
                    'random_B_m': 0.0, 'random_band_radps': 0.3, 'random_components': 16}
        timeline = [{'t_s': 0.0, 'mode': 'ARMED'}, {'t_s': self.compensate_at_s, 'mode': 'COMPENSATING'}]
        return dataclasses.replace(self.base, name=f'{self.base.name}@tuner', sea=harmonic,
                                   duration_s=self.horizon_s, controller_timeline=timeline,
                                   seed=self.seed, source=f'{self.base.source} (tuner model)')

    def evaluator(self, sea: SeaState) -> PopulationEvaluator:
        return PopulationEvaluator(self.scenario_for(sea), self.law_settings, self.weights, self.limits,
                                   duration_s=self.horizon_s, control_dt_s=self.control_dt_s, seed=self.seed,
                                   delay_s=self.delay_s)
