"""Each operator of the improved GA against its equation (Sun et al. 4.2.2)."""
import numpy as np
import pytest

from hcs_ga_tuner import improved_ga as ig
from hcs_ga_tuner import traditional_ga as tg
from hcs_ga_tuner.ga_base import arithmetic_crossover, fitness_from_objective, ranks_ascending

BOUNDS = ((0.0, 10.0), (0.0, 5.0), (-1.0, 1.0))


def test_eq16_selection_probabilities_and_copy_numbers():
    f = np.array([1.0, 0.5, 0.25, 0.25])
    p = ig.selection_probabilities(f)
    np.testing.assert_allclose(p, f / f.sum())            # eq. (16)
    assert p.sum() == pytest.approx(1.0)
    m = ig.copy_numbers(p, 4)                              # p*n = 2, 1, .5, .5
    assert m.tolist() == [2, 1, 0, 0]                      # m < 1 -> 0
    assert 4 - m.sum() == 1                                # nr
    # fractional copy numbers are never rounded up; sum m <= n always
    rng = np.random.default_rng(1)
    for _ in range(200):
        f = rng.random(rng.integers(2, 60))
        p = ig.selection_probabilities(f)
        m = ig.copy_numbers(p, f.size)
        assert (m == np.floor(p * f.size + 1e-9)).all() and m.sum() <= f.size


def test_fitness_transform_is_monotone_shift_scale_free_and_zero_for_non_finite():
    j = np.array([3.0, -1.0, 0.0, 7.0, np.nan, np.inf, 2.0, 1.0, 5.0, 4.0, 6.0, 8.0])
    f = fitness_from_objective(j, 0.5)
    assert f[1] == 1.0 and f[4] == 0.0 and f[5] == 0.0
    finite = np.isfinite(j)
    order = np.argsort(j[finite])
    assert (np.diff(f[finite][order]) < 0).all()           # lower J -> higher f
    np.testing.assert_allclose(fitness_from_objective(10 * j + 3, 0.5), f)
    # the q-quantile individual gets f = 0.5
    jj = np.arange(11.0)
    assert fitness_from_objective(jj, 0.5)[5] == pytest.approx(0.5)


def test_breeding_copies_m_individuals_and_fills_nr_by_crossover_of_other_families():
    ga = ig.ImprovedGA(BOUNDS, population_size=30, seed=3, mutation_max=0.0, mutation_control=0.0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = ga.ask()
        fam_before = ga.family.copy()
        ga.tell(rng.random(30) * 10)
        last, y = ga.last, ga.ask()
        m, nr = last['m'], last['nr']
        assert m.sum() + nr == 30
        copies = np.repeat(np.arange(30), m)
        np.testing.assert_array_equal(y[:m.sum()], x[copies])           # m(i) unchanged copies
        np.testing.assert_array_equal(ga.family[:m.sum()], fam_before[copies])
        i, j = last['pairs']
        assert len(i) == (nr + 1) // 2
        assert (fam_before[i] != fam_before[j]).all()                    # family rule
        kids = y[m.sum():]
        a = last['alpha'][:, None]
        ci, cj = a * x[i] + (1 - a) * x[j], (1 - a) * x[i] + a * x[j]    # eq. (17)
        expect = np.empty((2 * len(i), 3))
        expect[0::2], expect[1::2] = ci, cj
        np.testing.assert_allclose(kids, expect[:nr])
        kid_fam = ga.family[m.sum():]
        assert not set(kid_fam) & set(fam_before)                        # new family numbers
        assert (kid_fam[0:nr - 1:2] == kid_fam[1:nr:2]).all()            # siblings share one


def test_best_individual_is_always_copied():
    ga = ig.ImprovedGA(BOUNDS, population_size=20, seed=5, mutation_max=0.0, mutation_control=0.0)
    rng = np.random.default_rng(2)
    for _ in range(30):
        x = ga.ask()
        v = rng.normal(size=20)
        ga.tell(v)
        assert ga.last['m'][np.argmin(v)] >= 1
        assert any((row == x[np.argmin(v)]).all() for row in ga.ask())


def test_family_rule_partner_comes_from_another_family_or_none():
    rng = np.random.default_rng(0)
    fam = np.array([7, 7, 7, 7, 9])
    p = np.array([0.3, 0.3, 0.2, 0.199, 0.001])
    i, j, ok = ig.select_pairs(p, fam, 200, rng)
    assert ok.all() and (fam[i] != fam[j]).all()
    assert ((i == 4) | (j == 4)).all()                    # the only other family is in every pair
    i, j, ok = ig.select_pairs(p, np.zeros(5, int), 10, rng)
    assert not ok.any()                                   # one family only: no legal pair


def test_eq17_arithmetic_crossover_conserves_the_pair_sum_and_stays_on_the_segment():
    rng = np.random.default_rng(4)
    xi, xj = rng.normal(size=(100, 3)), rng.normal(size=(100, 3))
    alpha = rng.random(100)
    ci, cj = arithmetic_crossover(xi, xj, alpha)
    np.testing.assert_allclose(ci + cj, xi + xj, atol=1e-12)
    np.testing.assert_allclose(ci, alpha[:, None] * xi + (1 - alpha[:, None]) * xj)
    lo, hi = np.minimum(xi, xj), np.maximum(xi, xj)
    assert ((ci >= lo - 1e-12) & (ci <= hi + 1e-12)).all()


def test_eq18_mutation_probability_by_rank():
    n, a, d = 40, 0.5, 0.25
    f = np.random.default_rng(0).random(n)
    r = ranks_ascending(f)
    assert sorted(r) == list(range(1, n + 1))
    assert r[np.argmin(f)] == 1 and r[np.argmax(f)] == n    # small -> large fitness
    pm = ig.mutation_probabilities(r, n, a, d)
    np.testing.assert_allclose(pm, a - d * r / n)          # eq. (18)
    assert pm[np.argmax(f)] == pytest.approx(a - d)        # the best mutates least
    assert pm[np.argmin(f)] == pytest.approx(a - d / n)


def test_mutation_frequency_follows_eq18_for_copies_and_children():
    ga = ig.ImprovedGA(BOUNDS, population_size=40, seed=11, mutation_max=0.6, mutation_control=0.5)
    rng = np.random.default_rng(1)
    pm_all, mut_all = [], []
    for _ in range(300):
        x = ga.ask()
        v = rng.random(40)
        ga.tell(v)
        last = ga.last
        ranks = ranks_ascending(fitness_from_objective(v, ga.q))
        ms = last['m'].sum()
        np.testing.assert_allclose(last['p_m'][:ms], 0.6 - 0.5 * np.repeat(ranks, last['m']) / 40)
        i, j = last['pairs']
        kid_rank = np.repeat(0.5 * (ranks[i] + ranks[j]), 2)[:last['nr']]
        np.testing.assert_allclose(last['p_m'][ms:], 0.6 - 0.5 * kid_rank / 40)
        pm_all.append(last['p_m'])
        mut_all.append(last['mutated'].mean(axis=1))
        del x
    pm, mut = np.concatenate(pm_all), np.concatenate(mut_all)
    edges = np.quantile(pm, [0.0, 1 / 3, 2 / 3, 1.0])
    assert edges[-1] - edges[0] > 0.2
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (pm >= lo) & (pm <= hi)
        assert sel.sum() > 1000
        assert mut[sel].mean() == pytest.approx(pm[sel].mean(), abs=0.02)


def test_traditional_ga_uniform_mutation_rate_and_bounds():
    ga = tg.TraditionalGA(BOUNDS, population_size=50, seed=2, crossover_rate=0.0, mutation_rate=0.2)
    rng = np.random.default_rng(3)
    changed = []
    for _ in range(100):
        x = ga.ask()
        v = rng.random(50)
        ga.tell(v)
        y = ga.ask()
        assert (y >= ga.bounds.lower).all() and (y <= ga.bounds.upper).all()
        # without crossover every row is a selected parent, some genes resampled
        for row in y:
            d = np.abs(x - row)
            changed.append(np.min((d > 0).sum(axis=1)))
        del x
    # P(a gene differs from every parent) ~ 0.2 (uniform redraw); min over parents
    assert np.mean(changed) / 3 == pytest.approx(0.2, abs=0.04)


@pytest.mark.parametrize('cls', [ig.ImprovedGA, tg.TraditionalGA])
def test_seeded_runs_are_reproducible(cls):
    def obj(x):
        return np.sum((x - 0.3) ** 2, axis=1)
    r1 = cls(BOUNDS, 20, seed=42).run(obj, 15)
    r2 = cls(BOUNDS, 20, seed=42).run(obj, 15)
    r3 = cls(BOUNDS, 20, seed=43).run(obj, 15)
    np.testing.assert_array_equal(r1.best_x, r2.best_x)
    assert [s.best_value for s in r1.history] == [s.best_value for s in r2.history]
    assert r1.best_value != r3.best_value
    assert r1.evaluations == 16 * 20


def test_initial_individuals_are_seeded_into_the_population():
    ga = ig.ImprovedGA(BOUNDS, 10, seed=0, initial=[[1.0, 2.0, 0.5], [20.0, 2.0, 0.0]])
    x = ga.ask()
    np.testing.assert_array_equal(x[0], [1.0, 2.0, 0.5])
    np.testing.assert_array_equal(x[1], [10.0, 2.0, 0.0])   # clipped into bounds
