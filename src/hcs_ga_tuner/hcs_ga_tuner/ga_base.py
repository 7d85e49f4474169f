"""What both genetic algorithms share: bounds, fitness transform, ask/tell loop.

ROS-free. A chromosome is a real-coded vector (for the PID tuner: kp, ki, kd;
section 4.2.1 "real-coded multi-parameter"), each gene within configured bounds.
The objective is minimised and is evaluated for a whole population at once:
``objective(X: (P, d) array) -> (P,) array``.

Fitness transform (minimisation -> proportional selection, eq. 16)
------------------------------------------------------------------
Eq. (16) needs a positive fitness f(i) that grows as the objective J(i) falls.
We use the shift- and scale-free inverse

    f(i) = 1 / (1 + (J(i) - J_best) / s),   s = Q_q(J) - J_best

with Q_q the q-quantile of the population's objective values (``selection_quantile``,
default q = 0.25; s falls back to max(J) - J_best, and f = 1 for all when every J is
equal), so the best individual has f = 1, the individual at the q-quantile f = 0.5,
and f -> 0 for much worse ones. q sets the selection pressure (q = 0.5: the median
gets 0.5; smaller q: stronger). It does not depend on the sign or unit of J (the camel function's
minimum is negative, the PID objective is >= 0). A non-finite J (an unstable or
failed simulation) gets f = 0: it is never copied and never chosen as a parent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from hcs_common.config import ConfigError, Field, check_value

Objective = Callable[[np.ndarray], np.ndarray]


SELECTION_QUANTILE = 0.25


def fitness_from_objective(values, quantile: float = SELECTION_QUANTILE) -> np.ndarray:
    """The fitness transform documented above: (P,) objective -> (P,) fitness in [0, 1]."""
    j = np.asarray(values, dtype=float)
    f = np.zeros(j.shape)
    ok = np.isfinite(j)
    if not ok.any():
        return np.ones(j.shape)  # nothing to prefer: uniform selection
    jo = j[ok]
    best = jo.min()
    scale = float(np.quantile(jo, quantile) - best)
    if not scale > 0.0:
        scale = float(jo.max() - best)
    if not scale > 0.0:
        f[ok] = 1.0
        return f
    f[ok] = 1.0 / (1.0 + (jo - best) / scale)
    return f


def ranks_ascending(fitness) -> np.ndarray:
    """Serial number i_s of eq. (18): 1 for the smallest fitness ... n for the largest.

    Ties are broken by position (stable sort), so the result is a permutation of 1..n.
    """
    f = np.asarray(fitness, dtype=float)
    order = np.argsort(f, kind='stable')
    r = np.empty(f.shape, dtype=float)
    r[order] = np.arange(1, f.size + 1)
    return r


def arithmetic_crossover(xi, xj, alpha):
    """Eq. (17): X_i' = a X_i + (1-a) X_j, X_j' = (1-a) X_i + a X_j (rows; alpha (K,) or (K,1)).

    Each pair's sum is conserved: X_i' + X_j' = X_i + X_j.
    """
    a = np.asarray(alpha, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    return a * xi + (1.0 - a) * xj, (1.0 - a) * xi + a * xj


@dataclass(frozen=True)
class Bounds:
    """Per-gene [lower, upper] (finite, lower < upper)."""

    lower: np.ndarray
    upper: np.ndarray
    names: tuple = ()

    @classmethod
    def make(cls, bounds, names: Sequence[str] = (), source: str = 'GA') -> 'Bounds':
        """From a Bounds, a (d, 2) sequence of (lo, hi), or a mapping name -> (lo, hi)."""
        if isinstance(bounds, Bounds):
            return bounds
        if isinstance(bounds, dict):
            names = tuple(bounds)
            bounds = [bounds[k] for k in names]
        try:
            b = np.asarray(bounds, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(source, 'bounds', f'expected a list of (lower, upper) pairs, got {bounds!r}') from None
        if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] == 0:
            raise ConfigError(source, 'bounds',
                              f'expected a non-empty list of (lower, upper) pairs, got shape {b.shape}')
        names = tuple(names) if names else tuple(f'x{k}' for k in range(b.shape[0]))
        if len(names) != b.shape[0]:
            raise ConfigError(source, 'bounds', f'{len(names)} names for {b.shape[0]} genes')
        for k, (lo, hi) in enumerate(b):
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise ConfigError(source, f'bounds.{names[k]}', f'must be finite, got ({lo}, {hi})')
            if not lo < hi:
                raise ConfigError(source, f'bounds.{names[k]}',
                                  f'lower must be < upper (inverted or empty range), got ({lo}, {hi})')
        return cls(b[:, 0].copy(), b[:, 1].copy(), names)

    @property
    def dim(self) -> int:
        return int(self.lower.size)

    @property
    def span(self) -> np.ndarray:
        return self.upper - self.lower

    def clip(self, x: np.ndarray) -> np.ndarray:
        return np.clip(x, self.lower, self.upper)

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return self.lower + rng.random((n, self.dim)) * self.span


@dataclass
class GenerationStats:
    """Figures of one evaluated population (what the tuner reports each generation)."""

    generation: int          # 0 = the initial population
    evaluations: int         # cumulative objective evaluations
    best_value: float        # best J in this population
    mean_value: float        # over the finite values
    std_value: float
    worst_value: float       # over the finite values (inf if none is finite)
    best_x: np.ndarray       # best individual of this population
    best_so_far_value: float
    best_so_far_x: np.ndarray
    n_non_finite: int


@dataclass
class GAResult:
    best_x: np.ndarray
    best_value: float
    generations: int         # evolution steps after the initial population
    evaluations: int
    reached_target: bool
    history: list = field(default_factory=list)  # GenerationStats per evaluated population


def check_int(value, key: str, source: str, minimum: int) -> int:
    """An integer >= minimum: hcs_common.config.check_value with an int Field."""
    return check_value(value, Field(int, min=minimum), source, key)


def check_float(value, key: str, source: str, lo: float | None = None, hi: float | None = None,
                lo_exclusive: bool = False, hi_exclusive: bool = False) -> float:
    """A finite number in [lo, hi] (or the open ends): config.check_value with a float Field."""
    return check_value(value, Field(float, min=lo, max=hi, min_exclusive=lo_exclusive,
                                    max_exclusive=hi_exclusive), source, key)


class GeneticAlgorithm:
    """ask()/tell() driver shared by ImprovedGA and TraditionalGA.

    ``ask()`` returns the (P, d) population to evaluate (the same array until
    ``tell()``); ``tell(values)`` takes the (P,) objective values, records the
    statistics and breeds the next population. ``run()`` loops until a generation
    budget or a target value is reached.
    """

    name = 'ga'

    def __init__(self, bounds, population_size: int = 50, seed=None, initial=None,
                 names: Sequence[str] = (), selection_quantile: float = SELECTION_QUANTILE):
        src = type(self).__name__
        self.q = check_float(selection_quantile, 'selection_quantile', src, 0.0, 1.0, lo_exclusive=True)
        self.bounds = Bounds.make(bounds, names, source=src)
        self.n = check_int(population_size, 'population_size', src, 2)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        pop = self.bounds.uniform(self.rng, self.n)
        if initial is not None:
            init = np.atleast_2d(np.asarray(initial, dtype=float))
            if init.shape[1] != self.bounds.dim or init.shape[0] > self.n or not np.isfinite(init).all():
                raise ConfigError(src, 'initial', f'expected up to {self.n} finite rows of {self.bounds.dim} genes, '
                                  f'got shape {init.shape}')
            pop[:init.shape[0]] = self.bounds.clip(init)
        self._population = pop
        self.generation = 0
        self.evaluations = 0
        self.best_x = pop[0].copy()
        self.best_value = math.inf
        self.history: list[GenerationStats] = []
        self._init_state()

    # subclass hooks
    def _init_state(self) -> None:
        pass

    def _breed(self, population: np.ndarray, values: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    # public API
    @property
    def dim(self) -> int:
        return self.bounds.dim

    def ask(self) -> np.ndarray:
        return self._population.copy()

    def tell(self, values) -> GenerationStats:
        v = np.asarray(values, dtype=float).reshape(-1)
        if v.shape != (self.n,):
            raise ValueError(f'{type(self).__name__}.tell: expected {self.n} objective values, got {v.size}')
        pop = self._population
        ok = np.isfinite(v)
        self.evaluations += self.n
        if ok.any():
            k = int(np.argmin(np.where(ok, v, np.inf)))
            if v[k] < self.best_value:
                self.best_value = float(v[k])
                self.best_x = pop[k].copy()
            vo = v[ok]
            stats = GenerationStats(self.generation, self.evaluations, float(v[k]), float(vo.mean()),
                                    float(vo.std()), float(vo.max()), pop[k].copy(), self.best_value,
                                    self.best_x.copy(), int((~ok).sum()))
        else:
            stats = GenerationStats(self.generation, self.evaluations, math.inf, math.inf, math.nan,
                                    math.inf, pop[0].copy(), self.best_value, self.best_x.copy(), self.n)
        self.history.append(stats)
        self._population = self.bounds.clip(self._breed(pop, v))
        self.generation += 1
        return stats

    def run(self, objective: Objective, max_generations: int = 100, target: float | None = None,
            tol: float = 0.0, callback: Callable[[GenerationStats], bool | None] | None = None) -> GAResult:
        """Evaluate the initial population plus up to max_generations evolution steps.

        Stops as soon as the best value is <= target + tol (when target is given) or
        the callback returns True. ``generations`` in the result counts evolution
        steps after the initial population (0 = the initial population already hit).
        """
        check_int(max_generations, 'max_generations', type(self).__name__, 0)
        reached = False
        while True:
            stats = self.tell(objective(self.ask()))
            if callback is not None and callback(stats):
                break
            if target is not None and self.best_value <= target + tol:
                reached = True
                break
            if stats.generation >= max_generations:
                break
        return GAResult(self.best_x.copy(), self.best_value, stats.generation, self.evaluations,
                        reached, list(self.history))
