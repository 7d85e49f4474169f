"""Sea-state estimator on synthetic signals."""
import math

import numpy as np
import pytest

from hcs_common.config import ConfigError
from hcs_ga_tuner.sea_state import SeaStateEstimator


def feed(est, t, x):
    est.add_many(t, x)
    return est.estimate()


@pytest.mark.parametrize('omega, amp', [(1.4, 0.5), (0.7, 0.8), (0.785, 0.25), (3.14, 0.1)])
def test_harmonic_frequency_and_amplitude(omega, amp):
    t = np.arange(0, 90, 0.02)
    s = feed(SeaStateEstimator(window_s=60.0), t, 3.0 + amp * np.sin(omega * t + 0.3))
    assert s.dominant_freq_radps == pytest.approx(omega, rel=0.01)
    assert s.amplitude == pytest.approx(amp, rel=0.03)


def test_noise_jitter_drift_and_a_weaker_second_component():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.005, 0.035, 5000))          # jittered sampling ~50 Hz
    x = 0.6 * np.sin(1.1 * t) + 0.15 * np.sin(2.7 * t) + 0.02 * t + rng.normal(0, 0.05, t.size)
    s = feed(SeaStateEstimator(window_s=60.0), t, x)
    assert s.dominant_freq_radps == pytest.approx(1.1, rel=0.02)
    assert s.amplitude == pytest.approx(math.sqrt(0.6 ** 2 + 0.15 ** 2 + 2 * 0.05 ** 2), rel=0.05)


def test_sliding_window_follows_a_change_of_sea():
    est = SeaStateEstimator(window_s=40.0, min_window_s=20.0)
    t1 = np.arange(0, 60, 0.05)
    s1 = feed(est, t1, 0.5 * np.sin(1.4 * t1))
    assert s1.dominant_freq_radps == pytest.approx(1.4, rel=0.02)
    t2 = np.arange(60, 120, 0.05)
    s2 = feed(est, t2, 0.8 * np.sin(0.7 * t2))
    assert s2.dominant_freq_radps == pytest.approx(0.7, rel=0.02)
    assert s2.amplitude == pytest.approx(0.8, rel=0.05)
    assert est.span_s <= 40.0


def test_not_enough_data_and_bad_samples():
    est = SeaStateEstimator(window_s=60.0, min_window_s=20.0)
    t = np.arange(0, 10, 0.1)
    assert feed(est, t, np.sin(t)) is None
    assert not est.add(5.0, 1.0)          # time going backwards
    assert not est.add(11.0, math.nan)
    assert est.rejected == 2
    assert est.add(100.0, 0.0)


@pytest.mark.parametrize('kw, key', [({'window_s': 0.0}, 'window_s'),
                                     ({'window_s': 10.0, 'min_window_s': 20.0}, 'min_window_s'),
                                     ({'min_freq_radps': 2.0, 'max_freq_radps': 1.0}, 'max_freq_radps'),
                                     ({'resample_hz': 1.0, 'max_freq_radps': 6.0}, 'resample_hz')])
def test_bad_configuration(kw, key):
    with pytest.raises(ConfigError) as err:
        SeaStateEstimator(**kw)
    assert err.value.key == key
