"""Controlled stop on the plant core: a HOLD while compensating at a high rope speed.

The loop runs HeaveControlLaw on hcs_plant_sim's BatchPlant in paper_case1's sea with the
configured settings, lowering or hoisting fast (setpoint -/+1.5 m/s), and the operator
asks for HOLD. The brake follows the law's `brake_release` (what the controller's servo
command carries): released until the stop ramp has brought the rope speed command to 0.
Shown: the payload's peak deceleration after the HOLD stays below g with the configured
stop_deceleration_mps2 and the rope never goes slack; the same HOLD braked at once (the
actuator-fault path) slackens the rope while hoisting, so the figures can fail.
"""
import numpy as np
import pytest

pytest.importorskip('hcs_plant_sim.plant')

from hcs_controller.law import HeaveControlLaw  # noqa: E402
from hcs_controller.settings import settings_from_yaml  # noqa: E402
from hcs_plant_sim.plant import BatchPlant  # noqa: E402
from hcs_plant_sim.scenario import load_scenario  # noqa: E402

DT = 0.005
G = 9.81
T_COMP_S, T_HOLD_S, T_END_S = 0.5, 6.0, 9.0


def _hold_run(setpoint_mps: float, actuator_fault: bool = False) -> dict:
    sc = load_scenario('paper_case1')
    law = HeaveControlLaw({'setpoint_mps': setpoint_mps, 'setpoint_ramp_mps2': 1.0})
    plant = BatchPlant(None, sc, n=1, seed=0, max_step_s=DT)
    plant.reset()
    law.reset()
    rows = []
    for i in range(int(T_END_S / DT)):
        t = i * DT
        mode = 'ARMED' if t < T_COMP_S else 'COMPENSATING' if t < T_HOLD_S else 'HOLD'
        sens = plant.sensors()
        cmd = law.step(sens, DT, mode, actuator_fault=actuator_fault and mode == 'HOLD')
        plant.set_brake(~law.brake_release)
        plant.step(cmd, DT)
        tr = plant.truth()
        rows.append((plant.t_s, float(tr['payload_vz_mps'][0]), float(tr['rope_tension_n'][0]),
                     bool(tr['rope_slack'][0]), float(tr['rope_speed_mps'][0]),
                     bool(law.brake_release[0])))
    t, vz, tension, slack, rope_speed, released = (np.array(c) for c in zip(*rows))
    after = t >= T_HOLD_S
    accel = np.gradient(vz, t)
    # deceleration of the payload's motion at the HOLD: against the direction it moved
    direction = np.sign(vz[np.argmax(after)])
    brake_t = t[after & ~released][0] if np.any(after & ~released) else np.inf
    return {'peak_decel_mps2': float(np.max(-direction * accel[after])),
            'slack': bool(np.any(slack[after])), 'min_tension_n': float(tension[after].min()),
            'rope_speed_at_hold_mps': float(rope_speed[np.argmax(after)]),
            'brake_after_s': float(brake_t - T_HOLD_S),
            'rope_speed_at_brake_mps': float(np.abs(rope_speed[t >= brake_t][0]))
            if np.isfinite(brake_t) else np.nan}


@pytest.mark.parametrize('setpoint_mps', [1.5, -1.5], ids=['hoisting', 'lowering'])
def test_a_hold_at_high_rope_speed_stops_without_slackening_the_rope(setpoint_mps):
    a_stop = settings_from_yaml()['stop_deceleration_mps2']
    ramp = _hold_run(setpoint_mps)
    print(f'setpoint {setpoint_mps:+.1f} m/s, controlled stop at {a_stop} m/s^2: {ramp}')
    assert abs(ramp['rope_speed_at_hold_mps']) > 1.0          # a stop at speed
    assert not ramp['slack'] and ramp['min_tension_n'] > 0.0
    assert ramp['peak_decel_mps2'] < G
    # the brake closes once the drum has (nearly) stopped, after about |v| / a
    assert ramp['rope_speed_at_brake_mps'] < 0.1
    assert ramp['brake_after_s'] == pytest.approx(abs(ramp['rope_speed_at_hold_mps']) / a_stop,
                                                  abs=0.4)


def test_braking_at_once_while_hoisting_fast_slackens_the_rope():
    cut = _hold_run(1.5, actuator_fault=True)
    print(f'hoisting +1.5 m/s, brake at once: {cut}')
    assert cut['slack'] or cut['peak_decel_mps2'] > G
