"""Bad plant / scenario YAML: ConfigError naming file and key, before anything starts."""
import re

import pytest
import yaml

from hcs_common.config import ConfigError
from hcs_common.paths import config_dir, scenario_names
from hcs_plant_sim.params import load_plant_params
from hcs_plant_sim.plant import BatchPlant
from hcs_plant_sim.scenario import load_scenario


def _assert_rejected(tmp_path, shipped, mutate, load, key):
    """The shipped YAML `shipped` (under config/), changed by `mutate`, is refused by
    `load` with a ConfigError naming the key and the file."""
    d = yaml.safe_load((config_dir() / shipped).read_text())
    mutate(d)
    p = tmp_path / (config_dir() / shipped).name
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError) as ei:
        load(p)
    assert key in str(ei.value) and str(p) in str(ei.value)


@pytest.mark.parametrize('mutate, key', [
    (lambda d: d['payload'].pop('mass_kg'), 'payload.mass_kg'),                    # missing
    (lambda d: d['payload'].update(mass_t=d['payload'].pop('mass_kg')), 'payload.mass_t'),  # unit
    (lambda d: d['rope'].update(axial_stiffness_n='stiff'), 'rope.axial_stiffness_n'),     # type
    (lambda d: d['payload'].update(mass_kg=-30000.0), 'payload.mass_kg'),          # negative
    (lambda d: d['valve'].update(damping_ratio=float('nan')), 'valve.damping_ratio'),  # NaN
    (lambda d: d['crane_vessel'].update(crane_tip_m=[1.0, 2.0]), 'crane_vessel.crane_tip_m'),
])
def test_bad_plant_yaml(tmp_path, mutate, key):
    _assert_rejected(tmp_path, 'plant.yaml', mutate, load_plant_params, key)


@pytest.mark.parametrize('mutate, key', [
    (lambda d: d.pop('duration_s'), 'duration_s'),
    (lambda d: d.update(payload_mass_t=d.pop('payload_mass_kg')), 'payload_mass_t'),
    (lambda d: d.update(payload_mass_kg=-1.0), 'payload_mass_kg'),
    (lambda d: d['sea'].update(height_m=float('nan')), 'sea.height_m'),
    (lambda d: d['sea'].update(omega_hz=1.0), 'sea.omega_hz'),
    (lambda d: d.update(setpoint_mps='fast'), 'setpoint_mps'),
    (lambda d: d['controller_timeline'].append({'t_s': 1.0, 'mode': 'IDLE'}), 'controller_timeline[2].t_s'),
    (lambda d: d['controller_timeline'][1].update(mode='RUN'), 'controller_timeline[1].mode'),
    (lambda d: d.update(plant_overrides={'payload': {'mass_lb': 3.0}}), 'plant_overrides.payload.mass_lb'),
    (lambda d: d.update(plant_overrides={'winch': {'drum_radius_m': -0.5}}), 'plant_overrides.winch.drum_radius_m'),
])
def test_bad_scenario_yaml(tmp_path, mutate, key):
    _assert_rejected(tmp_path, 'scenarios/paper_case1.yaml', mutate, load_scenario, key)


def test_unknown_scenario_name_lists_valid_names():
    with pytest.raises(ConfigError) as ei:
        load_scenario('no_such_sea')
    assert 'paper_case1' in str(ei.value)


def test_every_shipped_scenario_loads_and_builds():
    names = scenario_names()
    for required in ('paper_case1', 'paper_case2', 'level3_resonance', 'level5_lowering',
                     'bench_0125hz', 'bench_05hz'):
        assert required in names
    assert sum(load_scenario(n).sea['type'] == 'jonswap' for n in names) >= 2
    for n in names:
        sc = load_scenario(n)
        pl = BatchPlant(None, sc, n=1)
        pl.set_brake(False)
        pl.step(0.0, 0.1)
        assert pl.finite().all(), n


def test_every_plant_parameter_has_a_source():
    text = (config_dir() / 'plant.yaml').read_text()
    for line in text.splitlines():
        if re.match(r'^\s*[a-z0-9_]+:\s*\S', line) and not line.strip().startswith('#'):
            assert '# source:' in line, line
