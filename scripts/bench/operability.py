#!/usr/bin/env python3
"""Operability campaign wall time: a grid of batch-core runs on a 2-worker Dask
LocalCluster (127.0.0.1) beside the same grid run serially in this process, measured
in the same run (the serial run is the baseline).

  ./scripts/bench.sh operability [--hs 0.5:3:6] [--tp 5:10:6] [--duration 180] [--workers 2]

Writes runs/bench/operability.json and the envelope (runs/operability/envelope.json, .png).
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_output import write_result  # noqa: E402

from hcs_sim_tools import operability as O  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--hs', default='0.5:3.0:6')
    ap.add_argument('--tp', default='5:10:6')
    ap.add_argument('--heading', default='0')
    ap.add_argument('--duration', type=float, default=180.0)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--out', default=str(ROOT / 'runs' / 'bench' / 'operability.json'))
    a = ap.parse_args()
    grid = O.Grid(O.parse_axis(a.hs, 'hs_m'), O.parse_axis(a.tp, 'tp_s'), O.parse_axis(a.heading, 'heading_deg'))
    grid.validate()
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    par = O.run_campaign(grid, duration_s=a.duration, n_workers=a.workers)
    cluster_total = time.perf_counter() - t0
    ser = O.run_serial(grid, duration_s=a.duration)
    s = O.speedup_summary(par, ser)
    O.write_envelope(par, ROOT / 'runs' / 'operability')
    per_run = [c['run_wall_s'] for c in ser['cells']]
    result = {
        'date_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
        'machine': {'host': platform.node(), 'cpus': os.cpu_count(), 'python': platform.python_version(),
                    'numpy': np.__version__, 'load_average': [round(x, 2) for x in load0],
                    'note': 'shared machine: 2 cores, several agents running'},
        'grid': f'{len(grid.hs_m)} Hs x {len(grid.tp_s)} Tp x {len(grid.heading_deg)} heading',
        'cells': len(grid.cells()),
        'run_duration_s': a.duration,
        'workers': a.workers,
        'dask_wall_s': round(s['parallel_wall_s'], 2),
        'dask_wall_with_cluster_start_s': round(cluster_total, 2),
        'baseline_serial_wall_s': round(s['serial_wall_s'], 2),
        'speedup': round(s['speedup'], 3),
        'serial_per_run_s_median': round(float(np.median(per_run)), 2),
        'missing_cells': len(par['missing']),
        'operable_cells': sum(c['operable'] for c in par['cells']),
        'max_ratio_difference_dask_vs_serial': s['max_ratio_difference'],
        'baseline': 'the same grid run serially in the same process, same run',
    }
    table = (f"operability {result['grid']}, {a.duration:g} s runs\n"
             f"  dask, {a.workers} local workers: {result['dask_wall_s']:8.1f} s "
             f"({result['dask_wall_with_cluster_start_s']:.1f} s with the cluster start)\n"
             f"  serial, one process:       {result['baseline_serial_wall_s']:8.1f} s  (baseline)\n"
             f"  speed-up {result['speedup']:.2f}x; {result['operable_cells']}/{result['cells']} operable; "
             f"{result['missing_cells']} missing")
    write_result(Path(a.out), result, table)
    return 0


if __name__ == '__main__':
    sys.exit(main())
