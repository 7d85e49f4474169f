import numpy as np
import pytest

from hcs_common import metrics


def test_compensation_ratio_perfect_and_none():
    t = np.linspace(0, 60, 6001)
    tip = 0.4 * np.sin(1.4 * t)
    deck = 0.2 * np.sin(1.4 * t + 1.0)
    sp = np.full_like(t, -0.3)
    assert metrics.compensation_ratio(sp, sp, tip, deck) == pytest.approx(1.0)
    # no compensation: the payload follows the tip at the set speed
    rel = sp + (tip - deck)
    assert metrics.compensation_ratio(rel, sp, tip, deck) == pytest.approx(0.0, abs=1e-12)
    # half the disturbance left
    assert metrics.compensation_ratio(sp + 0.5 * (tip - deck), sp, tip, deck) == pytest.approx(0.5)


def test_batch_axis():
    x = np.array([[1.0, -1.0, 1.0, -1.0], [2.0, 2.0, 2.0, 2.0]])
    np.testing.assert_allclose(metrics.rms(x), [1.0, 2.0])


def test_overshoot_both_directions():
    y = np.array([0.0, -0.2, -0.306, -0.3, -0.3])
    assert metrics.overshoot_fraction(y, 0.0, -0.3) == pytest.approx(0.02)
    assert metrics.overshoot_fraction(-y, 0.0, 0.3) == pytest.approx(0.02)
    assert metrics.overshoot_fraction(np.array([0.0, -0.1, -0.29]), 0.0, -0.3) == 0.0


def test_settling_and_steady_state():
    t = np.linspace(0, 10, 1001)
    y = -0.3 * (1 - np.exp(-t / 0.5))
    ts = metrics.settling_time_s(t, y, -0.3, band=0.02)
    assert ts == pytest.approx(-0.5 * np.log(0.02), abs=0.02)
    assert metrics.steady_state_error(y, -0.3) < 1e-3


def test_compensating_window_restarts_after_hold():
    t = np.arange(0, 40, 1.0)
    comp = (t >= 5) & ~((t >= 20) & (t < 22))
    mask = metrics.compensating_window(t, comp, settling_time_s=10)
    assert mask[15] and not mask[14]
    assert not mask[25] and mask[32]
