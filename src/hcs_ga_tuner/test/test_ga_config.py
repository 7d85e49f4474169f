"""Bad GA configuration -> a clear ConfigError at construction."""
import math

import numpy as np
import pytest

from hcs_common.config import ConfigError
from hcs_ga_tuner.improved_ga import ImprovedGA
from hcs_ga_tuner.traditional_ga import TraditionalGA

GOOD = ((0.0, 1.0), (0.0, 1.0))


@pytest.mark.parametrize('cls', [ImprovedGA, TraditionalGA])
@pytest.mark.parametrize('bounds, key, words', [
    (((1.0, 0.0), (0.0, 1.0)), 'bounds.x0', 'inverted'),
    (((0.0, 1.0), (0.5, 0.5)), 'bounds.x1', 'inverted'),
    (((math.nan, 1.0), (0.0, 1.0)), 'bounds.x0', 'finite'),
    (((0.0, math.inf),), 'bounds.x0', 'finite'),
    ((), 'bounds', 'non-empty'),
    ({'kp': (5.0, 1.0), 'ki': (0.0, 1.0)}, 'bounds.kp', 'inverted'),
])
def test_bad_bounds(cls, bounds, key, words):
    with pytest.raises(ConfigError) as err:
        cls(bounds, 10, seed=0)
    assert err.value.key == key and words in str(err.value)


@pytest.mark.parametrize('cls', [ImprovedGA, TraditionalGA])
@pytest.mark.parametrize('size', [0, 1, -3, 2.5, None])
def test_bad_population_size(cls, size):
    with pytest.raises(ConfigError) as err:
        cls(GOOD, size, seed=0)
    assert err.value.key == 'population_size'


@pytest.mark.parametrize('kw, key', [
    ({'mutation_max': 0.2, 'mutation_control': 0.3}, 'mutation_control'),
    ({'mutation_max': 1.0, 'mutation_control': 1.0}, 'mutation_control'),
    ({'mutation_max': 1.5}, 'mutation_max'),
    ({'mutation_max': -0.1}, 'mutation_max'),
    ({'mutation_scale': 0.0}, 'mutation_scale'),
    ({'mutation_scale': math.nan}, 'mutation_scale'),
    ({'selection_quantile': 0.0}, 'selection_quantile'),
])
def test_bad_improved_parameters(kw, key):
    with pytest.raises(ConfigError) as err:
        ImprovedGA(GOOD, 10, seed=0, **kw)
    assert err.value.key == key


@pytest.mark.parametrize('kw, key', [({'crossover_rate': 1.2}, 'crossover_rate'),
                                     ({'mutation_rate': -0.01}, 'mutation_rate')])
def test_bad_traditional_parameters(kw, key):
    with pytest.raises(ConfigError) as err:
        TraditionalGA(GOOD, 10, seed=0, **kw)
    assert err.value.key == key


def test_tell_with_wrong_count_is_rejected_and_non_finite_values_are_survivable():
    ga = ImprovedGA(GOOD, 10, seed=0)
    ga.ask()
    with pytest.raises(ValueError):
        ga.tell(np.zeros(9))
    stats = ga.tell(np.full(10, np.nan))          # every simulation failed
    assert stats.n_non_finite == 10 and math.isinf(ga.best_value)
    x = ga.ask()
    assert x.shape == (10, 2) and np.isfinite(x).all()


def test_tuner_configuration_errors_name_the_key():
    from hcs_ga_tuner.online import ALGORITHMS, TunerConfig
    bounds = {'kp': (0.0, 1.0), 'ki': (0.0, 1.0), 'kd': (0.0, 1.0)}
    with pytest.raises(ConfigError) as err:
        TunerConfig(bounds=bounds, algorithm='simulated_annealing')
    assert err.value.key == 'algorithm' and str(list(ALGORITHMS)) in str(err.value)
    with pytest.raises(ConfigError) as err:
        TunerConfig(bounds=bounds, improvement_margin=1.0)
    assert err.value.key == 'improvement_margin' and 'must be < 1.0' in str(err.value)
    with pytest.raises(ConfigError) as err:
        TunerConfig(bounds=bounds, population_size=np.float64(3.5))
    assert err.value.key == 'population_size'
