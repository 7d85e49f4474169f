"""The three CAN driver nodes as real processes on a python-can-remote bus, with
this test process playing the devices (frames in) and the controller (servo
commands in); no controller node needed. Frames -> messages, garbage and bad
status bits counted/flagged, NaN commands -> spool 0, the servo driver's own
watchdog, reconnect after the CAN server dies, and start-up config errors."""
from __future__ import annotations

import math
import random
import subprocess
import threading
import time

import can
import pytest

from hcs_common import paths
from hcs_can.codec import CanCodec
from hcs_sim_tools.graph import Graph
from hcs_sim_tools.graph_spec import drivers_only
from hcs_drivers.servo_frames import MODE_ENUM

pytestmark = pytest.mark.graph

rclpy = pytest.importorskip('rclpy')
from hcs_sim_tools.device_rig import DeviceRig  # noqa: E402
from hcs_sim_tools.probe import Probe  # noqa: E402

CODEC = CanCodec()
# the emulated devices stand for hardware: SCHED_FIFO below the control path (as plant_sim)
DEVICE_PRIORITY = 40
BOUND_S = 2.0  # generous: a loaded 2-core machine; timing figures go to the benchmark


RATES = {'MRU_HEAVE': 100, 'MRU_ATTITUDE': 100, 'MRU_RATES': 100, 'WINCH_RELVEL': 100,
         'WINCH_ENCODER': 100, 'WINCH_PRESSURE': 100, 'ESTOP': 10}
# winch_sensor_driver without its acceptance filter sees (and must count) every frame
# on the bus; the other two keep the configured filter
SPEC = drivers_only(overrides={'winch_sensor_driver': {'can_acceptance_filter': False}})


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    r = DeviceRig(tmp_path_factory.mktemp('faults_drivers'), SPEC, RATES,
                  device_priority=DEVICE_PRIORITY)
    try:
        Probe.wait(lambda: r.probe.winch and r.probe.mru, 30.0, 'first WinchState and MruMotion')
        yield r
    finally:
        codes = r.close()
    # clean exits on SIGINT (no tracebacks, no orphans)
    for name in ('mru_driver', 'winch_sensor_driver', 'servo_driver'):
        assert codes[name] == 0, (name, codes, r.graph.procs[name].log_path.read_text()[-3000:])


def newest(store, since):
    return [m for t, m in list(store) if t >= since]


def reset_and_resume(rig, spool: float, timeout_s: float = 15.0):
    """As the controller after a RESET: a command carrying the new reset_count (clears
    the servo driver's latched trip once its cause is gone), ARMED (takes the authority
    back), then COMPENSATING at `spool` until it is on the bus."""
    t0 = time.monotonic()
    deadline = t0 + timeout_s
    while time.monotonic() < deadline:
        rig.probe.publish_command(0.0, 'IDLE', reset=True)
        rig.probe.publish_command(0.0, 'ARMED')
        for _ in range(10):
            rig.probe.publish_command(spool, 'COMPENSATING')
            time.sleep(0.01)
        if rig.recorder.wait_for(lambda d: abs(d.signals['Servo_SpoolCommand'] - spool) < 1e-3,
                                 0.2, since=t0) is not None:
            return
    raise AssertionError(f'SERVO_CMD {spool} never seen after RESET')


def test_frames_become_messages(rig):
    rig.devices.set('WINCH_RELVEL', RelVel_Velocity=-0.25)
    rig.devices.set('WINCH_ENCODER', Enc_RopeLength=55.5, Enc_RopeSpeed=0.4)
    rig.devices.set('MRU_HEAVE', MRU_Heave=1.5, MRU_HeaveRate=-0.7)
    rig.devices.set('MRU_RATES', MRU_RollRate=0.05)
    t0 = time.monotonic() + 0.05
    w = Probe.wait(lambda: [m for m in newest(rig.probe.winch, t0)
                            if abs(m.relative_velocity_mps + 0.25) < 1e-3], 10.0, 'WinchState')[-1]
    assert w.valid and w.status == 0
    assert w.rope_length_m == pytest.approx(55.5, abs=0.01)
    assert w.rope_speed_mps == pytest.approx(0.4, abs=1e-3)
    assert w.supply_pressure_pa == pytest.approx(2e7, abs=2e4)
    m = Probe.wait(lambda: [m for m in newest(rig.probe.mru, t0) if abs(m.heave_m - 1.5) < 1e-3],
                   10.0, 'MruMotion')[-1]
    assert m.valid and m.heave_rate_mps == pytest.approx(-0.7, abs=1e-3)
    assert m.roll_rate_radps == pytest.approx(0.05, abs=1e-4)
    # stamps are the drivers' receive times on the ROS clock (wall time here)
    now_ns = rig.probe.node.get_clock().now().nanoseconds
    stamp_ns = w.header.stamp.sec * 10**9 + w.header.stamp.nanosec
    assert 0 <= now_ns - stamp_ns < 5 * 10**9
    e = Probe.wait(lambda: newest(rig.probe.estop, t0), 10.0, 'EStop')[-1]
    assert not e.active


def test_invalid_status_bits_and_stale_parts_flag_samples_invalid(rig):
    rig.devices.set('WINCH_RELVEL', status=1)
    rig.devices.set('MRU_ATTITUDE', status=2)
    t0 = time.monotonic() + 0.05
    w = Probe.wait(lambda: [m for m in newest(rig.probe.winch, t0) if m.status == 1], 10.0,
                   'WinchState with status 1')[-1]
    assert not w.valid
    m = Probe.wait(lambda: [m for m in newest(rig.probe.mru, t0) if m.status == 2], 10.0,
                   'MruMotion with status 2')[-1]
    assert not m.valid
    rig.devices.set('WINCH_RELVEL', status=0)
    rig.devices.set('MRU_ATTITUDE', status=0)
    t1 = time.monotonic() + 0.05
    Probe.wait(lambda: [m for m in newest(rig.probe.winch, t1) if m.valid], 10.0, 'valid again')
    # a silent part makes the assembled sample invalid (stale), the trigger frame still publishes
    rig.devices.silent.add('WINCH_PRESSURE')
    try:
        t2 = time.monotonic() + 0.2
        Probe.wait(lambda: len(newest(rig.probe.winch, t2)) > 5, 10.0, 'WinchState while stale')
        assert not any(m.valid for m in newest(rig.probe.winch, t2))
    finally:
        rig.devices.silent.discard('WINCH_PRESSURE')


def _garbage(rng: random.Random, n: int) -> list[can.Message]:
    relvel = CODEC.frame_id('WINCH_RELVEL')
    out = []
    for i in range(n):
        k = i % 5
        data = bytes(rng.randrange(256) for _ in range(8))
        if k == 0:    # right ID, bad CRC (a random payload has a 1/256 chance of a right one)
            good = bytearray(CODEC.encode('WINCH_RELVEL', {}, counter=0))
            good[0] ^= 0xFF
            out.append(can.Message(arbitration_id=relvel, is_extended_id=False, data=good))
        elif k == 1:  # short frame
            out.append(can.Message(arbitration_id=relvel, is_extended_id=False, data=data[:3]))
        elif k == 2:  # unknown 11-bit ID
            out.append(can.Message(arbitration_id=0x7E0, is_extended_id=False, data=data))
        elif k == 3:  # extended ID
            out.append(can.Message(arbitration_id=relvel | 0x1000000, is_extended_id=True, data=data))
        else:         # remote frame
            out.append(can.Message(arbitration_id=relvel, is_extended_id=False,
                                   is_remote_frame=True, dlc=8))
    return out


def test_garbage_frames_are_counted_and_publishing_continues(rig):
    def rejected(node):
        return rig.probe.diag_int(node, 'rejected_total')
    nodes = ('winch_sensor_driver', 'mru_driver', 'servo_driver')
    Probe.wait(lambda: all(rejected(f'{n}: CAN') >= 0 for n in nodes), 10.0, 'driver diagnostics')
    before = {n: rejected(f'{n}: CAN') for n in ('winch_sensor_driver', 'mru_driver', 'servo_driver')}
    n = 1000
    for msg in _garbage(random.Random(4), n):
        assert rig.devices.send_raw(msg)
    # winch_sensor_driver (no acceptance filter) validates all of them; mru_driver and
    # servo_driver open the bus with filters for their own frames, so the server never
    # forwards them a WINCH_RELVEL, unknown or extended frame: nothing to reject
    b = before['winch_sensor_driver']
    Probe.wait(lambda: rejected('winch_sensor_driver: CAN') >= b + n, 15.0,
               f'winch_sensor_driver counting {n} rejects')
    t_done = time.monotonic()
    for node in ('mru_driver', 'servo_driver'):
        Probe.wait(lambda: rig.probe.diag_times.get(f'{node}: CAN', -1.0) > t_done + 0.1, 10.0,
                   f'{node} diagnostics after the garbage')
        d = rig.probe.diag(f'{node}: CAN')
        assert d['acceptance_filter'] == 'True', d
        assert rejected(f'{node}: CAN') == before[node], (node, d)
    assert rig.probe.diag('winch_sensor_driver: CAN')['acceptance_filter'] == 'False'
    d = rig.probe.diag('winch_sensor_driver: CAN')
    for reason in ('checksum', 'dlc', 'unknown_id', 'extended_id', 'remote_frame'):
        assert int(d[f'rejected_{reason}']) >= n // 5, (reason, d)
    t0 = time.monotonic()
    Probe.wait(lambda: [m for m in newest(rig.probe.winch, t0) if m.valid], 10.0,
               'valid WinchState after garbage')
    rig.alive_or_fail()


def test_servo_command_path_and_nan(rig):
    cmd_id = CODEC.frame_id('SERVO_CMD')
    assert cmd_id
    for _ in range(20):
        rig.probe.publish_command(0.5, 'COMPENSATING')
        time.sleep(0.01)
    hit = rig.recorder.wait_for(lambda d: abs(d.signals['Servo_SpoolCommand'] - 0.5) < 1e-3,
                                BOUND_S * 5)
    assert hit is not None, 'SERVO_CMD 0.5 never seen'
    assert hit[1].signals['Servo_Mode'] == MODE_ENUM['COMPENSATING']
    assert hit[1].signals['Servo_BrakeRelease'] == 1
    t0 = time.monotonic()
    rig.probe.publish_command(math.nan, 'COMPENSATING')
    hit = rig.recorder.wait_for(lambda d: d.signals['Servo_SpoolCommand'] == 0.0, BOUND_S, since=t0)
    assert hit is not None
    rig.probe.publish_command(3.0, 'HOLD')  # non-zero outside COMPENSATING: forced 0, brake on
    hit = rig.recorder.wait_for(lambda d: d.signals['Servo_Mode'] == MODE_ENUM['HOLD'], BOUND_S,
                                since=t0)
    assert hit is not None and hit[1].signals['Servo_SpoolCommand'] == 0.0
    assert hit[1].signals['Servo_BrakeRelease'] == 0
    Probe.wait(lambda: rig.probe.diag_int('servo_driver: CAN', 'non_finite_commands') >= 1, 10.0,
               'non_finite_commands on /diagnostics')


def test_servo_driver_watchdog_sends_spool_zero(rig):
    # commands at 100 Hz, then silence: the driver itself must send spool 0
    for _ in range(50):
        rig.probe.publish_command(0.4, 'COMPENSATING')
        time.sleep(0.01)
    assert rig.recorder.wait_for(lambda d: abs(d.signals['Servo_SpoolCommand'] - 0.4) < 1e-3,
                                 BOUND_S) is not None
    t_last = max(t for t, d in rig.recorder.since(0.0)
                 if abs(d.signals['Servo_SpoolCommand'] - 0.4) < 1e-3)
    # nothing but the driver's watchdog sends now: spool 0, HOLD, brake engaged, status OK
    hit = rig.recorder.wait_for(lambda d: d.signals['Servo_Mode'] == MODE_ENUM['HOLD'], BOUND_S,
                                since=t_last)
    assert hit is not None, 'no watchdog frame'
    t, d = hit
    assert d.signals['Servo_SpoolCommand'] == 0.0 and d.signals['Servo_BrakeRelease'] == 0
    assert d.status == 0  # a valid command frame: the amplifier accepts it
    print(f'servo watchdog: spool 0 {1000 * (t - t_last):.1f} ms after the last command '
          '(timeout 50 ms)')
    # it keeps sending safe frames while tripped
    t2 = time.monotonic()
    Probe.wait(lambda: len([1 for tt, dd in rig.recorder.since(t2) if dd.signals['Servo_Mode'] == MODE_ENUM['HOLD']]) >= 5,
               BOUND_S * 2, 'repeated watchdog frames')
    Probe.wait(lambda: rig.probe.diag('servo_driver: CAN').get('watchdog_tripped') == 'True', 10.0,
               'watchdog_tripped on /diagnostics')


def test_estop_frame_overrides_the_commands_in_the_servo_driver(rig):
    """A second path to a safe output, independent of the controller: while an ESTOP
    frame says active, the servo driver sends spool 0 / STOP whatever it is told."""
    stop = threading.Event()

    def controller_stand_in():
        while not stop.is_set():
            rig.probe.publish_command(0.6, 'COMPENSATING')
            time.sleep(0.01)
    reset_and_resume(rig, 0.6)   # the previous case left the watchdog latched
    th = threading.Thread(target=controller_stand_in, daemon=True)
    th.start()
    try:
        assert rig.recorder.wait_for(lambda d: abs(d.signals['Servo_SpoolCommand'] - 0.6) < 1e-3,
                                     BOUND_S * 5) is not None
        t0 = time.monotonic()
        rig.devices.set('ESTOP', EStop_Active=1)
        rig.devices.send('ESTOP')
        hit = rig.recorder.wait_for(lambda d: d.signals['Servo_Mode'] == MODE_ENUM['STOP'], BOUND_S,
                                    since=t0)
        assert hit is not None
        print(f'E-stop frame -> servo driver STOP frame {1000 * (hit[0] - t0):.1f} ms')
        time.sleep(0.3)
        later = rig.recorder.since(hit[0])
        assert len(later) > 5
        assert all(d.signals['Servo_SpoolCommand'] == 0.0 and d.signals['Servo_BrakeRelease'] == 0
                   for _t, d in later)
        rig.devices.set('ESTOP', EStop_Active=0)
        # released: the E-stop stays latched in the servo driver until a RESET (issue 12)
        t1 = time.monotonic()
        time.sleep(0.3)
        later = rig.recorder.since(t1)
        assert later and all(d.signals['Servo_SpoolCommand'] == 0.0
                             and d.signals['Servo_BrakeRelease'] == 0 for _t, d in later)
        stop.set()
        th.join(2.0)
        reset_and_resume(rig, 0.6)
    finally:
        rig.devices.set('ESTOP', EStop_Active=0)
        stop.set()
        th.join(2.0)


def test_bus_error_reconnect(rig):
    """Kill the CAN server, start it again on the same port: every driver reopens
    its bus without restarting, counts the error, and data flows again."""
    port = rig.stop_can_server()
    for node in ('winch_sensor_driver', 'mru_driver', 'servo_driver'):
        Probe.wait(lambda: rig.probe.diag(f'{node}: CAN').get('connected') == 'False', 15.0,
                   f'{node} reporting the bus down')
    rig.restart_can_server(port)
    for node in ('winch_sensor_driver', 'mru_driver', 'servo_driver'):
        Probe.wait(lambda: rig.probe.diag_int(f'{node}: CAN', 'reconnects') >= 1
                   and rig.probe.diag(f'{node}: CAN').get('connected') == 'True', 30.0,
                   f'{node} reconnecting')
        assert rig.probe.diag_int(f'{node}: CAN', 'bus_errors') >= 1
    t0 = time.monotonic()
    Probe.wait(lambda: [m for m in newest(rig.probe.winch, t0) if m.valid], 15.0,
               'WinchState after reconnect')
    Probe.wait(lambda: newest(rig.probe.mru, t0), 15.0, 'MruMotion after reconnect')
    # the outage silenced the E-stop panel and tripped the watchdog: latched until RESET
    reset_and_resume(rig, 0.3)
    rig.alive_or_fail()


@pytest.mark.parametrize('exe,override,needle', [
    ('winch_sensor_driver', 'dbc_file:=/nonexistent/hcs.dbc', 'DBC file not found'),
    ('mru_driver', 'can_interface:=carrier_pigeon', "unknown CAN interface 'carrier_pigeon'"),
    ('servo_driver', 'dbc_file:=CORRUPT', 'cannot be parsed'),
    ('servo_driver', 'watchdog_timeout_s:=-1.0', 'watchdog_timeout_s'),
    ('mru_driver', 'stale_after_frames:=0', 'stale_after_frames'),
    ('winch_sensor_driver', "can_channel:=''", 'can_channel'),
])
def test_bad_config_is_one_clear_line_and_exit_2(tmp_path, exe, override, needle):
    if override == 'dbc_file:=CORRUPT':
        bad = tmp_path / 'corrupt.dbc'
        bad.write_text('VERSION "x"\nBO_ 12 BROKEN 8 X\n SG_ nonsense here\n')
        override = f'dbc_file:={bad}'
    g = Graph(tmp_path)
    try:
        argv = [str(g.executable('hcs_drivers', exe)), '--ros-args', '--params-file',
                str(paths.config_dir() / f'{exe}.yaml'), '-p', override]
        p = subprocess.run(argv, env=g.env, capture_output=True, text=True, timeout=60)
    finally:
        g.domain.release()
    assert p.returncode == 2, p.stdout + p.stderr
    err_lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(err_lines) == 1 and needle in err_lines[0], p.stderr
    assert 'Traceback' not in p.stderr
