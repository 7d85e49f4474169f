"""Gain safety cores: the accepted gain box from the delay-margin analysis
(gain_limits.py) and the watch that rolls a bad gain change back (gain_watch.py)."""
import dataclasses
import math

import numpy as np
import pytest

from hcs_common.config import load_params_file
from hcs_common import paths
from hcs_controller import gain_limits as GL
from hcs_controller.gain_watch import GainWatch
from hcs_controller.settings import BY_NAME, settings_from_yaml

DT = 0.005


def test_the_accepted_box_is_the_stable_region_of_the_delayed_loop():
    box = GL.stable_box(GL.DESIGN)
    print('stable box at', GL.DESIGN.delay_s, 's:', box)
    assert box == GL.ACCEPTED
    for k, top in (('kp', box.kp_max), ('ki', box.ki_max), ('kd', box.kd_max)):
        assert BY_NAME[k].max == top and BY_NAME[k].min == 0.0
    # more delay, a smaller box; the 20 ms of the tuner's model gives its documented corner
    b20 = GL.stable_box(dataclasses.replace(GL.DESIGN, delay_s=0.02))
    assert b20.kp_max < box.kp_max and b20.kd_max < box.kd_max and b20.ki_max <= box.ki_max
    assert b20.kp_max <= 0.4 and b20.kd_max <= 0.1 and b20.ki_max <= 10.0


def test_the_design_model_is_the_configured_loop():
    s = settings_from_yaml()
    m = GL.DESIGN
    assert m.loop_gain_mps == s['rope_speed_gain_mps']
    assert m.derivative_filter_tc_s == s['derivative_filter_tc_s']
    plant = paths.config_dir() / 'plant.yaml'
    import yaml
    p = yaml.safe_load(plant.read_text())
    ea, mass = p['rope']['axial_stiffness_n'], p['payload']['mass_kg']
    assert m.rope_mode_radps == pytest.approx(math.sqrt(ea / (s['kd_rope_length_ref_m'] * mass)), rel=0.01)
    # the configured gains and the tuner's search box lie inside the accepted box
    assert GL.ACCEPTED.contains(s['kp'], s['ki'], s['kd'])
    tuner = load_params_file(paths.config_dir() / 'tuner.yaml')['tuner']
    assert tuner['kp_max'] <= GL.ACCEPTED.kp_max and tuner['ki_max'] <= GL.ACCEPTED.ki_max
    assert tuner['kd_max'] <= GL.ACCEPTED.kd_max


def test_stability_test_agrees_with_routh_without_delay():
    # no delay, no derivative filter: s^3 + (2 z w0 + K w0^2 kd) s^2 + w0^2 (1 + K kp) s + K w0^2 ki
    m = GL.LoopModel(2.97, 13.5, 0.03, 1e-6, 1e-6)
    kp, kd = 0.1, 0.05
    ki_crit = (2 * 0.03 * 13.5 + 2.97 * 13.5 ** 2 * kd) * (1 + 2.97 * kp) / 2.97
    assert GL.stable(kp, 0.95 * ki_crit, kd, m) and not GL.stable(kp, 1.05 * ki_crit, kd, m)


def _watch(**kw):
    args = dict(window_s=5.0, growth_limit=2.0, error_floor_mps=0.02, band_ratio_limit=3.0,
                band_floor=0.02, rope_mode_ref_radps=13.5, rope_length_ref_m=20.0)
    args.update(kw)
    return GainWatch((0.1, 10.0, 0.05), **args)


def _feed(w, seconds, error, output, t0=0.0, length=20.0):
    for i in range(int(seconds / DT)):
        t = t0 + i * DT
        v = w.sample(error(t), output(t), length, True, DT)
        if v is not None:
            return t, v
    return None


def _sea_error(t):      # a compensated loop: small error at the wave frequency
    return 0.01 * math.sin(1.4 * t)


def _sea_output(t):
    return 0.15 * math.sin(1.4 * t + 0.3)


def test_a_good_change_is_kept():
    w = _watch()
    assert _feed(w, 10.0, _sea_error, _sea_output) is None
    w.on_change((0.12, 9.0, 0.05), True)
    assert w.watching
    # slightly different behaviour, same order of magnitude
    assert _feed(w, 6.0, lambda t: 0.012 * math.sin(1.4 * t), _sea_output, 10.0) is None
    assert not w.watching and w.good == (0.12, 9.0, 0.05) and w.passed == 1


def test_a_growing_error_rolls_back():
    w = _watch()
    _feed(w, 10.0, _sea_error, _sea_output)
    w.on_change((0.5, 15.0, 0.0), True)
    hit = _feed(w, 6.0, lambda t: 0.01 * math.exp(1.5 * (t - 10.0)) * math.sin(1.4 * t),
                _sea_output, 10.0)
    assert hit is not None
    t, v = hit
    print('growth:', v.reason)
    assert 'error growth' in v.reason and v.restore == (0.1, 10.0, 0.05) and v.rejected == (0.5, 15.0, 0.0)
    assert t - 10.0 < 5.0 and not w.watching


def test_a_limit_cycle_at_the_rope_mode_rolls_back():
    w = _watch()
    _feed(w, 10.0, _sea_error, _sea_output)
    w.on_change((0.5, 15.0, 0.12), True)
    # the error stays small, the spool rings at the rope mode of a 30 m rope
    w0 = 13.5 * math.sqrt(20.0 / 30.0)
    hit = _feed(w, 6.0, _sea_error, lambda t: _sea_output(t) + 0.1 * math.sin(w0 * t), 10.0, length=30.0)
    assert hit is not None and 'rope mode' in hit[1].reason
    print('limit cycle:', hit[1].reason)


def test_the_sea_alone_does_not_trip_the_band_and_good_gains_stay_during_a_second_change():
    w = _watch()
    _feed(w, 10.0, _sea_error, _sea_output)
    w.on_change((0.2, 10.0, 0.05), True)
    w.on_change((0.3, 12.0, 0.05), True)           # a second change during the watch
    hit = _feed(w, 6.0, lambda t: 0.2 * math.sin(1.4 * t), _sea_output, 10.0)
    assert hit is not None and hit[1].restore == (0.1, 10.0, 0.05)
    # outside compensation a change is not judged
    w.on_change((0.2, 8.0, 0.04), False)
    assert not w.watching and w.good == (0.2, 8.0, 0.04)
    assert w.sample(1.0, 1.0, 20.0, False, DT) is None
