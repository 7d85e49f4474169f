"""The improved genetic algorithm of section 4.2.2 (Sun et al.), real-coded, ROS-free.

One generation (``_breed``), from an evaluated population X with objective J:

1. Fitness f(i) from J by the transform of ``ga_base.fitness_from_objective``
   (best f = 1, median 0.5, non-finite J -> 0).
2. Copy and crossover in one step (improvement 1):
   selection probability p_s(i) = f(i) / sum f (eq. 16); copy number
   m(i) = floor(p_s(i) * n) -- so m < 1 -> 0 exactly as the paper says, and a
   fraction is never rounded up, hence sum m <= n. The m(i) copies of every
   individual go to the offspring unchanged; the remaining nr = n - sum m places
   are filled by crossover children. The best individual always has
   p_s * n = n / sum f >= 1, so it is always copied at least once.
3. Selective crossover (improvement 2): every individual carries a family index
   number rs. In the initial population each individual is its own family; a copy
   keeps its parent's index; the two children of one crossover share a new index
   (they are siblings). Parents for the nr places are drawn by roulette with the
   eq. (16) probabilities, and a pair whose two members have the same family index
   is forbidden (the partner is redrawn), so copies of one individual are never
   crossed with each other (an invalid cross: identical parents) and siblings never
   mate (inbreeding). Children by eq. (17) with alpha ~ U(0, 1) per pair; the
   pair's sum is conserved. If nr is odd the last pair contributes one child.
   If no partner of another family exists at all, the place is filled by a uniform
   random immigrant within the bounds.
4. Rank-controlled mutation (improvement 3): eq. (18) p_m = A - delta * i_s / n,
   with i_s the serial number when the population is sorted by fitness from small
   to large (i_s = 1 worst ... n best), so good individuals mutate less. Offspring
   are not yet evaluated, so a copy carries its parent's i_s and a crossover child
   the mean i_s of its two parents. p_m is applied per gene; a mutated gene moves
   by a Gaussian step of standard deviation ``mutation_scale`` * (upper - lower)
   and is clipped into its bounds.
"""
from __future__ import annotations


import numpy as np

from hcs_common.config import ConfigError

from hcs_ga_tuner.ga_base import (SELECTION_QUANTILE, GAResult, GeneticAlgorithm, Objective, arithmetic_crossover, check_float,
                      fitness_from_objective, ranks_ascending)

# defaults (config/tuner.yaml carries the tuner's own)
MUTATION_MAX = 0.5         # A of eq. (18)
MUTATION_CONTROL = 0.25    # delta of eq. (18), < 1 and <= A
MUTATION_SCALE = 0.05      # Gaussian step, fraction of each gene's range
MAX_PAIR_TRIES = 20


def selection_probabilities(fitness) -> np.ndarray:
    """Eq. (16): p_s(i) = f(i) / sum_i f(i)."""
    f = np.asarray(fitness, dtype=float)
    if np.any(f < 0) or not np.isfinite(f).all():
        raise ValueError('fitness must be finite and >= 0')
    total = f.sum()
    if total <= 0:
        return np.full(f.shape, 1.0 / f.size)
    return f / total


def copy_numbers(p_s, n: int) -> np.ndarray:
    """Copy numbers m(i) = floor(p_s(i) * n) (m < 1 -> 0); sum m <= n."""
    # the tiny epsilon keeps p_s * n = 2.0000000000000004 or 1.9999999999999998 from
    # flipping on rounding noise; it never changes a genuinely fractional value
    return np.floor(np.asarray(p_s, dtype=float) * n + 1e-9).astype(int)


def mutation_probabilities(ranks, n: int, a: float, delta: float) -> np.ndarray:
    """Eq. (18): p_m = A - delta * i_s / n, i_s the ascending-fitness serial number (1..n)."""
    return a - delta * np.asarray(ranks, dtype=float) / n


def select_pairs(p_s, family, n_pairs: int, rng: np.random.Generator,
                 max_tries: int = MAX_PAIR_TRIES):
    """Roulette-draw n_pairs parent pairs (i, j) with family[i] != family[j].

    Returns (i, j, ok): index arrays (n_pairs,) and a bool mask of pairs for which a
    partner of another family exists (where ok is False, i == j and the caller must
    fill the places otherwise).
    """
    p = np.asarray(p_s, dtype=float)
    fam = np.asarray(family)
    n = p.size
    i = rng.choice(n, size=n_pairs, p=p)
    j = rng.choice(n, size=n_pairs, p=p)
    bad = fam[i] == fam[j]
    tries = 0
    while bad.any() and tries < max_tries:
        j[bad] = rng.choice(n, size=int(bad.sum()), p=p)
        bad = fam[i] == fam[j]
        tries += 1
    ok = ~bad
    for k in np.nonzero(bad)[0]:
        # the roulette keeps hitting the same family: draw the partner among the other
        # families, by p_s where any of them has fitness, else uniformly
        other = fam != fam[i[k]]
        if not other.any():
            j[k] = i[k]
            continue
        w = np.where(other, p, 0.0)
        if w.sum() <= 0:
            w = other.astype(float)
        j[k] = rng.choice(n, p=w / w.sum())
        ok[k] = True
    return i, j, ok


class ImprovedGA(GeneticAlgorithm):
    """Section 4.2.2 improved GA. See the module docstring for the exact rules."""

    name = 'improved'

    def __init__(self, bounds, population_size: int = 50, seed=None, initial=None, names=(),
                 selection_quantile: float = SELECTION_QUANTILE,
                 mutation_max: float = MUTATION_MAX, mutation_control: float = MUTATION_CONTROL,
                 mutation_scale: float = MUTATION_SCALE):
        src = type(self).__name__
        self.a = check_float(mutation_max, 'mutation_max', src, 0.0, 1.0)
        self.delta = check_float(mutation_control, 'mutation_control', src, 0.0, 1.0, hi_exclusive=True)
        if self.delta > self.a:
            raise ConfigError(src, 'mutation_control',
                              f'must be <= mutation_max ({self.a}) so that p_m = A - delta*i_s/n >= 0, '
                              f'got {self.delta}')
        self.sigma = check_float(mutation_scale, 'mutation_scale', src, 0.0, None, lo_exclusive=True)
        super().__init__(bounds, population_size, seed, initial, names, selection_quantile)

    def _init_state(self) -> None:
        self.family = np.arange(self.n)
        self._next_family = self.n
        self.last: dict = {}

    def _breed(self, population: np.ndarray, values: np.ndarray) -> np.ndarray:
        n, rng = self.n, self.rng
        f = fitness_from_objective(values, self.q)
        p_s = selection_probabilities(f)                       # eq. (16)
        m = copy_numbers(p_s, n)
        nr = int(n - m.sum())
        ranks = ranks_ascending(f)                             # i_s of eq. (18)

        copies = np.repeat(np.arange(n), m)
        new_x = [population[copies]]
        new_fam = [self.family[copies]]
        new_rank = [ranks[copies]]

        n_pairs = (nr + 1) // 2
        pairs = (np.empty(0, int), np.empty(0, int))
        alpha = np.empty(0)
        if n_pairs:
            i, j, ok = select_pairs(p_s, self.family, n_pairs, rng)
            alpha = 1.0 - rng.random(n_pairs)                  # in (0, 1]
            ci, cj = arithmetic_crossover(population[i], population[j], alpha)   # eq. (17)
            lone = ~ok
            if lone.any():                                     # no partner anywhere: immigrants
                ci[lone] = self.bounds.uniform(rng, int(lone.sum()))
                cj[lone] = self.bounds.uniform(rng, int(lone.sum()))
            kids = np.empty((2 * n_pairs, self.dim))
            kids[0::2], kids[1::2] = ci, cj
            fams = np.repeat(self._next_family + np.arange(n_pairs), 2)
            self._next_family += n_pairs
            kid_rank = np.repeat(np.where(ok, 0.5 * (ranks[i] + ranks[j]), 1.0), 2)
            new_x.append(kids[:nr])
            new_fam.append(fams[:nr])
            new_rank.append(kid_rank[:nr])
            pairs = (i, j)

        x = np.concatenate(new_x)
        self.family = np.concatenate(new_fam)
        rank = np.concatenate(new_rank)
        p_m = mutation_probabilities(rank, n, self.a, self.delta)   # eq. (18)
        mutate = rng.random(x.shape) < p_m[:, None]
        step = rng.standard_normal(x.shape) * (self.sigma * self.bounds.span)
        x = np.where(mutate, x + step, x)
        self.last = {'fitness': f, 'p_s': p_s, 'm': m, 'nr': nr, 'pairs': pairs, 'alpha': alpha,
                     'p_m': p_m, 'mutated': mutate, 'family': self.family.copy()}
        return x


def run(objective: Objective, bounds, population_size: int = 50, max_generations: int = 100,
        seed=None, target: float | None = None, tol: float = 0.0, callback=None, initial=None,
        **params) -> GAResult:
    """One call: build an ImprovedGA and run it (see GeneticAlgorithm.run)."""
    ga = ImprovedGA(bounds, population_size, seed, initial=initial, **params)
    return ga.run(objective, max_generations, target, tol, callback)


__all__ = ['ImprovedGA', 'run', 'selection_probabilities', 'copy_numbers', 'mutation_probabilities',
           'select_pairs', 'arithmetic_crossover', 'MUTATION_MAX', 'MUTATION_CONTROL', 'MUTATION_SCALE']
