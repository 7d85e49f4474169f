"""The tuner's model: the sea estimated from the plant's own MRU heave is mapped back
to the scenario's wave (RAO inversion), and the model scenario is a harmonic sea."""
import dataclasses

import numpy as np
import pytest

from hcs_ga_tuner.sea_model import ModelBuilder
from hcs_ga_tuner.sea_state import SeaState, SeaStateEstimator


@pytest.mark.parametrize('name', ['paper_case1', 'paper_case2'])
def test_wave_recovered_from_the_emulated_mru_heave(name):
    from hcs_plant_sim.plant import BatchPlant
    from hcs_plant_sim.scenario import load_scenario
    sc = load_scenario(name)
    sc = dataclasses.replace(sc, sea=dict(sc.sea, random_B_m=0.0))
    plant = BatchPlant(None, sc, n=1)
    est = SeaStateEstimator(window_s=60.0, min_window_s=20.0)
    while plant.t_s < 45.0:
        plant.step(np.zeros(1), 0.05)
        est.add(plant.t_s, float(plant.sensors()['heave_m'][0]))
    sea = est.estimate()
    assert sea.dominant_freq_radps == pytest.approx(sc.sea['omega_radps'], rel=0.01)
    mb = ModelBuilder(name)
    assert mb.wave_height_m(sea) == pytest.approx(sc.sea['height_m'], rel=0.03)
    model = mb.scenario_for(sea)
    assert model.sea['type'] == 'harmonic' and model.sea['random_B_m'] == 0.0
    assert model.duration_s == mb.horizon_s
    assert [e['mode'] for e in model.controller_timeline] == ['ARMED', 'COMPENSATING']
    assert model.payload_mass_kg == sc.payload_mass_kg and model.setpoint_mps == sc.setpoint_mps


def test_bad_model_configuration():
    from hcs_common.config import ConfigError
    with pytest.raises(ConfigError):
        ModelBuilder('no_such_scenario')
    with pytest.raises(ConfigError):
        ModelBuilder('paper_case1', horizon_s=0.5, compensate_at_s=1.0)
    mb = ModelBuilder('paper_case1')
    with pytest.raises(ValueError):
        mb.scenario_for(SeaState(float('nan'), 0.1, 0.07, 30.0, 300))
