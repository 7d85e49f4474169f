"""OnlineTuner decision logic on an analytic model (no plant, no ROS)."""
import math

import numpy as np
import pytest

from hcs_common.config import ConfigError
from hcs_ga_tuner.objective import Scores
from hcs_ga_tuner.online import OnlineTuner, TunerConfig
from hcs_ga_tuner.sea_state import SeaState

OPT = np.array([4.0, 30.0, 0.1])


class QuadraticModel:
    """J = |(g - opt) / scale|^2 + 0.1 * freq; 'overshoot' grows with kp (reject kp > 7)."""

    def __init__(self, sea):
        self.sea = sea
        self.calls = 0

    def score(self, g):
        g = np.atleast_2d(g)
        self.calls += 1
        j = np.sum(((g - OPT) / np.array([10.0, 100.0, 0.5])) ** 2, axis=1) + 0.1 * self.sea.dominant_freq_radps
        os_frac = np.maximum(0.0, (g[:, 0] - 7.0) / 10.0)
        acc = os_frac <= 0.0
        n = len(j)
        z = np.zeros(n)
        return Scores(j, z, z, z, z, os_frac, z, z, np.ones(n, bool), z, acc,
                      ['' if a else 'overshoot' for a in acc])


def sea(f=1.4, a=0.5):
    return SeaState(f, a, a / math.sqrt(2), 60.0, 600)


def make(**kw):
    cfg = TunerConfig(population_size=20, generations_per_run=8, **kw)
    clock = [0.0]
    t = OnlineTuner(cfg, QuadraticModel, clock=lambda: clock[0])
    return t, clock


def test_no_model_before_a_sea_estimate_and_rebuild_only_on_change():
    t, _ = make()
    assert not t.has_model
    with pytest.raises(RuntimeError):
        t.generation()
    assert t.update_sea(sea())
    assert t.has_model and t.model_revision == 1
    assert not t.update_sea(sea(1.45, 0.52))      # within 10 % / 25 %
    assert t.update_sea(sea(0.7, 0.5))             # frequency halved
    assert t.update_sea(sea(0.7, 0.8))             # amplitude +60 %
    assert t.model_revision == 3
    assert not t.update_sea(SeaState(math.nan, 0.0, 0.0, 1.0, 1))


def test_proposes_a_better_accepted_candidate_only_while_compensating():
    t, _ = make()
    t.set_active((9.0, 90.0, 0.4))                 # poor gains (and rejected: kp > 7)
    t.update_sea(sea())
    gains, why = t.proposal('COMPENSATING')
    assert gains is None and 'acceptance' in why
    for _ in range(8):
        rep = t.generation()
    assert math.isfinite(rep.active_objective) and rep.champion_objective < rep.active_objective
    assert rep.champion_gains[0] <= 7.0            # only accepted candidates are champions
    gains, why = t.proposal('ARMED')
    assert gains is None and 'COMPENSATING' in why
    gains, why = t.proposal('COMPENSATING')
    assert gains == rep.champion_gains
    # once active, nothing better by the margin -> no proposal
    t.set_active(gains)
    assert t.proposal('COMPENSATING')[0] is None       # not yet scored
    t.generation()
    g2, why = t.proposal('COMPENSATING')
    assert g2 is None or t.champion_objective < t.active_objective * 0.95


def test_push_when_not_compensating_is_configurable():
    t, _ = make(push_only_when_compensating=False)
    t.set_active((9.0, 90.0, 0.4))
    t.update_sea(sea())
    for _ in range(3):
        t.generation()
    assert t.proposal('IDLE')[0] is not None


def test_run_ends_after_the_configured_generations_and_reruns_after_the_period():
    t, clock = make(rerun_period_s=30.0)
    t.set_active((2.0, 10.0, 0.0))
    t.update_sea(sea())
    n = 0
    while t.running:
        t.generation()
        n += 1
    assert n == 8
    clock[0] += 29.0
    assert not t.running
    clock[0] += 2.0
    assert t.running and t.runs == 2


def test_seeded_and_reproducible():
    a, _ = make(seed=5)
    b, _ = make(seed=5)
    for t in (a, b):
        t.set_active((2.0, 10.0, 0.0))
        t.update_sea(sea())
    ra = [a.generation().best_objective for _ in range(5)]
    rb = [b.generation().best_objective for _ in range(5)]
    assert ra == rb


@pytest.mark.parametrize('kw, key', [
    ({'bounds': {'kp': (1.0, 0.0), 'ki': (0.0, 1.0), 'kd': (0.0, 1.0)}}, 'bounds.kp'),
    ({'bounds': {'kp': (0.0, float('nan')), 'ki': (0.0, 1.0), 'kd': (0.0, 1.0)}}, 'bounds.kp'),
    ({'bounds': {'kp': (0.0, 1.0), 'ki': (0.0, 1.0)}}, 'bounds'),
    ({'population_size': 0}, 'population_size'),
    ({'algorithm': 'annealing'}, 'algorithm'),
    ({'improvement_margin': -0.1}, 'improvement_margin'),
    ({'violation_penalty': -1.0}, 'violation_penalty'),
    ({'ga_params': {'mutation_max': 0.1, 'mutation_control': 0.2}}, 'mutation_control'),
])
def test_bad_configuration_fails_at_start(kw, key):
    with pytest.raises(ConfigError) as err:
        TunerConfig(**kw)
    assert err.value.key == key


class ConfirmingModel(QuadraticModel):
    """Sea run accepts everything; the step test rejects kd < 0.2 (the optimum kd=0.1 is rejected)."""

    def score(self, g):
        s = super().score(g)
        s.accepted = np.ones(len(s.objective), bool)
        return s

    def confirm(self, g):
        g = np.atleast_2d(g)
        s = super().score(g)
        s.accepted = g[:, 2] >= 0.2
        s.reasons = ['' if a else 'overshoot 5.0 % > 2.0 %' for a in s.accepted]
        return s


def test_champion_must_pass_the_confirming_step_test():
    cfg = TunerConfig(population_size=20, generations_per_run=8)
    t = OnlineTuner(cfg, ConfirmingModel)
    t.set_active((9.0, 90.0, 0.4))
    t.update_sea(sea())
    for _ in range(8):
        t.generation()
    assert t.champion is not None and t.champion[2] >= 0.2
    assert 'step_overshoot_fraction' in t.champion_scores
    assert t.champion_objective < 0.5


class CornerModel:
    """Only a small corner is acceptable (kp < 1, ki < 10, kd < 0.05 of the bounds below);
    outside it J is flat (a bounded limit cycle) and V grows with the distance from the
    corner -- the shape of the delayed PID problem."""

    OPT = np.array([0.5, 5.0, 0.025])

    def __init__(self, sea):
        self.sea = sea

    def score(self, g):
        g = np.atleast_2d(g)
        lim = np.array([1.0, 10.0, 0.05])
        acc = np.all(g < lim, axis=1)
        j = np.where(acc, 0.1 + np.sum(((g - self.OPT) / lim) ** 2, axis=1), 3.0)
        v = np.sum(np.maximum(g / lim - 1.0, 0.0), axis=1)
        n = len(j)
        z = np.zeros(n)
        return Scores(j, z, z, z, z, z, z, z, np.ones(n, bool), z, acc,
                      ['' if a else 'unstable' for a in acc], violation=v)


def test_graded_penalty_leads_a_population_without_acceptable_members_into_the_corner():
    """Seeded (deterministic) statistics over 10 runs of 10 generations of 20: with the flat
    factor alone (violation_penalty 0) the GA finds the 0.1 % corner about as often as
    random sampling would; with the graded term it climbs V into it."""
    bounds = {'kp': (0.0, 10.0), 'ki': (0.0, 100.0), 'kd': (0.0, 0.5)}
    found = {}
    for w in (0.0, 10.0):
        hits = 0
        for seed in range(10):
            cfg = TunerConfig(bounds=bounds, population_size=20, generations_per_run=10, seed=seed,
                              violation_penalty=w, ga_params={'mutation_scale': 0.1})
            t = OnlineTuner(cfg, CornerModel)
            t.set_active((5.0, 50.0, 0.25))                                # far outside the corner
            t.update_sea(sea())
            for _ in range(10):
                t.generation()
            hits += t.champion is not None
            if t.champion is not None:
                assert np.all(np.array(t.champion) < [1.0, 10.0, 0.05])     # champions are accepted only
        found[w] = hits
    assert found[10.0] >= 7
    assert found[10.0] >= found[0.0] + 4


def test_a_rolled_back_candidate_is_never_proposed_again():
    t, _ = make()
    t.set_active((9.0, 90.0, 0.4))
    t.update_sea(sea())
    for _ in range(8):
        t.generation()
    bad, _ = t.proposal('COMPENSATING')
    assert bad is not None
    # the controller's gain watch rolled it back on the real loop: the active gains stay
    t.rolled_back(bad, 'limit cycle at the rope mode')
    assert t.blacklisted(bad) and t.champion is None
    assert t.proposal('COMPENSATING')[0] is None
    # a new run (the GA seeds from the active gains and may meet the candidate again)
    t._start_run()
    for _ in range(8):
        t.generation()
        g, _ = t.proposal('COMPENSATING')
        assert g is None or not np.allclose(g, bad)
    assert t.champion is not None and not t.blacklisted(t.champion)
    # a blacklisted row in a population is not accepted
    assert t._blacklist_mask(np.array([bad, (1.0, 2.0, 0.0)])).tolist() == [True, False]
