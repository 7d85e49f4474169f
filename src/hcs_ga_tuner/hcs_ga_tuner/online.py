"""The online tuner's logic without ROS: model per sea state, GA generations,
the active gains scored on the same model, and the push decision.

``OnlineTuner`` is driven by the node's worker thread:

    tuner.set_active((kp, ki, kd))          # from /hcs/controller/status
    tuner.update_sea(sea_state)             # from the sea-state estimator; rebuilds the
                                            # model and restarts the GA on a sea change
    report = tuner.generation()             # one GA generation (P candidates + the
                                            # active gains, one batch simulation)
    gains, why = tuner.proposal(mode)       # what to push now, or None and why not
    tuner.rolled_back(gains, reason)        # the controller rolled these gains back

Rollback: gains the controller's gain watch rolled back (hcs_controller.gain_watch: error
growth or a limit cycle at the rope mode on the real loop) go on a blacklist: they are
never the champion again, so never pushed again, and the GA sees them as not accepted.

Acceptance: ``evaluator.score`` marks the candidates that pass the checks of the
sea-state run (stable, output within limits); when the evaluator has ``confirm``
(the plant model does: the calm-sea step response, for the overshoot), every row
must pass it too. Both are batch simulations of the whole population.

Push rule: the best *accepted* candidate of the current model (the champion) is
proposed when its objective is below the active gains' objective on the same model
by at least ``improvement_margin`` (relative), and (by default) only while the
controller is COMPENSATING. Candidates failing acceptance are kept in the GA with
the penalised objective of ``objective.penalised_objective``:
(1 + ``infeasible_penalty``) x J + ``violation_penalty`` x V, V the graded violation
(how far beyond the overshoot, growth, saturation and fault limits the candidate is),
so the search is steered into the acceptable region even when no member of the
population is acceptable yet. The champion is chosen by the raw J among accepted
candidates only.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hcs_common.config import ConfigError, Field, check_value

from hcs_ga_tuner.ga_base import Bounds, check_float, check_int
from hcs_ga_tuner.improved_ga import ImprovedGA
from hcs_ga_tuner.objective import Scores, penalised_objective
from hcs_ga_tuner.sea_state import SeaState
from hcs_ga_tuner.traditional_ga import TraditionalGA

SOURCE = 'tuner'
GAIN_NAMES = ('kp', 'ki', 'kd')
ALGORITHMS = ('improved', 'traditional')   # the GA classes of TunerConfig.make_ga


@dataclass
class TunerConfig:
    bounds: dict = field(default_factory=lambda: {'kp': (0.0, 10.0), 'ki': (0.0, 100.0), 'kd': (0.0, 0.5)})
    algorithm: str = 'improved'
    population_size: int = 30
    generations_per_run: int = 10
    seed: int = 0
    ga_params: dict = field(default_factory=dict)
    improvement_margin: float = 0.05
    infeasible_penalty: float = 1.0
    violation_penalty: float = 0.0
    push_only_when_compensating: bool = True
    sea_change_freq_fraction: float = 0.1
    sea_change_amplitude_fraction: float = 0.25
    rerun_period_s: float = 60.0

    def __post_init__(self):
        Bounds.make(self.bounds, source=SOURCE)
        if set(self.bounds) != set(GAIN_NAMES):
            raise ConfigError(SOURCE, 'bounds', f'expected bounds for {GAIN_NAMES}, got {tuple(self.bounds)}')
        check_value(self.algorithm, Field(str, choices=ALGORITHMS), SOURCE, 'algorithm')
        check_int(self.population_size, 'population_size', SOURCE, 2)
        check_int(self.generations_per_run, 'generations_per_run', SOURCE, 1)
        check_float(self.improvement_margin, 'improvement_margin', SOURCE, 0.0, 1.0, hi_exclusive=True)
        check_float(self.infeasible_penalty, 'infeasible_penalty', SOURCE, 0.0)
        check_float(self.violation_penalty, 'violation_penalty', SOURCE, 0.0)
        check_float(self.sea_change_freq_fraction, 'sea_change_freq_fraction', SOURCE, 0.0, lo_exclusive=True)
        check_float(self.sea_change_amplitude_fraction, 'sea_change_amplitude_fraction', SOURCE, 0.0,
                    lo_exclusive=True)
        check_float(self.rerun_period_s, 'rerun_period_s', SOURCE, 0.0)
        # construct once so that bad GA parameters fail here, at start
        self.make_ga(None, [])

    def make_ga(self, seed, initial):
        cls = ImprovedGA if self.algorithm == 'improved' else TraditionalGA
        b = Bounds.make({k: self.bounds[k] for k in GAIN_NAMES}, source=SOURCE)
        return cls(b, self.population_size, seed=seed, initial=initial if len(initial) else None,
                   **self.ga_params)


@dataclass
class GenerationReport:
    generation: int
    evaluations: int
    best_objective: float          # best (penalised) objective of this run so far
    best_gains: tuple
    mean_objective: float
    std_objective: float
    worst_objective: float
    population_size: int
    champion_objective: float      # best accepted candidate of this model (nan if none)
    champion_gains: tuple
    active_objective: float        # the active gains on the same model (nan if unknown)
    active_gains: tuple
    sea: SeaState | None
    model_revision: int
    wall_s: float
    reason: str = ''


class OnlineTuner:
    """See the module docstring. ``evaluator_factory(sea_state) -> evaluator`` with
    ``evaluator.score(gains (P, 3)) -> Scores``."""

    def __init__(self, config: TunerConfig, evaluator_factory: Callable[[SeaState], object],
                 clock: Callable[[], float] = time.monotonic):
        self.cfg = config
        self.factory = evaluator_factory
        self.clock = clock
        self.active: tuple | None = None
        self.sea: SeaState | None = None
        self.evaluator = None
        self.ga = None
        self.model_revision = 0
        self.champion: tuple | None = None
        self.champion_objective = math.inf
        self.champion_scores: dict = {}
        self.active_objective = math.nan
        self.active_scores: dict = {}
        self._active_scored_for: tuple | None = None
        self._run_done_at: float | None = None
        self.total_evaluations = 0
        self.runs = 0
        self.active_accepted = False
        self.blacklist: list[tuple] = []
        self.last_rollback = ''

    # ---------------------------------------------------------------- inputs
    def set_active(self, gains) -> None:
        g = tuple(float(v) for v in gains)
        if len(g) != 3 or not all(math.isfinite(v) for v in g):
            return
        if self.active is None or not np.allclose(g, self.active, rtol=1e-9, atol=1e-12):
            self.active = g
            self.active_objective = math.nan    # rescored next generation

    def rolled_back(self, gains, reason: str = '') -> None:
        """The controller rolled `gains` back: never propose them again."""
        g = tuple(float(v) for v in gains)
        if len(g) != 3 or not all(math.isfinite(v) for v in g):
            return
        if not self.blacklisted(g):
            self.blacklist.append(g)
        self.last_rollback = f'kp={g[0]:.4g} ki={g[1]:.4g} kd={g[2]:.4g}: {reason}'
        if self.champion is not None and self.blacklisted(self.champion):
            self.champion, self.champion_objective, self.champion_scores = None, math.inf, {}

    def blacklisted(self, gains) -> bool:
        return any(np.allclose(gains, b, rtol=1e-6, atol=1e-9) for b in self.blacklist)

    def _blacklist_mask(self, x: np.ndarray) -> np.ndarray:
        if not self.blacklist:
            return np.zeros(x.shape[0], dtype=bool)
        b = np.asarray(self.blacklist, float)
        close = np.isclose(x[:, None, :], b[None, :, :], rtol=1e-6, atol=1e-9).all(axis=2)
        return close.any(axis=1)

    def sea_changed(self, sea: SeaState) -> bool:
        if self.sea is None:
            return True
        if not (math.isfinite(sea.dominant_freq_radps) and sea.amplitude > 0):
            return False
        df = abs(sea.dominant_freq_radps - self.sea.dominant_freq_radps) / self.sea.dominant_freq_radps
        da = abs(sea.amplitude - self.sea.amplitude) / max(self.sea.amplitude, 1e-9)
        return df > self.cfg.sea_change_freq_fraction or da > self.cfg.sea_change_amplitude_fraction

    def update_sea(self, sea: SeaState | None) -> bool:
        """Rebuild the model (and restart the GA) when the sea changed; True if rebuilt."""
        if sea is None or not (math.isfinite(sea.dominant_freq_radps) and sea.amplitude > 0):
            return False
        if not self.sea_changed(sea):
            return False
        self.evaluator = self.factory(sea)
        self.sea = sea
        self.model_revision += 1
        self.champion, self.champion_objective, self.champion_scores = None, math.inf, {}
        self.active_objective = math.nan
        self._active_scored_for = None
        self._start_run()
        return True

    def _start_run(self) -> None:
        initial = [g for g in (self.active, self.champion) if g is not None]
        lo = np.array([self.cfg.bounds[k][0] for k in GAIN_NAMES])
        hi = np.array([self.cfg.bounds[k][1] for k in GAIN_NAMES])
        initial = [np.clip(g, lo, hi) for g in initial]
        self.ga = self.cfg.make_ga(np.random.default_rng([self.cfg.seed, self.model_revision, self.runs]),
                                   initial)
        self.runs += 1
        self._run_done_at = None

    @property
    def has_model(self) -> bool:
        return self.evaluator is not None

    @property
    def running(self) -> bool:
        """A GA run is in progress (False once generations_per_run are done, until the
        sea changes or rerun_period_s has passed)."""
        if self.ga is None:
            return False
        if self._run_done_at is None:
            return True
        if self.cfg.rerun_period_s > 0 and self.clock() - self._run_done_at >= self.cfg.rerun_period_s:
            self._start_run()
            return True
        return False

    # ---------------------------------------------------------------- one generation
    def generation(self) -> GenerationReport:
        if not self.has_model:
            raise RuntimeError('no model yet (no sea-state estimate)')
        t0 = time.perf_counter()
        x = self.ga.ask()
        rows = x
        active = self.active
        if active is not None:
            rows = np.vstack([x, np.asarray(active, float)[None, :]])
        scores: Scores = self.evaluator.score(rows)
        j = np.asarray(scores.objective, float)
        acc = np.asarray(scores.accepted, bool)
        self.total_evaluations += rows.shape[0]
        viol = _violation(scores, j.shape)
        step = None
        confirm = getattr(self.evaluator, 'confirm', None)
        if confirm is not None:             # full acceptance: the calm-sea step response
            step = confirm(rows)
            self.total_evaluations += rows.shape[0]
            acc = acc & np.asarray(step.accepted, bool)
            viol = viol + _violation(step, j.shape)
        p = x.shape[0]
        acc[:p] &= ~self._blacklist_mask(np.asarray(x, float))     # rolled back: never accepted
        j_ga = penalised_objective(j[:p], acc[:p], viol[:p], self.cfg.infeasible_penalty,
                                   self.cfg.violation_penalty)
        stats = self.ga.tell(j_ga)
        ok = acc[:p] & np.isfinite(j[:p])
        if ok.any():
            k = int(np.argmin(np.where(ok, j[:p], np.inf)))
            if j[k] < self.champion_objective:
                self.champion = tuple(float(v) for v in x[k])
                self.champion_objective = float(j[k])
                self.champion_scores = _row(scores, k, step)
        if active is not None:
            self.active_objective = float(j[-1])
            self.active_scores = _row(scores, rows.shape[0] - 1, step)
            self._active_scored_for = active
            self.active_accepted = bool(acc[-1])
            if acc[-1] and j[-1] < self.champion_objective and not self.blacklisted(active):
                # the active gains are the best accepted gains known on this model
                self.champion, self.champion_objective = active, float(j[-1])
                self.champion_scores = self.active_scores
        if stats.generation + 1 >= self.cfg.generations_per_run:
            self._run_done_at = self.clock()
        return GenerationReport(
            generation=stats.generation, evaluations=self.total_evaluations,
            best_objective=stats.best_so_far_value, best_gains=tuple(map(float, stats.best_so_far_x)),
            mean_objective=stats.mean_value, std_objective=stats.std_value,
            worst_objective=stats.worst_value, population_size=p,
            champion_objective=self.champion_objective if self.champion else math.nan,
            champion_gains=self.champion or (math.nan,) * 3,
            active_objective=self.active_objective, active_gains=active or (math.nan,) * 3,
            sea=self.sea, model_revision=self.model_revision, wall_s=time.perf_counter() - t0)

    # ---------------------------------------------------------------- push decision
    def proposal(self, mode: str | None):
        """(gains, reason): gains to push now, or (None, why not)."""
        if self.champion is None:
            return None, 'no candidate passes acceptance yet'
        if self.blacklisted(self.champion):
            return None, 'the best candidate was rolled back by the controller'
        if self.active is None:
            return None, 'active gains unknown (no controller status)'
        if self._active_scored_for != self.active:
            return None, 'active gains not yet scored on the model'
        if np.allclose(self.champion, self.active, rtol=1e-9, atol=1e-12):
            return None, 'active gains are the best known'
        need = self.active_objective * (1.0 - self.cfg.improvement_margin) if math.isfinite(
            self.active_objective) else math.inf
        if not self.champion_objective < need:
            return None, (f'best accepted J={self.champion_objective:.4g} does not beat active '
                          f'J={self.active_objective:.4g} by {100 * self.cfg.improvement_margin:.0f} %')
        if self.cfg.push_only_when_compensating and mode != 'COMPENSATING':
            return None, f'controller mode {mode or "unknown"} (pushes only while COMPENSATING)'
        return self.champion, (f'J {self.champion_objective:.4g} < active {self.active_objective:.4g}')


def _violation(scores: Scores, shape) -> np.ndarray:
    """Graded violation of a Scores (zeros when the evaluator does not provide one)."""
    v = getattr(scores, 'violation', None)
    return np.zeros(shape) if v is None else np.asarray(v, float).reshape(shape)


def _row(scores: Scores, k: int, step: Scores | None = None) -> dict:
    out = {}
    if step is not None:
        out['step_overshoot_fraction'] = float(np.asarray(step.overshoot_fraction)[k])
        out['step_settling_time_s'] = float(np.asarray(step.settling_time_s)[k])
        out['step_reason'] = step.reasons[k] if step.reasons else ''
    for name in ('objective', 'overshoot_fraction', 'rms_error', 'saturation_fraction', 'settling_time_s'):
        v = getattr(scores, name, None)
        if v is not None:
            out[name] = float(np.asarray(v)[k])
    out['accepted'] = bool(np.asarray(scores.accepted)[k])
    out['reason'] = scores.reasons[k] if scores.reasons else ''
    return out
