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
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

from hcs_ga_tuner import camel, improved_ga, traditional_ga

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


def penalised(ev):
    """The tuner's GA objective: J on the sea run, x2 unless accepted (sea run + calm step)."""
    def obj(x):
        s = ev.score(x)
        c = ev.confirm(x)
        return np.where(s.accepted & c.accepted, s.objective, s.objective * 2.0)
    return obj


def final_scores(ev, gains):
    g = np.atleast_2d(gains)
    return ev.score(g), ev.confirm(g)


def bench_pid(scenarios, pop, generations, horizon_s, control_dt_s, seed=0):
    bounds = tuner_bounds()
    b = list(bounds.values())
    budget = pop * (generations + 1)
    out = {'population': pop, 'generations': generations, 'evaluation_budget': budget,
           'horizon_s': horizon_s, 'bounds': bounds, 'seed': seed,
           'ga_params': {n: tuner_ga_params(n) for n in ('improved', 'traditional')},
           'note': 'each candidate costs one sea-run and one calm-step simulation; the budget counts '
                   'candidates; final figures are re-scored with the same model',
           'scenarios': {}}
    for sc in scenarios:
        ev = pid_problem(sc, horizon_s, control_dt_s)
        obj = penalised(ev)
        res = {}
        g0 = [ev.settings['kp'], ev.settings['ki'], ev.settings['kd']]
        res['default_gains'] = _pid_row(final_scores(ev, g0), 0, g0, 1, 0.0)
        for name, mod in (('improved', improved_ga), ('traditional', traditional_ga)):
            t0 = time.perf_counter()
            r = mod.run(obj, b, population_size=pop, max_generations=generations, seed=seed,
                        **tuner_ga_params(name))
            wall = time.perf_counter() - t0
            res[name] = _pid_row(final_scores(ev, r.best_x), 0, r.best_x, r.evaluations, wall)
            res[name]['history'] = [_num(h.best_so_far_value) for h in r.history]
        # DE at the same budget: S = popsize*dim individuals per iteration
        S = de_popsize(pop, 3) * 3
        iters = max(1, budget // S - 1)
        nfev = [0]

        def f(x):
            nfev[0] += x.shape[1]
            return obj(x.T)
        t0 = time.perf_counter()
        r = differential_evolution(f, b, popsize=de_popsize(pop, 3), maxiter=iters, seed=seed, tol=0.0,
                                   atol=0.0, polish=False, vectorized=True, updating='deferred')
        wall = time.perf_counter() - t0
        res['scipy_de'] = _pid_row(final_scores(ev, r.x), 0, r.x, nfev[0], wall)
        out['scenarios'][sc] = res
    return out


def _pid_row(sc, k, gains, evals, wall):
    """Figures of the best gains: J and RMS error on the sea run; overshoot and settling
    time (2 % band) of the calm-sea step response (the acceptance test), plus the sea
    run's own 'overshoot' (crossing of the set point by the compensation residual)."""
    s, c = sc
    return {'objective': _num(s.objective[k]), 'kp': float(gains[0]), 'ki': float(gains[1]),
            'kd': float(gains[2]), 'overshoot_fraction': _num(c.overshoot_fraction[k]),
            'settling_time_s': _num(c.settling_time_s[k]), 'rms_error_mps': _num(s.rms_error[k]),
            'sea_run_overshoot_fraction': _num(s.overshoot_fraction[k]),
            'accepted': bool(s.accepted[k] and c.accepted[k]), 'evaluations': int(evals), 'wall_s': wall}


def bench_throughput(scenario, pop, horizon_s, control_dt_s, repeats=2):
    ev = pid_problem(scenario, horizon_s, control_dt_s)
    rng = np.random.default_rng(0)
    b = np.array(list(tuner_bounds().values()))
    x = b[:, 0] + rng.random((pop, 3)) * (b[:, 1] - b[:, 0])

    def best_of(rows):
        w = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            ev(rows)
            w.append(time.perf_counter() - t0)
        return min(w)
    t_pop = best_of(x)
    t_one = best_of(x[:1])
    return {'scenario': scenario, 'population': pop, 'horizon_s': horizon_s, 'control_dt_s': control_dt_s,
            'population_wall_s': t_pop, 'single_plant_wall_s': t_one,
            'speedup_vs_serial': (pop * t_one) / t_pop, 'target_wall_s': 1.0,
            'evaluations_per_s': pop / t_pop, 'cpu_affinity': sorted(os.sched_getaffinity(0))}


def table(result):
    lines = ['six-hump camel back (population %d, %d seeds, success = within 1e-3 of -1.0316 in <= %d gen.)'
             % (POP, result['camel']['improved']['runs'], MAX_GEN),
             f"{'optimiser':<12} {'median gen':>10} {'p90 gen':>8} {'median evals':>12} {'success':>8} "
             f"{'<=10 gen':>8}"]
    for k in ('improved', 'traditional', 'scipy_de'):
        r = result['camel'][k]
        fmt = lambda v: '-' if v is None else f'{v:g}'  # noqa: E731
        lines.append(f"{k:<12} {fmt(r['median_generations']):>10} {fmt(r['p90_generations']):>8} "
                     f"{fmt(r['median_evaluations']):>12} {r['success_rate']:>8.2f} {r['within_10_generations']:>8.2f}")
    if 'pid' in result:
        p = result['pid']
        lines.append('')
        lines.append(f"PID tuning, budget {p['evaluation_budget']} evaluations each, horizon {p['horizon_s']} s")
        lines.append(f"{'scenario':<12} {'optimiser':<14} {'J':>9} {'overshoot %':>11} {'settle s':>9} "
                     f"{'rms e m/s':>10} {'kp':>7} {'ki':>7} {'kd':>7} {'ok':>3}")
        for sc, rows in p['scenarios'].items():
            for k, r in rows.items():
                f = lambda v, spec: '-' if v is None else format(v, spec)  # noqa: E731
                lines.append(f"{sc:<12} {k:<14} {f(r['objective'], '.4g'):>9} "
                             f"{f(None if r['overshoot_fraction'] is None else 100 * r['overshoot_fraction'], '.2f'):>11} "
                             f"{f(r['settling_time_s'], '.2f'):>9} {f(r['rms_error_mps'], '.4f'):>10} "
                             f"{r['kp']:>7.3g} {r['ki']:>7.3g} {r['kd']:>7.3g} {'y' if r['accepted'] else 'n':>3}")
    if 'throughput' in result:
        t = result['throughput']
        lines.append('')
        lines.append(f"throughput: population {t['population']} x {t['horizon_s']} s horizon: "
                     f"{t['population_wall_s']:.3f} s wall (target <= {t['target_wall_s']} s); "
                     f"1 plant: {t['single_plant_wall_s']:.3f} s -> {t['speedup_vs_serial']:.1f}x vs serial")
    return '\n'.join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seeds', type=int, default=100)
    ap.add_argument('--quick', action='store_true', help='short run for development (10 seeds, small PID budget)')
    ap.add_argument('--pid-population', type=int, default=20)
    ap.add_argument('--pid-generations', type=int, default=10)
    ap.add_argument('--horizon-s', type=float, default=30.0)
    ap.add_argument('--control-dt-s', type=float, default=0.005)
    ap.add_argument('--no-pid', action='store_true')
    ap.add_argument('--out', type=Path, default=OUT)
    a = ap.parse_args(argv)
    seeds = range(10 if a.quick else a.seeds)
    result = {'camel': bench_camel(seeds)}
    if not a.no_pid:
        pop, gens = (8, 3) if a.quick else (a.pid_population, a.pid_generations)
        result['throughput'] = bench_throughput('paper_case1', 50, a.horizon_s, a.control_dt_s,
                                                repeats=1 if a.quick else 2)
        result['pid'] = bench_pid(['paper_case1', 'paper_case2'], pop, gens, a.horizon_s, a.control_dt_s)
    result['meta'] = {'python': sys.version.split()[0], 'numpy': np.__version__,
                      'time_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=2))
    print(table(result))
    print(f'\nwrote {a.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
