"""The paper's baseline: a traditional (simple) real-coded GA, ROS-free.

Same interface as ``improved_ga`` (ask/tell/run). One generation:
roulette-wheel selection of n parents with the eq. (16) probabilities (same
fitness transform as the improved GA); consecutive parents paired and crossed with
a fixed probability ``crossover_rate`` by the same arithmetic operator, eq. (17),
without any family rule; uniform mutation: each gene, with the fixed probability
``mutation_rate``, is replaced by a uniform draw within its bounds. No elitism
(the best value ever seen is still tracked and returned).
"""
from __future__ import annotations

import numpy as np

from hcs_ga_tuner.ga_base import (SELECTION_QUANTILE, GAResult, GeneticAlgorithm, Objective, arithmetic_crossover, check_float,
                      fitness_from_objective)
from hcs_ga_tuner.improved_ga import selection_probabilities

CROSSOVER_RATE = 0.8
MUTATION_RATE = 0.05


class TraditionalGA(GeneticAlgorithm):
    name = 'traditional'

    def __init__(self, bounds, population_size: int = 50, seed=None, initial=None, names=(),
                 selection_quantile: float = SELECTION_QUANTILE,
                 crossover_rate: float = CROSSOVER_RATE, mutation_rate: float = MUTATION_RATE):
        src = type(self).__name__
        self.pc = check_float(crossover_rate, 'crossover_rate', src, 0.0, 1.0)
        self.pm = check_float(mutation_rate, 'mutation_rate', src, 0.0, 1.0)
        super().__init__(bounds, population_size, seed, initial, names, selection_quantile)

    def _breed(self, population: np.ndarray, values: np.ndarray) -> np.ndarray:
        n, rng = self.n, self.rng
        p_s = selection_probabilities(fitness_from_objective(values, self.q))
        parents = population[rng.choice(n, size=n, p=p_s)]            # roulette
        k = n // 2
        xi, xj = parents[0:2 * k:2], parents[1:2 * k:2]
        alpha = 1.0 - rng.random(k)
        ci, cj = arithmetic_crossover(xi, xj, alpha)                   # eq. (17)
        cross = rng.random(k) < self.pc
        x = parents.copy()
        x[0:2 * k:2] = np.where(cross[:, None], ci, xi)
        x[1:2 * k:2] = np.where(cross[:, None], cj, xj)
        mutate = rng.random(x.shape) < self.pm
        return np.where(mutate, self.bounds.uniform(rng, n), x)


def run(objective: Objective, bounds, population_size: int = 50, max_generations: int = 100,
        seed=None, target: float | None = None, tol: float = 0.0, callback=None, initial=None,
        **params) -> GAResult:
    ga = TraditionalGA(bounds, population_size, seed, initial=initial, **params)
    return ga.run(objective, max_generations, target, tol, callback)


__all__ = ['TraditionalGA', 'run', 'CROSSOVER_RATE', 'MUTATION_RATE']
