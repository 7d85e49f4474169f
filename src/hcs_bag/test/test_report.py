"""Report core on a synthetic run whose figures are known in closed form."""
import json
import math

import pytest

from hcs_bag.report import load, setpoint_steps, summarize
from hcs_sim_tools.synthetic_bag import synthetic_run


@pytest.fixture(scope='module')
def run_file(tmp_path_factory):
    path = tmp_path_factory.mktemp('rep') / 'run.mcap'
    counts = synthetic_run(str(path), disturbance_amp=0.8, residual_amp=0.08)
    return path, counts


def test_summary_figures(run_file):
    path, counts = run_file
    s = summarize(load(str(path)))
    assert s['message_counts'] == counts
    # residual/disturbance amplitude 0.08/0.8 -> ratio 0.9 (same sine, RMS ratio = amplitude ratio)
    assert s['compensation_ratio'] == pytest.approx(0.9, abs=1e-6)
    assert s['rms_tracking_error_mps'] == pytest.approx(0.08 / math.sqrt(2), rel=0.02)
    assert s['max_abs_error_mps'] == pytest.approx(0.08, rel=0.01)
    # window: compensating from 4 s, settled 10 s later, HOLD at 36 s
    assert s['window']['t_start_s'] == pytest.approx(14.0, abs=0.05)
    assert s['window']['t_end_s'] == pytest.approx(36.0, abs=0.05)
    assert s['can_frames_decoded'] == 8000 and s['can_frames_rejected'] == 2
    assert s['can']['rejected_by_reason'] == {'checksum': 2}
    modes = [p['mode'] for p in s['phases']]
    assert modes == ['IDLE', 'ARMED', 'COMPENSATING', 'HOLD']
    comp = s['phases'][2]
    assert comp['compensation_ratio'] == pytest.approx(0.9, abs=1e-6)
    assert comp['saturated_share'] == pytest.approx(1.0 / 32.0, abs=0.002)
    assert comp['can']['rejected'] == 2 and s['phases'][0]['can']['rejected'] == 0
    assert comp['tuner']['applied'][0]['kp'] == 1.5
    assert comp['gain_changes'] == [{'t_s': pytest.approx(30.0), 'kp': 1.5, 'ki': 0.2, 'kd': 0.01}]
    env = comp['swing_envelope_rad']   # deviation from hanging straight down (pi/2)
    assert env['alpha_max_abs'] == pytest.approx(0.01, abs=1e-4)
    assert env['beta_max_abs'] == pytest.approx(0.005, abs=1e-4)
    assert 0.005 < env['from_vertical_max'] < 0.0112
    step = [x for x in comp['setpoint_steps'] if x['final_mps'] == -0.3][0]
    assert step['initial_mps'] == 0.0 and step['t_step_s'] == pytest.approx(20.0, abs=0.05)
    # the residual sine stays below -0.3 by up to 0.08 -> overshoot 0.08/0.3
    assert step['overshoot_fraction'] == pytest.approx(0.08 / 0.3, rel=0.02)
    json.dumps(s, allow_nan=False)


def test_report_cli_writes_files(run_file, tmp_path):
    from hcs_bag.report_cli import main
    path, _ = run_file
    assert main([str(path), '--out', str(tmp_path / 'out')]) == 0
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary['compensation_ratio'] == pytest.approx(0.9, abs=1e-6)
    png = (tmp_path / 'out' / 'report.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n' and len(png) > 50_000


def test_missing_topics_still_report(tmp_path):
    from hcs_bag.bag_writer import BagWriter
    from hcs_bag.report_cli import main
    p = tmp_path / 'empty.mcap'
    BagWriter(str(p)).close()
    assert main([str(p), '--out', str(tmp_path / 'o')]) == 0
    s = json.loads((tmp_path / 'o' / 'summary.json').read_text())
    assert s['compensation_ratio'] is None and '/hcs/sim/truth' in s['missing_topics']


def test_setpoint_steps_plateaus():
    import numpy as np
    t = np.arange(0, 10, 0.1)
    sp = np.where(t < 3, 0.0, np.where(t < 3.5, -(t - 3) * 0.6, -0.3))
    steps = setpoint_steps(t, sp)
    assert len(steps) == 1 and steps[0]['final_mps'] == pytest.approx(-0.3)
