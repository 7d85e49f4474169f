"""Closed-loop step of the setpoint on the plant core with the configured default gains
(config/controller.yaml), paper section 4.3, in paper_case1 and paper_case2:
steady-state error < 1 % and compensation ratio >= 0.95 in the case's sea; overshoot
< 2 % and settling < 10 s of the step response itself, i.e. the same case in a calm sea.

Why the calm sea for the overshoot: in the sea, evaluation.py isolates the step by
subtracting a setpoint-0 run, which is exact only for a linear plant; with the
delay-tolerant default gains the valve reversals of the setpoint-0 run leave ~2.5 %
(paper_case1) of wave residual in that difference, which bench/control.py reports as
`overshoot` beside the calm-sea figure. Figures from hcs_common.metrics via evaluation.py."""
import dataclasses

import numpy as np
import pytest

pytest.importorskip('hcs_plant_sim.closed_loop')

from hcs_controller.evaluation import evaluate  # noqa: E402
from hcs_controller.settings import settings_from_yaml  # noqa: E402
from hcs_plant_sim.scenario import load_scenario  # noqa: E402

DURATION_S = 60.0


@pytest.mark.parametrize('name', ['paper_case1', 'paper_case2'])
def test_setpoint_step_with_default_gains(name):
    sc = load_scenario(name)
    cfg = settings_from_yaml()
    f = evaluate(sc, {'feedforward_enabled': False}, duration_s=DURATION_S)
    print(name, {k: np.round(v, 5).tolist() for k, v in f.items()})
    assert f['steady_state_error'][0] < 0.01
    assert f['compensation_ratio'][0] >= 0.95  # issue 4 target for the PID alone
    assert f['max_abs_output'][0] <= cfg['output_limit']
    assert f['max_output_step'][0] <= cfg['max_output_step'] + 1e-12
    calm = dataclasses.replace(sc, sea=dict(sc.sea, height_m=0.0, random_B_m=0.0))
    c = evaluate(calm, {'feedforward_enabled': False}, duration_s=DURATION_S)
    print(name, 'calm', {k: np.round(v, 5).tolist() for k, v in c.items()})
    assert c['overshoot_raw'][0] < 0.02
    assert c['steady_state_error'][0] < 0.01
    assert c['settling_time_s'][0] < 10.0


def test_deck_range_feedforward_beats_the_pid_alone_and_the_mru_feedforward():
    """paper_case1 (the supply vessel's deck moves more than the crane tip): feeding
    forward the tip-to-deck rate of the range sensor removes most of what the PID alone
    leaves; the MRU-only feedforward (tip motion alone) makes it worse."""
    sc = load_scenario('paper_case1')
    ratio = {}
    for label, st in (('pid', {'feedforward_enabled': False}),
                      ('range', {'feedforward_enabled': True, 'feedforward_source': 'deck_range'}),
                      ('mru', {'feedforward_enabled': True, 'feedforward_source': 'mru'})):
        ratio[label] = float(evaluate(sc, st, duration_s=DURATION_S, step_response=False)
                             ['compensation_ratio'][0])
    print(ratio)
    assert ratio['range'] >= 0.98
    assert ratio['range'] > ratio['pid'] > ratio['mru']
