"""Convergence on the six-hump camel back (paper section 5), seeded and statistical.

The paper: the improved GA reaches the minimum in no more than 10 generations,
the traditional GA in about 30. Success = best within 1e-3 of -1.0316.
"""
import numpy as np
import pytest

from hcs_ga_tuner import camel, improved_ga, traditional_ga

SEEDS = range(60)
POP = 50


def generations(module, max_generations=100):
    out = []
    for s in SEEDS:
        r = module.run(camel.six_hump_camel, camel.BOUNDS, population_size=POP,
                       max_generations=max_generations, seed=s, target=camel.MINIMUM,
                       tol=camel.SUCCESS_TOL)
        out.append(r.generations if r.reached_target else np.inf)
    return np.array(out, dtype=float)


def test_camel_function_values():
    for m in camel.MINIMISERS:
        assert float(camel.six_hump_camel(np.array(m))) == pytest.approx(camel.MINIMUM, abs=1e-9)
    assert camel.six_hump_camel(np.zeros((3, 2))).tolist() == [0.0, 0.0, 0.0]


def test_improved_ga_reaches_the_minimum_within_10_generations():
    g = generations(improved_ga)
    assert np.isfinite(g).all()                       # every seed succeeds within 100
    assert np.median(g) <= 10
    assert np.mean(g <= 10) >= 0.8


def test_improved_ga_beats_the_traditional_ga():
    gi = generations(improved_ga)
    gt = generations(traditional_ga)
    cap = 101.0
    assert np.mean(np.minimum(gi, cap)) < 0.5 * np.mean(np.minimum(gt, cap))
    assert np.mean(gi <= 10) > np.mean(gt <= 10)
