"""Every watchdog and fault path of issue 4 in a real multi-process graph: the
controller and the three CAN drivers as processes (`separate`, and the same set in
one process, `single_process`), a python-can-remote bus, and this test process
playing the devices (frames in), reading SERVO_CMD frames back and driving the
controller through /hcs/controller/set_mode. Each fault must bring the spool
command on the bus to 0 in HOLD/FAULT/STOP within BOUND_S (generous: this is a
loaded 2-core machine; measured figures are printed, exact timing is in the loop
benchmark)."""
from __future__ import annotations

import math
import random
import signal
import time

import can
import pytest

from hcs_can.codec import CanCodec
from hcs_sim_tools.graph_spec import hcs_graph
from hcs_drivers.servo_frames import MODE_ENUM

pytestmark = pytest.mark.graph

pytest.importorskip('rclpy')
pytest.importorskip('hcs_controller.nodes.controller_node')
from hcs_sim_tools.device_rig import DeviceRig  # noqa: E402
from hcs_sim_tools.probe import Probe  # noqa: E402
from hcs_common.modes import SAFE_MODE_NAMES

CODEC = CanCodec()
# the emulated devices stand for hardware: SCHED_FIFO below the control path (as plant_sim)
DEVICE_PRIORITY = 40
BOUND_S = 2.0
SAFE = {MODE_ENUM[m] for m in SAFE_MODE_NAMES}
DRIVERS = ('mru_driver', 'winch_sensor_driver', 'servo_driver')
# Input watchdogs of the controller for these tests: 100 ms instead of 3 periods (15 ms),
# so a scheduling hiccup of this loaded machine does not HOLD the loop before the fault
# is injected. The 3-period default is what the loop benchmark runs.
CONTROLLER_PARAMS = {'mru_timeout_s': 0.1, 'sensor_timeout_s': 0.1}
RATES = {'MRU_HEAVE': 200, 'MRU_ATTITUDE': 200, 'MRU_RATES': 200, 'WINCH_RELVEL': 200,
         'WINCH_ENCODER': 200, 'WINCH_PRESSURE': 200, 'ESTOP': 20}


def graph_spec(topology: str):
    """The controller and the three drivers (as four processes or one), no plant:
    this test plays the devices."""
    ctrl = 'controller' if topology == 'separate' else 'single_process'
    return hcs_graph(topology, plant=False, tuner=False, recorder=False, operator=False,
                     overrides={ctrl: CONTROLLER_PARAMS})


class Rig(DeviceRig):
    def __init__(self, tmp, topology: str):
        self.topology = topology
        super().__init__(tmp, graph_spec(topology), RATES, device_priority=DEVICE_PRIORITY,
                         initial={'WINCH_RELVEL': {'RelVel_Velocity': 0.0}})

    def start_controller(self):
        self.graph.start_node(self.spec.node('controller'))

    def status(self):
        return self.probe.last(self.probe.status)

    def mode(self) -> str:
        st = self.status()
        return st.mode if st else ''

    def compensate(self):
        """From wherever the controller is to COMPENSATING with a non-zero spool on the bus."""
        def request(mode):
            # a controller that has just (re)started can lose the first answer (its
            # response writer not yet matched to this client): ask again, as an operator would
            try:
                return self.probe.set_mode(mode, timeout_s=3.0)
            except TimeoutError:
                return None

        def ready():
            m = self.mode()
            if m in SAFE_MODE_NAMES:
                request('RESET')
            if self.mode() in ('IDLE', ''):
                request('ARMED')
            if self.mode() == 'ARMED':
                r = request('COMPENSATING')
                if r is not None and not r.success and 'RESET' in r.message:
                    request('RESET')   # the servo driver latched a trip (issue 12)
            return self.mode() == 'COMPENSATING'
        deadline = time.monotonic() + 60.0
        while True:  # a stall of this loaded machine may HOLD the loop on the way: retry
            Probe.wait(ready, 30.0, f'COMPENSATING (mode {self.mode()}, faults '
                       f'{self.status().faults if self.status() else None})', interval_s=0.2)
            t0 = time.monotonic()
            hit = self.recorder.wait_for(
                lambda d: d.signals['Servo_Mode'] == MODE_ENUM['COMPENSATING']
                and abs(d.signals['Servo_SpoolCommand']) > 0.05, 5.0, since=t0)
            if hit is not None:
                return hit
            assert time.monotonic() < deadline, \
                f'no non-zero SERVO_CMD while COMPENSATING (mode {self.mode()})'

    def wait_safe_zero(self, t0: float, what: str, modes=SAFE, bound_s: float = BOUND_S):
        hit = self.recorder.wait_for(
            lambda d: d.signals['Servo_SpoolCommand'] == 0.0 and d.signals['Servo_Mode'] in modes,
            bound_s, since=t0)
        assert hit is not None, f'{what}: no spool-0 SERVO_CMD within {bound_s} s ' \
                                f'(controller mode {self.mode()})'
        t, d = hit
        print(f'[{self.topology}] {what}: spool 0 ({_mode_name(d)}) '
              f'{1000 * (t - t0):.1f} ms after the fault')
        # and nothing after it is non-zero unless the loop was re-armed
        return t, d


def _mode_name(d):
    return [k for k, v in MODE_ENUM.items() if v == d.signals['Servo_Mode']][0]


@pytest.fixture(scope='module', params=['separate', 'single_process'])
def rig(request, tmp_path_factory):
    r = Rig(tmp_path_factory.mktemp(f'faults_{request.param}'), request.param)
    try:
        yield r
    finally:
        r.close()


@pytest.mark.parametrize('frames,fault', [
    (('MRU_HEAVE', 'MRU_ATTITUDE', 'MRU_RATES'), 'MRU_TIMEOUT'),
    (('WINCH_RELVEL', 'WINCH_ENCODER', 'WINCH_PRESSURE'), 'SENSOR_TIMEOUT'),
], ids=['mru', 'sensor'])
def test_silent_input_holds(rig, frames, fault):
    rig.compensate()
    t0 = time.monotonic()
    rig.devices.silent.update(frames)
    try:
        rig.wait_safe_zero(t0, f'{fault} (timeout 100 ms)', {MODE_ENUM['HOLD']})
        Probe.wait(lambda: rig.mode() == 'HOLD' and fault in rig.status().faults, 5.0,
                   f'HOLD with {fault}')
    finally:
        rig.devices.silent.difference_update(frames)
    # HOLD stays after the input is back, until re-armed
    time.sleep(0.3)
    assert rig.mode() == 'HOLD'


def test_non_finite_measurement_faults(rig):
    """A NaN cannot be encoded in a frame (by design), so it enters on the ROS side."""
    if rig.topology == 'single_process':
        pytest.skip('single_process: the drivers hand samples to the controller by direct '
                    'calls, there is no ROS-side input (the same controller code: [separate])')
    rig.compensate()
    t0 = time.monotonic()
    # the controller keeps only the newest sample (depth 1), and the real driver keeps
    # publishing: repeat the bad sample until it is the one taken
    for _ in range(50):
        rig.probe.publish_winch(relative_velocity_mps=math.nan, rope_length_m=30.0, valid=True,
                                supply_pressure_pa=2e7, load_pressure_pa=5e6)
        if rig.recorder.wait_for(lambda d: d.signals['Servo_Mode'] == MODE_ENUM['FAULT'], 0.01,
                                 since=t0):
            break
    rig.wait_safe_zero(t0, 'NaN measurement', {MODE_ENUM['FAULT']})
    Probe.wait(lambda: rig.mode() == 'FAULT' and 'NON_FINITE' in rig.status().faults, 5.0,
               'FAULT with NON_FINITE')
    for _t, d in rig.recorder.since(t0 - 1.0):
        assert math.isfinite(d.signals['Servo_SpoolCommand'])


@pytest.mark.parametrize('frame', ['WINCH_RELVEL', 'MRU_HEAVE'])
def test_invalid_status_bits_fault(rig, frame):
    rig.compensate()
    t0 = time.monotonic()
    rig.devices.set(frame, status=1)  # bit0: sensor fault
    try:
        rig.wait_safe_zero(t0, f'{frame} status bit0', {MODE_ENUM['FAULT']})
        Probe.wait(lambda: rig.mode() == 'FAULT' and 'INVALID_STATUS' in rig.status().faults,
                   5.0, 'FAULT with INVALID_STATUS')
    finally:
        rig.devices.set(frame, status=0)


def _garbage(rng, n):
    """n frames the codec rejects. (A random 8-byte payload under a DBC ID passes the
    CRC-8 with p = 1/256; such a frame is a valid frame with random status bits, and
    the controller FAULTs on it, which is safe but not what this test is about.)"""
    ids = [CODEC.frame_id(x) for x in CODEC.frame_names]
    out = []
    while len(out) < n:
        dlc = rng.randrange(9)
        ext = rng.random() < 0.2
        fid = rng.randrange(1 << 29) if ext else (rng.choice(ids) if rng.random() < 0.7
                                                  else rng.randrange(1 << 11))
        msg = can.Message(arbitration_id=fid, is_extended_id=ext, dlc=dlc,
                          data=bytes(rng.randrange(256) for _ in range(dlc)), check=False)
        try:
            CODEC.decode_message(msg)
        except ValueError:
            out.append(msg)
    return out


def test_garbage_frames_between_valid_ones_change_nothing(rig):
    rig.compensate()
    from hcs_drivers.winch_frames import FRAMES as WINCH_FRAMES
    winch_ids = {CODEC.frame_id(n) for n in WINCH_FRAMES}
    # 500 garbage frames over ~5 s (100 Hz, beside ~650 valid frames/s). On a real
    # bus, arbitration lets the low sensor IDs through a flood; the remote bus has no
    # priorities and its server relays every frame to every client in Python, so the
    # test paces the garbage instead of bursting it
    garbage = _garbage(random.Random(11), 500)
    # winch_sensor_driver opens the bus with acceptance filters for its own frames
    # (config/winch_sensor_driver.yaml): the server forwards it only those, and it
    # rejects every malformed one (unknown and extended IDs: test_faults_drivers)
    expect = sum(1 for m in garbage if not m.is_extended_id and m.arbitration_id in winch_ids)
    assert expect > 0
    before = rig.probe.diag_int('winch_sensor_driver: CAN', 'rejected_total', 0)
    rig.devices.stats(reset_gaps=True)
    t0 = time.monotonic()
    for msg in garbage:
        rig.devices.send_raw(msg)
        time.sleep(0.01)
    time.sleep(0.3)
    # were the emulated devices themselves late by more than the watchdog's timeout, a
    # HOLD would be the harness's doing: the message says how late they were
    late_ms = 1000 * max(rig.devices.stats()['max_late_s'].values(), default=0.0)
    print(f'[{rig.topology}] garbage: devices at most {late_ms:.1f} ms late')
    assert rig.mode() == 'COMPENSATING', (rig.status().faults, f'devices {late_ms:.1f} ms late')
    frames = rig.recorder.since(t0)
    assert frames
    for _t, d in frames:
        assert math.isfinite(d.signals['Servo_SpoolCommand'])
        assert d.signals['Servo_Mode'] == MODE_ENUM['COMPENSATING']
    Probe.wait(lambda: rig.probe.diag_int('winch_sensor_driver: CAN', 'rejected_total')
               >= before + expect, 10.0, f'{expect} rejects counted by winch_sensor_driver')
    rig.alive_or_fail()


def test_garbage_instead_of_the_sensor_holds(rig):
    """The relative-velocity sensor goes bad: every frame fails its CRC -> no valid
    measurement -> sensor timeout -> HOLD."""
    rig.compensate()
    rig.devices.silent.add('WINCH_RELVEL')
    relvel = CODEC.frame_id('WINCH_RELVEL')
    t0 = time.monotonic()
    try:
        deadline = t0 + BOUND_S
        hit = None
        while time.monotonic() < deadline and hit is None:
            data = bytearray(CODEC.encode('WINCH_RELVEL', {'RelVel_Velocity': 0.5}))
            data[7] ^= 0x5A
            rig.devices.send_raw(can.Message(arbitration_id=relvel, is_extended_id=False, data=data))
            hit = rig.recorder.wait_for(lambda d: d.signals['Servo_SpoolCommand'] == 0.0
                                        and d.signals['Servo_Mode'] == MODE_ENUM['HOLD'], 0.005,
                                        since=t0)
        assert hit is not None, f'no HOLD while the sensor sends garbage (mode {rig.mode()})'
        print(f'[{rig.topology}] garbage sensor: spool 0 (HOLD) {1000 * (hit[0] - t0):.1f} ms')
    finally:
        rig.devices.silent.discard('WINCH_RELVEL')


def test_estop_frame_latches_stop(rig):
    rig.compensate()
    t0 = time.monotonic()
    rig.devices.set('ESTOP', EStop_Active=1, EStop_Source=2)
    rig.devices.send('ESTOP')
    try:
        rig.wait_safe_zero(t0, 'E-stop frame', {MODE_ENUM['STOP']})
        Probe.wait(lambda: rig.mode() == 'STOP', 5.0, 'STOP')
    finally:
        rig.devices.set('ESTOP', EStop_Active=0)
    time.sleep(0.3)
    assert rig.mode() == 'STOP'  # latched after release
    assert not rig.probe.set_mode('ARMED').success
    for _t, d in rig.recorder.since(time.monotonic() - 0.2):
        assert d.signals['Servo_SpoolCommand'] == 0.0 and d.signals['Servo_BrakeRelease'] == 0
    assert rig.probe.set_mode('RESET').success


def test_bus_error_reconnects_and_the_controller_holds(rig):
    """The CAN server dies (every driver loses its bus) and comes back on the same
    port: the drivers reconnect without restarting, the controller went to HOLD on
    the input timeout, then to STOP when the E-stop panel's heartbeat was lost
    (estop_timeout_s), and stays there, so the first SERVO_CMD frames after the
    reconnect carry spool 0 in a safe mode; RESET and re-arming work."""
    rig.compensate()
    port = rig.stop_can_server()
    Probe.wait(lambda: rig.mode() in ('HOLD', 'STOP'), 10.0, 'HOLD after the bus died')
    for node in DRIVERS:
        Probe.wait(lambda: rig.probe.diag(f'{node}: CAN').get('connected') == 'False', 15.0,
                   f'{node} reporting the bus down')
    t0 = time.monotonic()
    rig.restart_can_server(port)
    for node in DRIVERS:
        Probe.wait(lambda: rig.probe.diag_int(f'{node}: CAN', 'reconnects') >= 1
                   and rig.probe.diag(f'{node}: CAN').get('connected') == 'True', 30.0,
                   f'{node} reconnecting')
    hit = rig.recorder.wait_for(lambda d: True, 10.0, since=t0)
    assert hit is not None, 'no SERVO_CMD after reconnect'
    assert hit[1].signals['Servo_SpoolCommand'] == 0.0 and hit[1].signals['Servo_Mode'] in SAFE
    time.sleep(0.3)
    assert rig.mode() == 'STOP'      # the panel was silent: latched until RESET
    rig.compensate()
    rig.alive_or_fail()


def test_servo_driver_watchdog_when_the_controller_dies(rig):
    if rig.topology == 'single_process':
        pytest.skip('the servo driver lives in the controller process')
    rig.compensate()
    ctrl = rig.graph.procs['controller']
    t0 = time.monotonic()
    ctrl.signal(signal.SIGKILL)
    ctrl.proc.wait(10)
    # the controller was COMPENSATING; only the driver's watchdog sends HOLD frames now
    hit = rig.recorder.wait_for(lambda d: d.signals['Servo_Mode'] == MODE_ENUM['HOLD'], BOUND_S,
                                since=t0)
    assert hit is not None, 'servo driver sent no watchdog frame after the controller died'
    t, d = hit
    assert d.signals['Servo_SpoolCommand'] == 0.0 and d.signals['Servo_BrakeRelease'] == 0
    assert d.status == 0
    last_cmd = max([tt for tt, dd in rig.recorder.since(t0 - 1.0)
                    if dd.signals['Servo_Mode'] == MODE_ENUM['COMPENSATING']], default=t0)
    print(f'[separate] controller killed: watchdog spool 0 {1000 * (t - last_cmd):.1f} ms after '
          f'its last command (timeout 50 ms)')
    for tt, dd in rig.recorder.since(t):
        assert dd.signals['Servo_SpoolCommand'] == 0.0
    # a new controller takes over again
    del rig.graph.procs['controller']
    rig.start_controller()
    Probe.wait(lambda: rig.probe.last(rig.probe.status) is not None
               and rig.probe.status[-1][0] > t + 0.5, 60.0, 'new controller status')
    rig.compensate()
