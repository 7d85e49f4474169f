"""Motor / drum / gear sizing check: `python -m hcs_plant_sim.sizing [SCENARIO ...]`.

Prints the drive's rope-side figures (plant.derived) and, per scenario, the rope speed
the compensation needs, max |crane_tip_vz - deck_vz| + |setpoint|, against the valve's
full-spool rope speed (hoisting with the static load, paying out) and the mean speed
the pump (Table 1: 1000 l/min) can sustain, plus the mean |rope speed| demand.
"""
from __future__ import annotations

import sys

import numpy as np

from hcs_common.paths import scenario_names

from hcs_plant_sim.plant import BatchPlant
from hcs_plant_sim.scenario import load_scenario


def demand(scenario, duration_s: float | None = None, dt_s: float = 0.05) -> dict:
    """Rope speed needed for ideal compensation of `scenario` (kinematics only)."""
    pl = BatchPlant(None, scenario, n=1)
    dur = scenario.duration_s if duration_s is None else duration_s
    t = np.arange(0.0, dur, dt_s)
    ix = pl.points.index
    need = np.empty(t.size)
    for i, ti in enumerate(t):
        kin = pl.points.evaluate_pv(ti)
        need[i] = kin[1, 0, ix['tip_z']] - kin[1, 0, ix['deck_z']] - scenario.setpoint_mps
    return {'peak_rope_speed_mps': float(np.max(np.abs(need))),
            'mean_abs_rope_speed_mps': float(np.mean(np.abs(need))),
            'drive': pl.derived}


def main(argv=None) -> int:
    names = (argv if argv is not None else sys.argv[1:]) or scenario_names()
    if 'paper_case1' in names:          # its drive (the 30 t default) is printed first
        names = ['paper_case1'] + [n for n in names if n != 'paper_case1']
    first = True
    for name in names:
        sc = load_scenario(name)
        d = demand(sc)
        if first:
            for k, v in d['drive'].items():
                print(f'{k:40s} {v:.4g}')
            print()
            print(f"{'scenario':18s} {'peak need':>10s} {'mean need':>10s} {'hoist max':>10s} "
                  f"{'payout max':>10s} {'pump mean':>10s}")
            first = False
        dr = d['drive']
        print(f"{name:18s} {d['peak_rope_speed_mps']:10.3f} {d['mean_abs_rope_speed_mps']:10.3f} "
              f"{dr['max_hoist_speed_mps']:10.3f} {dr['max_payout_speed_mps']:10.3f} "
              f"{dr['pump_mean_speed_mps']:10.3f}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
