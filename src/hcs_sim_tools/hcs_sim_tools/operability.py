"""Operability campaigns: the closed loop of the configured controller (HeaveControlLaw
with config/controller.yaml, via hcs_sim_tools.evaluation) over a grid of JONSWAP seas
(Hs, Tp, heading), one batch-core run per cell, on a Dask cluster. ROS-free.

    grid = Grid(hs_m=(0.5, 1.0), tp_s=(6.0, 8.0), heading_deg=(0.0,))
    grid.validate()                       # ValueError naming the axis or the cell
    env = run_campaign(grid, duration_s=180.0)            # a LocalCluster on 127.0.0.1
    write_envelope(env, Path('runs/operability'))         # envelope.json + envelope.png

Why Dask (distributed) and not Ray: pure Python wheels that fit this venv, no daemon
or object store of its own; a LocalCluster binds 127.0.0.1 (scheduler, workers, no
dashboard), and the same code runs on an existing cluster by its scheduler address.

Per cell (figures over the compensating window, metrics.compensating_window):
  compensation_ratio            metrics.compensation_ratio
  rms_relative_velocity_mps     RMS of (relative velocity - set point): the payload's
  max_relative_velocity_mps     motion against the deck the landing sees, and its maximum
  rope_tension_min_n / _max_n   rope tension extremes
  saturated_fraction            share of the time at full spool (evaluation.SATURATED)
  slack_events                  number of times the rope went slack (rising edges)
  operable                      ratio >= limits.min_compensation_ratio, max relative
                                velocity <= limits.max_relative_velocity_mps, no slack

Heading (0 deg = head seas, the RAOs of config/plant.yaml; 90 = beam seas): a
long-crested sea from heading b excites the longitudinal DOFs (surge, pitch) with
|cos b| of their head-sea RAO gain, the transverse DOFs (sway, roll) with
|cos b| g_head + |sin b| g_beam, g_beam = BEAM_GAIN_FACTOR g_head (assumption: a
beam sea rolls a ship ~4x a head sea), heave unchanged; the target vessel's wave phase
lag (its distance along the wave direction) scales with cos b. A simplification of
directional RAOs, stated here and in the envelope's metadata.

Bad input: an empty axis, Hs or Tp out of HS_RANGE_M / TP_RANGE_S, or a sea steeper
than breaking (Hs / L > 1/7, L = g Tp^2 / 2 pi, deep water) is refused naming the cell.
A worker that dies loses only its cells: each is submitted again once, then reported
in `missing`. The envelope file is written to a temporary file and renamed.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

G_MPS2 = 9.81
HS_RANGE_M = (0.05, 16.0)        # significant wave heights a campaign accepts
TP_RANGE_S = (2.0, 25.0)         # peak periods a campaign accepts
BREAKING_STEEPNESS = 1.0 / 7.0   # Hs / L beyond which a sea breaks (Stokes limit, deep water)
BEAM_GAIN_FACTOR = 4.0           # transverse RAO gain in beam seas / in head seas (assumption)
LONGITUDINAL = ('surge', 'pitch')
TRANSVERSE = ('sway', 'roll')
DEFAULT_SCENARIO = 'jonswap_ss4'
FIGURE_KEYS = ('compensation_ratio', 'rms_relative_velocity_mps', 'max_relative_velocity_mps',
               'rope_tension_min_n', 'rope_tension_max_n', 'saturated_fraction', 'slack_events')


@dataclass(frozen=True)
class Limits:
    """What makes a cell operable (the envelope's contour is drawn at min_compensation_ratio)."""
    min_compensation_ratio: float = 0.9
    max_relative_velocity_mps: float = 0.5
    allow_slack: bool = False


@dataclass(frozen=True)
class Cell:
    hs_m: float
    tp_s: float
    heading_deg: float

    @property
    def key(self) -> str:
        return f'hs{self.hs_m:g}-tp{self.tp_s:g}-hd{self.heading_deg:g}'

    def __str__(self) -> str:
        return f'cell (Hs {self.hs_m:g} m, Tp {self.tp_s:g} s, heading {self.heading_deg:g} deg)'


def wavelength_m(tp_s: float) -> float:
    """Deep-water wave length at the peak period: L = g Tp^2 / (2 pi)."""
    return G_MPS2 * tp_s ** 2 / (2.0 * math.pi)


def check_cell(cell: Cell) -> None:
    """ValueError naming the cell when its sea is unphysical."""
    lo, hi = HS_RANGE_M
    if not (math.isfinite(cell.hs_m) and lo <= cell.hs_m <= hi):
        raise ValueError(f'{cell}: Hs {cell.hs_m:g} m out of range [{lo:g}, {hi:g}] m')
    lo, hi = TP_RANGE_S
    if not (math.isfinite(cell.tp_s) and lo <= cell.tp_s <= hi):
        raise ValueError(f'{cell}: Tp {cell.tp_s:g} s out of range [{lo:g}, {hi:g}] s')
    if not (math.isfinite(cell.heading_deg) and -360.0 <= cell.heading_deg <= 360.0):
        raise ValueError(f'{cell}: heading {cell.heading_deg:g} deg out of range [-360, 360] deg')
    steep = cell.hs_m / wavelength_m(cell.tp_s)
    if steep > BREAKING_STEEPNESS:
        raise ValueError(f'{cell}: steepness Hs/L = {steep:.3f} (L = g Tp^2/2pi = '
                         f'{wavelength_m(cell.tp_s):.1f} m) beyond breaking 1/7 = {BREAKING_STEEPNESS:.3f}')


@dataclass(frozen=True)
class Grid:
    hs_m: tuple
    tp_s: tuple
    heading_deg: tuple = (0.0,)

    def validate(self) -> None:
        for name in ('hs_m', 'tp_s', 'heading_deg'):
            axis = getattr(self, name)
            if len(axis) == 0:
                raise ValueError(f'grid axis {name} is empty: give at least one value')
            if len(set(axis)) != len(axis):
                raise ValueError(f'grid axis {name} repeats a value: {list(axis)}')
        for c in self.cells():
            check_cell(c)

    def cells(self) -> list[Cell]:
        return [Cell(float(h), float(t), float(d)) for d in self.heading_deg
                for h in self.hs_m for t in self.tp_s]

    def as_dict(self) -> dict:
        return {k: [float(v) for v in getattr(self, k)] for k in ('hs_m', 'tp_s', 'heading_deg')}


def parse_axis(text: str, name: str) -> tuple:
    """'0.5,1,2' or 'START:STOP:N' (N values, both ends included); ValueError naming the axis."""
    text = (text or '').strip()
    if not text:
        return ()
    try:
        if ':' in text:
            a, b, n = text.split(':')
            n = int(n)
            if n < 1:
                raise ValueError('N must be >= 1')
            return tuple(float(v) for v in np.round(np.linspace(float(a), float(b), n), 6))
        return tuple(float(v) for v in text.split(',') if v.strip())
    except ValueError as exc:
        raise ValueError(f"grid axis {name}: cannot read {text!r} ('a,b,c' or 'start:stop:n'): {exc}") from None


# ---------------------------------------------------------------- one cell

def cell_scenario(base, cell: Cell, duration_s: float):
    """The base scenario with the cell's JONSWAP sea and heading (module doc), as a new
    Scenario (the base is not changed)."""
    from hcs_plant_sim.params import load_plant_params
    plant = load_plant_params()
    b = math.radians(cell.heading_deg)
    cb, sb = abs(math.cos(b)), abs(math.sin(b))
    vessels: dict = {}
    for short, key in (('crane', 'crane_vessel'), ('target', 'target_vessel')):
        over = {}
        for dof in LONGITUDINAL:
            g = float(plant[key][dof]['gain'])
            over[dof] = {'gain': g * cb}
        for dof in TRANSVERSE:
            g = float(plant[key][dof]['gain'])
            over[dof] = {'gain': g * cb + BEAM_GAIN_FACTOR * g * sb}
        # the base scenario's own overrides win over the heading's
        for dof, vals in (base.vessels or {}).get(short, {}).items():
            over.setdefault(dof, {}).update(vals)
        vessels[short] = over
    po = dict(base.plant_overrides or {})
    tv = dict(po.get('target_vessel') or {})
    lag = float(tv.get('wave_phase_lag_rad', plant['target_vessel']['wave_phase_lag_rad']))
    tv['wave_phase_lag_rad'] = lag * math.cos(b)
    po['target_vessel'] = tv
    sea = {**base.sea, 'type': 'jonswap', 'preset': '', 'hs_m': float(cell.hs_m), 'tp_s': float(cell.tp_s),
           'omega_min_radps': None, 'omega_max_radps': None}
    sea.setdefault('gamma', 3.3)
    sea.setdefault('n_components', 128)
    return dataclasses.replace(base, name=f'{base.name}@{cell.key}', sea=sea, vessels=vessels,
                               plant_overrides=po, duration_s=float(duration_s))


def cell_figures(result) -> dict:
    """FIGURE_KEYS of one closed-loop run (plant 0), floats."""
    from hcs_common import metrics as M
    from hcs_sim_tools.evaluation import SATURATED
    t = result.t_s
    comp = result.compensating[0]
    win = M.compensating_window(t, comp)
    if not win.any():
        win = comp if comp.any() else np.ones_like(comp)
    rel = result.relative_velocity_mps[0]
    sp = result.setpoint_mps[0]
    err = rel[win] - sp[win]
    tension = result.rope_tension_n[0][win]
    slack = np.asarray(result.rope_slack[0][win], dtype=bool)
    edges = int(slack[0]) + int(np.count_nonzero(slack[1:] & ~slack[:-1])) if slack.size else 0
    ratio = M.compensation_ratio(rel[win], sp[win], result.crane_tip_vz_mps[0][win],
                                 result.target_deck_vz_mps[0][win])
    return {
        'compensation_ratio': float(np.asarray(ratio).reshape(-1)[0]),
        'rms_relative_velocity_mps': float(np.sqrt(np.mean(err ** 2))),
        'max_relative_velocity_mps': float(np.max(np.abs(err))),
        'rope_tension_min_n': float(np.min(tension)),
        'rope_tension_max_n': float(np.max(tension)),
        'saturated_fraction': float(np.mean(np.abs(result.output[0][win]) >= SATURATED)),
        'slack_events': edges,
    }


def run_cell(cell: Cell, scenario: str = DEFAULT_SCENARIO, duration_s: float = 180.0,
             settings: dict | None = None, gains=None) -> dict:
    """One cell on the batch core: the configured controller (`settings` / `gains`
    override config/controller.yaml) on the cell's sea. Returns the cell's figures."""
    from hcs_plant_sim.scenario import load_scenario
    from hcs_sim_tools import evaluation
    check_cell(cell)
    sc = cell_scenario(load_scenario(scenario), cell, duration_s)
    t0 = time.perf_counter()
    res = evaluation.run(sc, settings, gains, duration_s=duration_s)
    out = cell_figures(res)
    out['run_wall_s'] = time.perf_counter() - t0
    return out


def operable(fig: dict, limits: Limits) -> bool:
    return bool(fig['compensation_ratio'] >= limits.min_compensation_ratio
                and fig['max_relative_velocity_mps'] <= limits.max_relative_velocity_mps
                and (limits.allow_slack or fig['slack_events'] == 0))


# ---------------------------------------------------------------- the campaign

def local_cluster(n_workers: int = 2):
    """A LocalCluster on 127.0.0.1 only (scheduler and workers), no dashboard, one thread
    per worker process. A task whose worker dies is not resubmitted by the scheduler
    (allowed-failures 0): run_campaign resubmits it once itself. A worker is handed one
    cell at a time (worker-saturation 1.0), so a worker that dies takes only the cell it
    was running with it."""
    import dask
    from distributed import LocalCluster
    with dask.config.set({'distributed.scheduler.allowed-failures': 0,
                          'distributed.scheduler.worker-saturation': 1.0}):
        return LocalCluster(host='127.0.0.1', dashboard_address=None, n_workers=n_workers,
                            threads_per_worker=1, processes=True, protocol='tcp://')


class _Progress:
    """tqdm if installed, else a one-line text bar on stderr."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.enabled = total, 0, enabled
        self._bar = None
        if enabled:
            try:
                from tqdm import tqdm
                self._bar = tqdm(total=total, unit='cell', file=sys.stderr)
            except ImportError:
                self._bar = None

    def update(self, note: str = ''):
        self.done += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(1)
            return
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} {note[:40]:<40}")
        sys.stderr.flush()

    def close(self):
        if self._bar is not None:
            self._bar.close()
        elif self.enabled:
            sys.stderr.write('\n')


def run_campaign(grid: Grid, *, scenario: str = DEFAULT_SCENARIO, duration_s: float = 180.0,
                 settings: dict | None = None, gains=None, limits: Limits = Limits(),
                 scheduler: str | None = None, n_workers: int = 2, client=None,
                 progress: bool = True, cell_fn: Callable = run_cell, retries: int = 1) -> dict:
    """The envelope of `grid`: every cell run once on a Dask cluster (`client`, else
    the scheduler at `scheduler`, else a local_cluster of n_workers). A cell whose task
    fails (its worker died, or it raised) is submitted again up to `retries` times, then
    listed in `missing` with its error."""
    grid.validate()
    from distributed import Client, as_completed
    own_cluster = None
    if client is None:
        if scheduler:
            client = Client(scheduler)
        else:
            own_cluster = local_cluster(n_workers)
            client = Client(own_cluster)
        own_client = True
    else:
        own_client = False
    t0 = time.perf_counter()
    results: dict[str, dict] = {}
    missing: list[dict] = []
    attempts: dict[str, int] = {}
    try:
        cells = {c.key: c for c in grid.cells()}
        futures = {}
        submitted = []
        for key, c in cells.items():
            f = client.submit(cell_fn, c, scenario, duration_s, settings, gains, key=f'cell-{key}-0', pure=False)
            futures[f.key] = key
            submitted.append(f)
            attempts[key] = 0
        bar = _Progress(len(cells), progress)
        pending = as_completed(submitted)
        for fut in pending:
            key = futures[fut.key]
            try:
                # a result still held by a worker that died since is lost with it: the
                # cell is then one of that worker's cells and is submitted again
                results[key] = fut.result()
                bar.update(key)
                continue
            except Exception as exc:  # noqa: BLE001 - every task failure is reported per cell
                err = exc
            fut.release()
            if attempts[key] < retries:
                attempts[key] += 1
                f2 = client.submit(cell_fn, cells[key], scenario, duration_s, settings, gains,
                                   key=f'cell-{key}-{attempts[key]}', pure=False)
                futures[f2.key] = key
                pending.add(f2)
            else:
                missing.append({'cell': key, **dataclasses.asdict(cells[key]),
                                'attempts': attempts[key] + 1, 'error': f'{type(err).__name__}: {err}'})
                bar.update(f'{key} missing')
        bar.close()
        n_workers_seen = len(client.scheduler_info().get('workers', {}))
        address = client.scheduler.address
    finally:
        if own_client:
            client.close()
        if own_cluster is not None:
            own_cluster.close()
    wall = time.perf_counter() - t0
    return envelope_dict(grid, results, missing, limits, scenario=scenario, duration_s=duration_s,
                         wall_s=wall, engine={'kind': 'dask', 'scheduler': address,
                                              'workers': n_workers_seen},
                         retried={k: v for k, v in attempts.items() if v})


def run_serial(grid: Grid, *, scenario: str = DEFAULT_SCENARIO, duration_s: float = 180.0,
               settings: dict | None = None, gains=None, limits: Limits = Limits(),
               progress: bool = True) -> dict:
    """The same campaign in this process, one cell after the other (the baseline)."""
    grid.validate()
    t0 = time.perf_counter()
    bar = _Progress(len(grid.cells()), progress)
    results = {}
    for c in grid.cells():
        results[c.key] = run_cell(c, scenario, duration_s, settings, gains)
        bar.update(c.key)
    bar.close()
    return envelope_dict(grid, results, [], limits, scenario=scenario, duration_s=duration_s,
                         wall_s=time.perf_counter() - t0, engine={'kind': 'serial', 'workers': 1})


def envelope_dict(grid: Grid, results: dict, missing: list, limits: Limits, *, scenario: str,
                  duration_s: float, wall_s: float, engine: dict, retried: dict | None = None) -> dict:
    cells = []
    for c in grid.cells():
        fig = results.get(c.key)
        if fig is None:
            continue
        cells.append({'cell': c.key, **dataclasses.asdict(c), **fig, 'operable': operable(fig, limits)})
    return {
        'kind': 'hcs_operability_envelope',
        'date_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
        'scenario': scenario,
        'duration_s': float(duration_s),
        'controller': 'HeaveControlLaw, config/controller.yaml',
        'grid': grid.as_dict(),
        'limits': dataclasses.asdict(limits),
        'heading_model': (f'longitudinal RAO gains x |cos b|, transverse x (|cos b| + '
                          f'{BEAM_GAIN_FACTOR:g} |sin b|), target phase lag x cos b'),
        'engine': engine,
        'wall_time_s': float(wall_s),
        'cells': cells,
        'missing': missing,
        'retried': retried or {},
    }


# ---------------------------------------------------------------- outputs

def write_json_atomic(path: Path, data: dict) -> Path:
    """JSON to a temporary file next to `path`, fsynced, then renamed over it: a reader
    sees the old file or the new one, never a half-written one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp', dir=path.parent)
    try:
        with os.fdopen(fd, 'w') as f:
            json.dump(data, f, indent=2, allow_nan=True)
            f.write('\n')
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def grid_array(env: dict, key: str, heading_deg: float) -> np.ndarray:
    """(len(hs), len(tp)) array of figure `key` at one heading (NaN where missing)."""
    hs, tp = env['grid']['hs_m'], env['grid']['tp_s']
    a = np.full((len(hs), len(tp)), np.nan)
    for c in env['cells']:
        if c['heading_deg'] == heading_deg:
            a[hs.index(c['hs_m']), tp.index(c['tp_s'])] = float(c[key])
    return a


def plot_heatmap(env: dict, path: Path) -> Path:
    """Compensation ratio over Tp (x) and Hs (y), one panel per heading, with the contour
    at the limit and the non-operable cells hatched. Written atomically."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    hs, tp, hd = env['grid']['hs_m'], env['grid']['tp_s'], env['grid']['heading_deg']
    limit = env['limits']['min_compensation_ratio']
    fig, axes = plt.subplots(1, len(hd), figsize=(5.2 * len(hd), 4.4), squeeze=False)
    for ax, h in zip(axes[0], hd):
        a = grid_array(env, 'compensation_ratio', h)
        ok = grid_array(env, 'operable', h)
        im = ax.pcolormesh(tp, hs, a, shading='nearest', cmap='RdYlGn', vmin=min(0.5, np.nanmin(a) if np.isfinite(a).any() else 0.5), vmax=1.0)
        if len(hs) > 1 and len(tp) > 1 and np.isfinite(a).any() and np.nanmin(a) < limit < np.nanmax(a):
            cs = ax.contour(tp, hs, a, levels=[limit], colors='k', linewidths=2)
            ax.clabel(cs, fmt=f'ratio {limit:g}')
        for i, hv in enumerate(hs):
            for j, tv in enumerate(tp):
                if np.isnan(a[i, j]):
                    ax.text(tv, hv, 'missing', ha='center', va='center', fontsize=7)
                else:
                    ax.text(tv, hv, f"{a[i, j]:.3f}{'' if ok[i, j] else ' x'}", ha='center',
                            va='center', fontsize=7)
        ax.set_xlabel('Tp [s]')
        ax.set_ylabel('Hs [m]')
        ax.set_title(f'heading {h:g} deg')
        fig.colorbar(im, ax=ax, label='compensation ratio')
    fig.suptitle(f"Operability, {env['scenario']} {env['duration_s']:g} s runs "
                 f"(x: not operable; contour: ratio {limit:g})", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.stem}.tmp.png')
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def write_envelope(env: dict, out_dir: Path) -> tuple[Path, Path]:
    out_dir = Path(out_dir)
    return (write_json_atomic(out_dir / 'envelope.json', env), plot_heatmap(env, out_dir / 'envelope.png'))


def speedup_summary(parallel: dict, serial: dict) -> dict:
    """Wall times of the same grid on the cluster and serially, and whether the two
    agree cell by cell (same seas, same law: the figures must be equal)."""
    diff = 0.0
    par = {c['cell']: c for c in parallel['cells']}
    for c in serial['cells']:
        p = par.get(c['cell'])
        if p is not None:
            diff = max(diff, abs(p['compensation_ratio'] - c['compensation_ratio']))
    return {'parallel_wall_s': parallel['wall_time_s'], 'serial_wall_s': serial['wall_time_s'],
            'speedup': serial['wall_time_s'] / parallel['wall_time_s'] if parallel['wall_time_s'] else None,
            'workers': parallel['engine'].get('workers'), 'cells': len(serial['cells']),
            'max_ratio_difference': diff}


# ---------------------------------------------------------------- command line

def main(argv: Sequence[str] | None = None) -> int:
    import argparse
    ap = argparse.ArgumentParser(
        prog='operability.sh', description='Operability envelope of the configured controller over a '
        'JONSWAP grid (Hs x Tp x heading) on the batch core, on a Dask cluster.')
    ap.add_argument('--hs', default='0.5:3.0:6', help="Hs axis [m]: 'a,b,c' or 'start:stop:n' (default 0.5:3.0:6)")
    ap.add_argument('--tp', default='5:10:6', help='Tp axis [s] (default 5:10:6)')
    ap.add_argument('--heading', default='0', help='heading axis [deg], 0 = head seas (default 0)')
    ap.add_argument('--duration', type=float, default=180.0, help='seconds per run (default 180)')
    ap.add_argument('--scenario', default=DEFAULT_SCENARIO,
                    help=f'base scenario (payload, rope, set point, timeline; default {DEFAULT_SCENARIO})')
    ap.add_argument('--gains', default='', help="kp,ki,kd instead of config/controller.yaml's (a tuned set)")
    ap.add_argument('--min-ratio', type=float, default=Limits.min_compensation_ratio,
                    help='compensation ratio limit (the contour)')
    ap.add_argument('--max-rel-vel', type=float, default=Limits.max_relative_velocity_mps,
                    help='largest relative velocity error the landing allows [m/s]')
    ap.add_argument('--scheduler', default='', help='address of an existing Dask scheduler '
                    '(default: a LocalCluster on 127.0.0.1)')
    ap.add_argument('--workers', type=int, default=2, help='local workers (default 2)')
    ap.add_argument('--out', default='runs/operability', help='output folder (default runs/operability)')
    ap.add_argument('--compare-serial', action='store_true',
                    help='also run the grid serially in this process and print both wall times')
    ap.add_argument('--no-progress', action='store_true')
    a = ap.parse_args(argv)
    try:
        grid = Grid(parse_axis(a.hs, 'hs_m'), parse_axis(a.tp, 'tp_s'), parse_axis(a.heading, 'heading_deg'))
        grid.validate()
        if a.duration <= 0:
            raise ValueError(f'--duration must be > 0, got {a.duration:g}')
        gains = None
        if a.gains:
            gains = tuple(float(v) for v in a.gains.split(','))
            if len(gains) != 3:
                raise ValueError(f'--gains needs kp,ki,kd, got {a.gains!r}')
    except ValueError as exc:
        print(f'operability: {exc}', file=sys.stderr)
        return 2
    limits = Limits(a.min_ratio, a.max_rel_vel)
    env = run_campaign(grid, scenario=a.scenario, duration_s=a.duration, gains=gains, limits=limits,
                       scheduler=a.scheduler or None, n_workers=a.workers, progress=not a.no_progress)
    if a.compare_serial:
        ser = run_serial(grid, scenario=a.scenario, duration_s=a.duration, gains=gains, limits=limits,
                         progress=not a.no_progress)
        env['compare_serial'] = speedup_summary(env, ser)
    js, png = write_envelope(env, Path(a.out))
    n_ok = sum(c['operable'] for c in env['cells'])
    print(f"{len(env['cells'])} cells ({n_ok} operable), {len(env['missing'])} missing, "
          f"wall {env['wall_time_s']:.1f} s on {env['engine']['workers']} workers ({env['engine']['scheduler']})")
    for m in env['missing']:
        print(f"  missing {m['cell']} after {m['attempts']} attempts: {m['error']}")
    if 'compare_serial' in env:
        s = env['compare_serial']
        print(f"same grid serially in one process: {s['serial_wall_s']:.1f} s; parallel {s['parallel_wall_s']:.1f} s; "
              f"speed-up {s['speedup']:.2f}x (max ratio difference {s['max_ratio_difference']:.2e})")
    print(f'wrote {js} and {png}')
    return 1 if env['missing'] else 0


if __name__ == '__main__':
    sys.exit(main())
