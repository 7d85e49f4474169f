#!/usr/bin/env python3
"""GA benchmark: improved GA vs traditional GA vs scipy differential evolution.

  ./scripts/bench.sh ga [--seeds 100] [--quick]

1. Six-hump camel back (paper section 5), every optimiser over the same seeds, same
   population size: generations and evaluations until the best is within 1e-3 of
   -1.0316 (cap 100 generations), success rate. A generation is one evolution step
   after the initial population (DE: one iteration).
2. PID tuning (kp, ki, kd) on paper_case1 and paper_case2 with the tuner's objective,
   equal evaluation budgets per optimiser: final objective, overshoot and settling
   time of the best gains (and the default gains of config/controller.yaml as the
   reference).
3. Evaluation throughput: a population of 50 over a 30 s horizon (one vectorised batch
   simulation) against a single plant over the same horizon, same run, one process.

Writes runs/bench/ga.json and prints a table.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

from hcs_ga_tuner import camel, improved_ga, traditional_ga
from hcs_ga_tuner.objective import penalised_objective

from bench_output import write_result

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / 'runs' / 'bench' / 'ga.json'
POP = 50
MAX_GEN = 100


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def summarise(gens, evals, max_gen=MAX_GEN):
    g = np.array(gens, float)
    e = np.array(evals, float)
    return {'median_generations': _num(np.median(g)), 'p90_generations': _num(np.percentile(g, 90)),
            'median_evaluations': _num(np.median(e)), 'success_rate': float(np.mean(np.isfinite(g))),
            'within_10_generations': float(np.mean(g <= 10)), 'runs': int(g.size),
            'max_generations': max_gen}


def camel_ga(module, seed):
    r = module.run(camel.six_hump_camel, camel.BOUNDS, population_size=POP, max_generations=MAX_GEN,
                   seed=seed, target=camel.MINIMUM, tol=camel.SUCCESS_TOL)
    return (r.generations, r.evaluations) if r.reached_target else (math.inf, math.inf)


def de_popsize(pop, dim):
    return max(1, int(round(pop / dim)))


def camel_de(seed):
    state = {'gen': 0, 'hit': None}
    nfev = [0]

    def f(x):                      # vectorized: x (dim, S)
        nfev[0] += x.shape[1]
        return camel.six_hump_camel(x.T)

    def cb(intermediate_result):
        state['gen'] += 1
        if intermediate_result.fun <= camel.MINIMUM + camel.SUCCESS_TOL:
            state['hit'] = (state['gen'], nfev[0])
            return True
        return False
    differential_evolution(f, camel.BOUNDS, popsize=de_popsize(POP, 2), maxiter=MAX_GEN, seed=seed, tol=0.0,
                           atol=0.0, polish=False, vectorized=True, updating='deferred', callback=cb)
    return state['hit'] if state['hit'] else (math.inf, math.inf)


def bench_camel(seeds):
    out = {}
    for name, fn in (('improved', lambda s: camel_ga(improved_ga, s)),
                     ('traditional', lambda s: camel_ga(traditional_ga, s)),
                     ('scipy_de', camel_de)):
        t0 = time.perf_counter()
        res = [fn(s) for s in seeds]
        out[name] = summarise([r[0] for r in res], [r[1] for r in res])
        out[name]['wall_s'] = time.perf_counter() - t0
    return out


# ------------------------------------------------------------------ PID tuning
def pid_problem(scenario, horizon_s, control_dt_s):
    from hcs_ga_tuner.objective import PopulationEvaluator
    from hcs_ga_tuner.sea_model import with_controller_fault_limits
    from hcs_plant_sim.scenario import load_scenario
    sc = load_scenario(scenario)
    return PopulationEvaluator(sc, None, limits=with_controller_fault_limits(None),
                               duration_s=min(horizon_s, sc.duration_s), control_dt_s=control_dt_s,
                               delay_s=tuner_params()['model_delay_s'])


def tuner_params() -> dict:
    import yaml
    return yaml.safe_load((ROOT / 'config' / 'tuner.yaml').read_text())['tuner']['ros__parameters']


def tuner_bounds():
    p = tuner_params()
    return {k: (p[f'{k}_min'], p[f'{k}_max']) for k in ('kp', 'ki', 'kd')}


def tuner_ga_params(name):
    """The GA parameters the online tuner uses (config/tuner.yaml)."""
    p = tuner_params()
    if name == 'improved':
        keys = ('selection_quantile', 'mutation_max', 'mutation_control', 'mutation_scale')
    else:
        keys = ('selection_quantile', 'crossover_rate', 'mutation_rate')
    return {k: p[k] for k in keys}


def tuner_penalty():
    """(infeasible_penalty, violation_penalty) of config/tuner.yaml."""
    p = tuner_params()
    return float(p['infeasible_penalty']), float(p['violation_penalty'])


class TunerObjective:
    """The tuner's GA objective on one model, and a log of what the optimiser saw.

    Each call evaluates a population (P, 3) on the sea run and the calm-step test
    (objective.PopulationEvaluator) and returns the *penalised* J that the GA
    minimises (objective.penalised_objective: J if accepted, else J x (1 + p + w V)).
    Like the online tuner (online.py: the champion), it keeps the best *accepted*
    candidate by its *raw* J: that is what the tuner would push, and what the bench
    reports for every optimiser. ``calls`` logs per call (= per generation) the best
    penalised J so far and the best accepted raw J so far (None until one exists).
    """

    def __init__(self, ev, infeasible_penalty, violation_penalty):
        self.ev, self.p, self.w = ev, infeasible_penalty, violation_penalty
        self.evaluations = 0
        self.best_pen, self.best_pen_x = math.inf, None
        self.champion, self.champion_j = None, math.inf
        self.calls = []

    def __call__(self, x):
        x = np.atleast_2d(np.asarray(x, float))
        s = self.ev.score(x)
        c = self.ev.confirm(x)
        acc = s.accepted & c.accepted
        pen = penalised_objective(s.objective, acc, s.violation + c.violation, self.p, self.w)
        self.evaluations += x.shape[0]
        k = int(np.argmin(pen))
        if pen[k] < self.best_pen:
            self.best_pen, self.best_pen_x = float(pen[k]), x[k].copy()
        if acc.any():
            k = int(np.argmin(np.where(acc, s.objective, np.inf)))
            if s.objective[k] < self.champion_j:
                self.champion, self.champion_j = x[k].copy(), float(s.objective[k])
        self.calls.append({'evaluations': self.evaluations, 'best_penalised': _num(self.best_pen),
                           'best_accepted': _num(self.champion_j), 'accepted_in_population': int(acc.sum())})
        return pen


def final_scores(ev, gains):
    g = np.atleast_2d(gains)
    return ev.score(g), ev.confirm(g)


def run_optimiser(name, tobj, b, pop, generations, budget, seed, x0):
    """One optimiser on one TunerObjective; ``x0`` seeds the initial population (None = random)."""
    if name in ('improved', 'traditional'):
        mod = improved_ga if name == 'improved' else traditional_ga
        r = mod.run(tobj, b, population_size=pop, max_generations=generations, seed=seed,
                    initial=None if x0 is None else [x0], **tuner_ga_params(name))
        return r.best_x
    # DE at the same budget: S = popsize*dim individuals per iteration
    S = de_popsize(pop, 3) * 3
    iters = max(1, budget // S - 1)
    r = differential_evolution(lambda x: tobj(x.T), b, popsize=de_popsize(pop, 3), maxiter=iters, seed=seed,
                               tol=0.0, atol=0.0, polish=False, vectorized=True, updating='deferred', x0=x0)
    return r.x


OPTIMISERS = ('improved', 'traditional', 'scipy_de')


def bench_pid(scenarios, pop, generations, horizon_s, control_dt_s, seeds=(0,), seed_initial=True):
    bounds = tuner_bounds()
    b = list(bounds.values())
    budget = pop * (generations + 1)
    p_inf, p_viol = tuner_penalty()
    out = {'population': pop, 'generations': generations, 'evaluation_budget': budget,
           'horizon_s': horizon_s, 'bounds': bounds, 'seeds': list(seeds),
           'model_delay_s': tuner_params()['model_delay_s'],
           'infeasible_penalty': p_inf, 'violation_penalty': p_viol,
           'initial': 'configured gains (config/controller.yaml) in every initial population (DE: x0)'
                      if seed_initial else 'random',
           'ga_params': {n: tuner_ga_params(n) for n in ('improved', 'traditional')},
           'note': 'each candidate costs one sea-run and one calm-step simulation; the budget counts '
                   'candidates. The optimisers minimise the penalised J (J if accepted, else '
                   '(1 + infeasible_penalty) x J + violation_penalty x V, V the graded violation); the row reports the best ACCEPTED '
                   'candidate seen (what the online tuner pushes) with its raw J, re-scored on the same model; '
                   'if none was accepted, the optimiser\'s best penalised candidate (accepted = false). '
                   'history_best_penalised / history_best_accepted: per generation, so far.',
           'scenarios': {}, 'summary': {}}
    for sc in scenarios:
        ev = pid_problem(sc, horizon_s, control_dt_s)
        g0 = np.array([ev.settings['kp'], ev.settings['ki'], ev.settings['kd']], float)
        rows = {'default_gains': _pid_row(final_scores(ev, g0), g0, 1, 0.0)}
        rows['default_gains']['source'] = 'config/controller.yaml'
        for name in OPTIMISERS:
            per_seed = []
            for seed in seeds:
                tobj = TunerObjective(ev, p_inf, p_viol)
                t0 = time.perf_counter()
                x_opt = run_optimiser(name, tobj, b, pop, generations, budget, seed,
                                      np.clip(g0, [lo for lo, _ in b], [hi for _, hi in b]) if seed_initial else None)
                wall = time.perf_counter() - t0
                x = tobj.champion if tobj.champion is not None else x_opt
                row = _pid_row(final_scores(ev, x), x, tobj.evaluations, wall)
                row['seed'] = seed
                row['selected'] = 'best accepted candidate' if tobj.champion is not None \
                    else 'best penalised candidate (none accepted)'
                row['best_penalised_objective'] = _num(tobj.best_pen)
                row['history_best_penalised'] = [h['best_penalised'] for h in tobj.calls]
                row['history_best_accepted'] = [h['best_accepted'] for h in tobj.calls]
                row['first_accepted_evaluation'] = next((h['evaluations'] for h in tobj.calls
                                                         if h['best_accepted'] is not None), None)
                per_seed.append(row)
            rows[name] = per_seed
        out['scenarios'][sc] = rows
        out['summary'][sc] = {name: _pid_summary(rows[name]) for name in OPTIMISERS}
    return out


def _pid_summary(per_seed):
    j = np.array([r['objective'] if r['accepted'] else np.nan for r in per_seed], float)
    acc = [r['accepted'] for r in per_seed]
    first = [r['first_accepted_evaluation'] for r in per_seed if r['first_accepted_evaluation'] is not None]
    return {'accepted_runs': int(sum(acc)), 'runs': len(per_seed),
            'median_accepted_objective': _num(np.nanmedian(j)) if any(acc) else None,
            'worst_accepted_objective': _num(np.nanmax(j)) if any(acc) else None,
            'median_first_accepted_evaluation': _num(np.median(first)) if first else None}


def _pid_row(sc, gains, evals, wall, k=0):
    """Figures of the given gains: raw J and RMS error on the sea run; overshoot and settling
    time (2 % band) of the calm-sea step response (the acceptance test), plus the sea
    run's own 'overshoot' (crossing of the set point by the compensation residual)."""
    s, c = sc
    return {'objective': _num(s.objective[k]), 'kp': float(gains[0]), 'ki': float(gains[1]),
            'kd': float(gains[2]), 'overshoot_fraction': _num(c.overshoot_fraction[k]),
            'settling_time_s': _num(c.settling_time_s[k]), 'rms_error_mps': _num(s.rms_error[k]),
            'sea_run_overshoot_fraction': _num(s.overshoot_fraction[k]),
            'violation': _num(s.violation[k] + c.violation[k]),
            'accepted': bool(s.accepted[k] and c.accepted[k]),
            'reason': '; '.join(r for r in (s.reasons[k], c.reasons[k]) if r),
            'evaluations': int(evals), 'wall_s': wall}


def bench_throughput(scenario, pop, horizon_s, control_dt_s, repeats=2):
    ev = pid_problem(scenario, horizon_s, control_dt_s)
    rng = np.random.default_rng(0)
    b = np.array(list(tuner_bounds().values()))
    x = b[:, 0] + rng.random((pop, 3)) * (b[:, 1] - b[:, 0])

    def best_of(rows):
        """(wall, cpu) of the fastest repeat, and the median wall: perf_counter and
        process_time over the same batch."""
        w = []
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            ev(rows)
            w.append((time.perf_counter() - t0, time.process_time() - c0))
        best = min(w)
        return best[0], best[1], float(np.median([x[0] for x in w]))

    def numpy_op_ns():
        """Machine-speed baseline in the same run: one small numpy multiply (50 floats)."""
        a, b = np.ones(50), np.ones(50)
        t0 = time.perf_counter()
        for _ in range(20000):
            np.multiply(a, b)
        return (time.perf_counter() - t0) / 20000 * 1e9
    # "on one core": pinned to one CPU for the measurement (numpy runs single-threaded
    # here anyway), the affinity restored afterwards
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {max(before)})
    try:
        pinned = sorted(os.sched_getaffinity(0))
        op_ns = numpy_op_ns()
        t_pop, c_pop, t_pop_med = best_of(x)
        t_one, _, _ = best_of(x[:1])
    finally:
        os.sched_setaffinity(0, before)
    return {'scenario': scenario, 'population': pop, 'horizon_s': horizon_s, 'control_dt_s': control_dt_s,
            'population_wall_s': t_pop, 'population_cpu_s': c_pop,
            'population_wall_median_s': t_pop_med, 'repeats': repeats,
            'numpy_multiply_50_ns': round(op_ns, 1), 'single_plant_wall_s': t_one,
            'speedup_vs_serial': (pop * t_one) / t_pop, 'target_wall_s': 1.0,
            'evaluations_per_s': pop / t_pop, 'cpu_affinity': pinned,
            'loadavg': [round(v, 2) for v in os.getloadavg()]}


def table(result):
    lines = []
    for k in (('improved', 'traditional', 'scipy_de') if 'camel' in result else ()):
        if not lines:
            lines = ['six-hump camel back (population %d, %d seeds, success = within 1e-3 of -1.0316 in <= %d '
                     'gen.)' % (POP, result['camel']['improved']['runs'], MAX_GEN),
                     f"{'optimiser':<12} {'median gen':>10} {'p90 gen':>8} {'median evals':>12} {'success':>8} "
                     f"{'<=10 gen':>8}"]
        r = result['camel'][k]
        fmt = lambda v: '-' if v is None else f'{v:g}'  # noqa: E731
        lines.append(f"{k:<12} {fmt(r['median_generations']):>10} {fmt(r['p90_generations']):>8} "
                     f"{fmt(r['median_evaluations']):>12} {r['success_rate']:>8.2f} {r['within_10_generations']:>8.2f}")
    if 'pid' in result:
        p = result['pid']
        f = lambda v, spec: '-' if v is None else format(v, spec)  # noqa: E731
        lines.append('')
        lines.append(f"PID tuning, budget {p['evaluation_budget']} candidates each (population {p['population']}, "
                     f"{p['generations']} generations), horizon {p['horizon_s']} s, model delay "
                     f"{1000 * p['model_delay_s']:.0f} ms, seeds {p['seeds']}, initial: {p['initial']}")
        lines.append('J = raw objective of the reported gains (best accepted candidate seen; if none, the best '
                     'penalised one); overshoot/settling: calm-sea step')
        lines.append(f"{'scenario':<12} {'optimiser':<14} {'seed':>4} {'J':>8} {'J_pen best':>10} {'overshoot %':>11} "
                     f"{'settle s':>8} {'rms e m/s':>9} {'kp':>6} {'ki':>6} {'kd':>6} {'evals':>5} {'1st ok':>6} "
                     f"{'ok':>3}")
        for sc, rows in p['scenarios'].items():
            for k, rr in rows.items():
                for r in (rr if isinstance(rr, list) else [rr]):
                    os_pct = None if r['overshoot_fraction'] is None else 100 * r['overshoot_fraction']
                    lines.append(f"{sc:<12} {k:<14} {str(r.get('seed', '-')):>4} {f(r['objective'], '.4g'):>8} "
                                 f"{f(r.get('best_penalised_objective'), '.4g'):>10} {f(os_pct, '.2f'):>11} "
                                 f"{f(r['settling_time_s'], '.2f'):>8} {f(r['rms_error_mps'], '.4f'):>9} "
                                 f"{r['kp']:>6.3g} {r['ki']:>6.3g} {r['kd']:>6.3g} {r['evaluations']:>5} "
                                 f"{str(r.get('first_accepted_evaluation', '-')):>6} "
                                 f"{'y' if r['accepted'] else 'n':>3}")
        lines.append('')
        lines.append('summary over seeds (median / worst J over the accepted runs only)')
        lines.append(f"{'scenario':<12} {'optimiser':<12} {'accepted':>9} {'median J':>9} {'worst J':>8} "
                     f"{'median 1st ok eval':>18}")
        for sc, sm in p['summary'].items():
            for k, r in sm.items():
                lines.append(f"{sc:<12} {k:<12} {r['accepted_runs']:>4}/{r['runs']:<4} "
                             f"{f(r['median_accepted_objective'], '.4g'):>9} {f(r['worst_accepted_objective'], '.4g'):>8} "
                             f"{f(r['median_first_accepted_evaluation'], 'g'):>18}")
    if 'throughput' in result:
        t = result['throughput']
        lines.append('')
        lines.append(f"throughput: population {t['population']} x {t['horizon_s']} s horizon: "
                     f"{t['population_wall_s']:.3f} s wall (best of {t['repeats']}; median "
                     f"{t['population_wall_median_s']:.3f}), {t['population_cpu_s']:.3f} s CPU "
                     f"(target <= {t['target_wall_s']} s wall); numpy multiply baseline "
                     f"{t['numpy_multiply_50_ns']:.0f} ns; "
                     f"1 plant: {t['single_plant_wall_s']:.3f} s -> {t['speedup_vs_serial']:.1f}x vs serial")
    return '\n'.join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seeds', type=int, default=100)
    ap.add_argument('--quick', action='store_true', help='short run for development (10 seeds, small PID budget)')
    ap.add_argument('--pid-population', type=int, default=20)
    ap.add_argument('--pid-generations', type=int, default=10)
    ap.add_argument('--pid-seeds', type=int, default=5, help='PID tuning: seeds 0..N-1 per optimiser (default 5)')
    ap.add_argument('--pid-random-initial', action='store_true',
                    help='PID tuning: do not seed the initial population with the configured gains')
    ap.add_argument('--pid-scenarios', default='paper_case1,paper_case2')
    ap.add_argument('--no-camel', action='store_true')
    ap.add_argument('--no-throughput', action='store_true')
    ap.add_argument('--horizon-s', type=float, default=30.0)
    ap.add_argument('--control-dt-s', type=float, default=0.005)
    ap.add_argument('--no-pid', action='store_true')
    ap.add_argument('--out', type=Path, default=OUT)
    a = ap.parse_args(argv)
    seeds = range(10 if a.quick else a.seeds)
    result = {} if a.no_camel else {'camel': bench_camel(seeds)}
    if not a.no_throughput:
        quiet = Path('/tmp/hcs-quiet')   # another process is timing something: wait
        for _ in range(600):
            if not quiet.exists():
                break
            time.sleep(1.0)
        result['throughput'] = bench_throughput('paper_case1', 50, a.horizon_s, a.control_dt_s,
                                                repeats=1 if a.quick else 3)
    if not a.no_pid:
        pop, gens = (8, 3) if a.quick else (a.pid_population, a.pid_generations)
        result['pid'] = bench_pid(a.pid_scenarios.split(','), pop, gens, a.horizon_s, a.control_dt_s,
                                  seeds=range(1 if a.quick else a.pid_seeds),
                                  seed_initial=not a.pid_random_initial)
    # the issue's layout: top-level keys per optimiser with the camel figures (the
    # same numbers as result['camel'][name]) and that optimiser's PID runs
    for name in ('improved', 'traditional', 'scipy_de'):
        entry = dict(result.get('camel', {}).get(name, {}))
        if 'pid' in result:
            entry['pid'] = {sc: v.get(name) for sc, v in result['pid']['scenarios'].items()}
        if entry:
            result[name] = entry
    from hcs_controller.settings import settings_from_yaml
    law = settings_from_yaml()
    result['meta'] = {'python': sys.version.split()[0], 'numpy': np.__version__,
                      'law_feedforward': {'enabled': law['feedforward_enabled'],
                                          'source': law['feedforward_source']},
                      'time_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}
    write_result(a.out, result, table(result))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
