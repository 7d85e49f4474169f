#!/usr/bin/env python3
"""Plant-core benchmark: speed of the batch plant and its accuracy against solve_ivp.

  ./scripts/bench.sh plant [--quick]        (or: . scripts/env.sh; python scripts/bench/plant.py)

Measured in one run (the machine is shared: the numpy baseline below, a 64-element
multiply, is measured in the same run so the figures can be compared across loads):
  rtf_single          simulated s per wall s, one plant, offline: 60 s of paper_case1 at
                      5 ms steps with the sensors read every step (closed-loop use)
  rtf_single_1khz     the same at the node's 1 kHz physics sub-steps
  ga_pop50_30s_wall_s 50 plants x 30 s closed loop (local PI law), target <= 1 s
  batch64_60s_wall_s  64 plants x 60 s closed loop, target <= 3 s
  solve_ivp_ratio     one plant, 60 s, spool command held over 50 ms segments: wall
                      time of scipy solve_ivp (Radau, rtol 1e-8) / wall time of ours;
                      with the max deviation of the two trajectories (payload z,
                      relative velocity, rope speed, load pressure)
Writes runs/bench/plant.json and prints a table.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from hcs_plant_sim.closed_loop import run_closed_loop
from hcs_plant_sim.plant import BatchPlant
from hcs_plant_sim.reference import make_rhs, state_vector
from hcs_plant_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / 'runs' / 'bench' / 'plant.json'
# the plant tests' local PI law and run figures (the benchmark does not depend on hcs_controller)
sys.path.insert(0, str(ROOT / 'src' / 'hcs_plant_sim' / 'test'))
from plant_test_helpers import PiLaw, figures  # noqa: E402


def baseline_op_ns(reps=50000):
    a, b = np.ones(64), np.ones(64)
    t0 = time.perf_counter()
    for _ in range(reps):
        a * b
    return (time.perf_counter() - t0) / reps * 1e9


def rtf_single(sc, dur, h):
    pl = BatchPlant(None, sc, n=1, max_step_s=h)
    pl.set_brake(False)
    steps = int(round(dur / 0.005))
    t0 = time.perf_counter()
    for i in range(steps):
        pl.sensors()
        pl.step(0.2 * np.sin(0.005 * i), 0.005)
    return dur / (time.perf_counter() - t0)


def controller_law(sc, n):
    """hcs_controller's HeaveControlLaw (config/controller.yaml) when importable."""
    try:
        from hcs_controller.law import HeaveControlLaw
        from hcs_controller.settings import settings_from_yaml
    except Exception:  # noqa: BLE001 - optional
        return None
    st = dict(settings_from_yaml(ROOT / 'config' / 'controller.yaml'))
    st['setpoint_mps'] = sc.setpoint_mps
    return HeaveControlLaw(st, n=n)


def closed_loop_wall(sc, n, dur, law=None):
    law = law or PiLaw(0.3, 0.3, n, sc.setpoint_mps, sc.setpoint_ramp_mps2)
    t0 = time.perf_counter()
    r = run_closed_loop(sc, law, n, duration_s=dur)
    wall = time.perf_counter() - t0
    assert np.isfinite(r.truth['payload_z_m']).all()
    return wall


def command(t):
    # a 50 ms staircase, inside the spool end stops (the ODE form has no stops)
    return 0.25 * np.sin(0.7 * t) + 0.1 * np.sin(3.1 * t)


def ivp_compare(sc, dur, seg=0.05):
    keys = ('payload_z', 'relative_velocity', 'rope_speed', 'load_pressure')

    def sample(pl):
        tr = pl.truth()
        return np.array([tr['payload_z_m'][0], tr['relative_velocity_mps'][0],
                         tr['rope_speed_mps'][0], tr['load_pressure_pa'][0]])
    n_seg = int(round(dur / seg))
    ours = BatchPlant(None, sc, n=1, max_step_s=0.005)
    ours.set_brake(False)
    ref = BatchPlant(None, sc, n=1, max_step_s=0.005)
    ref.set_brake(False)
    y = state_vector(ref)
    rhs = make_rhs(ref)
    a_ours, a_ref = [], []
    t0 = time.perf_counter()
    for i in range(n_seg):
        ours.step(command(i * seg), seg)
        a_ours.append(sample(ours))
    wall_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    scale = np.abs(y) + 1e-3
    for i in range(n_seg):
        c = command(i * seg)
        sol = solve_ivp(lambda t, yy: rhs(t, yy, c), (i * seg, (i + 1) * seg), y, method='Radau',
                        rtol=1e-8, atol=1e-9 * scale)
        y = sol.y[:, -1]
        ref.set_state({'P': y[0:3, None], 'V': y[3:6, None], 'L': y[6:7], 'u': y[7:8], 'p': y[8:9],
                       'xs': y[9:10], 'vs': y[10:11], 'vg': y[11:12],
                       'ps': [ref.p0 * (ref.v0 / y[11]) ** ref.n_poly], 't_s': (i + 1) * seg})
        a_ref.append(sample(ref))
    wall_ref = time.perf_counter() - t0
    dev = np.max(np.abs(np.array(a_ours) - np.array(a_ref)), axis=0)
    rng = np.ptp(np.array(a_ref), axis=0)
    return wall_ref / wall_ours, wall_ours, wall_ref, dict(zip(keys, dev.tolist())), dict(zip(keys, rng.tolist()))


def convergence(names, dur):
    """Scenario figures at physics steps 5 ms and 2.5 ms (control 5 ms), with the
    controller's own law and config/controller.yaml gains when hcs_controller is
    importable (else the local PI law)."""
    try:
        from hcs_controller.law import HeaveControlLaw
        from hcs_controller.settings import settings_from_yaml
        base = settings_from_yaml(ROOT / 'config' / 'controller.yaml')
        law_name = 'hcs_controller HeaveControlLaw (config/controller.yaml)'
    except Exception:  # noqa: BLE001 - the plant bench must not depend on the controller
        HeaveControlLaw = None
        law_name = 'local PI (kp 0.3, ki 0.3)'
    out = {'law': law_name}
    for name in names:
        sc = load_scenario(name)
        figs = {}
        for h in (0.005, 0.0025):
            if HeaveControlLaw is not None:
                st = dict(base)
                st['setpoint_mps'] = sc.setpoint_mps
                st['setpoint_ramp_mps2'] = sc.setpoint_ramp_mps2
                law = HeaveControlLaw(st, n=1)
            else:
                law = PiLaw(0.3, 0.3, 1, sc.setpoint_mps, sc.setpoint_ramp_mps2)
            figs[h] = figures(run_closed_loop(sc, law, 1, duration_s=dur, max_step_s=h), sc)
        out[name] = {k: {'h5ms': figs[0.005][k], 'h2_5ms': figs[0.0025][k],
                         'rel_change': abs(figs[0.005][k] - figs[0.0025][k]) / abs(figs[0.0025][k])}
                     for k in figs[0.005]}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs (solve_ivp over 10 s)')
    args = ap.parse_args(argv)
    sc = load_scenario('paper_case1')
    base0 = baseline_op_ns()
    res = {
        'rtf_single': rtf_single(sc, 60.0, 0.005),
        'rtf_single_1khz': rtf_single(sc, 20.0 if args.quick else 60.0, 0.001),
        'ga_pop50_30s_wall_s': closed_loop_wall(sc, 50, 30.0),
        'batch64_60s_wall_s': closed_loop_wall(sc, 64, 60.0),
    }
    claw = controller_law(sc, 50)
    if claw is not None:
        res['ga_pop50_30s_wall_s_controller_law'] = closed_loop_wall(sc, 50, 30.0, claw)
    ratio, w_ours, w_ref, dev, rng = ivp_compare(sc, 10.0 if args.quick else 60.0)
    conv = convergence(('paper_case1', 'paper_case2'), 30.0 if args.quick else 60.0)
    base1 = baseline_op_ns()
    res.update({
        'solve_ivp_ratio': ratio, 'solve_ivp_wall_s': w_ref, 'ours_wall_s': w_ours,
        'solve_ivp_duration_s': 10.0 if args.quick else 60.0,
        'solve_ivp_max_deviation': dev, 'solve_ivp_signal_range': rng,
        'baseline_numpy_mul64_ns': 0.5 * (base0 + base1),
        'convergence_halving_step': conv,
        'targets': {'ga_pop50_30s_wall_s': 1.0, 'batch64_60s_wall_s': 3.0},
        'scenario': sc.name, 'python': platform.python_version(),
        'date_utc': _dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds'),
    })
    try:
        import os
        res['load_average'] = os.getloadavg()[0]
    except OSError:
        pass
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(res, indent=2) + '\n')
    rows = [
        ('rtf_single (5 ms, sensors each step)', f"{res['rtf_single']:.1f} x real time", ''),
        ('rtf_single_1khz (node sub-steps)', f"{res['rtf_single_1khz']:.1f} x real time", '>= 1'),
        ('ga_pop50_30s_wall_s', f"{res['ga_pop50_30s_wall_s']:.2f} s", '<= 1.0'),
        ('batch64_60s_wall_s', f"{res['batch64_60s_wall_s']:.2f} s", '<= 3.0'),
        ('ga_pop50_30s with HeaveControlLaw', f"{res.get('ga_pop50_30s_wall_s_controller_law', float('nan')):.2f} s",
         '<= 1.0'),
        ('solve_ivp_ratio (Radau / ours)', f"{ratio:.1f} x  ({w_ref:.2f} s / {w_ours:.3f} s)", ''),
    ]
    rows += [(f'  max deviation {k}', f'{v:.3g}', f'range {rng[k]:.3g}') for k, v in dev.items()]
    rows.append((f"convergence law: {conv['law']}", '', ''))
    for name in ('paper_case1', 'paper_case2'):
        for k, v in conv[name].items():
            rows.append((f'  {name} {k} 5 / 2.5 ms', f"{v['h5ms']:.5g} / {v['h2_5ms']:.5g}",
                         f"change {100 * v['rel_change']:.3f} % (< 0.5 %)"))
    rows.append(('baseline numpy mul (64,)', f"{res['baseline_numpy_mul64_ns']:.0f} ns", 'same run'))
    if 'load_average' in res:
        rows.append(('load average (1 min)', f"{res['load_average']:.2f}", f'{__import__("os").cpu_count()} cpus'))
    w = max(len(r[0]) for r in rows)
    print(f"{'figure':<{w}}  {'measured':<34}  target/ref")
    for r in rows:
        print(f'{r[0]:<{w}}  {r[1]:<34}  {r[2]}')
    print(f'wrote {OUT}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
