"""Issue 12, items 1-3 against the real multi-process graph: one command authority,
latched trips, the E-stop heartbeat.

One graph for the whole file: plant_sim (the emulated amplifier), the three CAN drivers
and the controller as processes on a python-can-remote bus. This test process plays
the E-stop panel (its own bus client sends ESTOP at 20 Hz, so a case can press,
release or silence it; the plant's own panel is silent from t = 0 here, its silence
by parameter is the last case), records the SERVO_CMD and SERVO_STATUS frames on the
bus, and plays the rogues: a second rclpy publisher, a second CAN sender.
Each case starts COMPENSATING with a non-zero spool on the bus, injects its fault,
prints the detection time, asserts the safe outcome (spool 0 / brake engaged / latched
until RESET), and leaves the rig reset (RESET, ARMED, COMPENSATING works again).
Timing is printed, not asserted: a loaded 2-core machine; figures go to benchmarks."""
from __future__ import annotations

import math
import signal
import threading
import time

import can
import pytest

from hcs_can.codec import AliveCounter, CanCodec
from hcs_common import config
from hcs_common.paths import config_dir
from hcs_drivers.servo_frames import MODE_ENUM
from hcs_sim_tools.graph_spec import hcs_graph

pytestmark = pytest.mark.graph

rclpy = pytest.importorskip('rclpy')
from hcs_msgs.msg import EStop  # noqa: E402
from hcs_sim_tools.device_rig import DeviceRig  # noqa: E402
from hcs_sim_tools.device_sim import FrameRecorder  # noqa: E402
from hcs_sim_tools.probe import Probe  # noqa: E402

CODEC = CanCodec()
DEVICE_PRIORITY = 40
BOUND_S = 3.0            # generous: what "within the stated time" means on this machine
SAFE = {MODE_ENUM['HOLD'], MODE_ENUM['FAULT'], MODE_ENUM['STOP']}
PANEL_HZ = 20
# input watchdogs of 100 ms (as test_faults_controller): a hiccup of this loaded machine
# must not HOLD the loop before the fault is injected
CONTROLLER_PARAMS = {'mru_timeout_s': 0.1, 'sensor_timeout_s': 0.1}


def _yaml(node: str) -> dict:
    return config.load_yaml(config_dir() / f'{node}.yaml')[node]['ros__parameters']


MAX_OUTPUT_STEP = _yaml('controller')['max_output_step']
ESTOP_TIMEOUT_S = _yaml('servo_driver')['estop_timeout_s']


def graph_spec(plant_params: dict):
    return hcs_graph('separate', plant=True, tuner=False, recorder=False, operator=False,
                     overrides={'controller': CONTROLLER_PARAMS, 'plant_sim': plant_params})


# the amplifier reports its brake engaged within this of the first safe command (two of
# its status periods and the emulated brake's own delay, with margin for a loaded machine)
AMP_BRAKE_BOUND_S = 0.3

class Rig(DeviceRig):
    """DeviceRig over the plant graph: the devices are the E-stop panel only; the
    recorder keeps SERVO_CMD and the amplifier's SERVO_STATUS."""

    def __init__(self, tmp):
        super().__init__(tmp, graph_spec({'estop_silent_at_s': 0.0}), {'ESTOP': PANEL_HZ},
                         device_priority=DEVICE_PRIORITY, initial={'ESTOP': {'EStop_Active': 0}})

    def open_can(self):
        super().open_can()
        self.recorder.stop()
        self.recorder.bus.shutdown()
        url = self.graph.can.url
        names = ('SERVO_CMD', 'SERVO_STATUS')
        self.recorder = FrameRecorder(can.Bus(interface='remote', channel=url,
                                              can_filters=CODEC.acceptance_filters(names)),
                                      names=names).start()

    # -- reading the bus and the graph --------------------------------------
    def status(self):
        return self.probe.last(self.probe.status)

    def mode(self) -> str:
        st = self.status()
        return st.mode if st else ''

    def cmds(self, since: float) -> list:
        return [(t, d) for t, d in self.recorder.since(since) if d.name == 'SERVO_CMD']

    def amp(self, since: float) -> list:
        return [(t, d) for t, d in self.recorder.since(since) if d.name == 'SERVO_STATUS']

    def wait_frame(self, name: str, pred, timeout_s: float, since: float):
        return self.recorder.wait_for(lambda d: d.name == name and pred(d.signals), timeout_s,
                                      since=since)

    def request(self, mode: str):
        # a controller that has just (re)started can lose the first answer: ask again
        try:
            return self.probe.set_mode(mode, timeout_s=3.0)
        except TimeoutError:
            return None

    def compensate(self):
        """From wherever the controller is to COMPENSATING with a non-zero spool on the
        bus: RESET a safe mode, arm, compensate (RESET again when the actuator is latched)."""
        def ready():
            m = self.mode()
            if m in ('HOLD', 'FAULT', 'STOP'):
                self.request('RESET')
            if self.mode() in ('IDLE', ''):
                self.request('ARMED')
            if self.mode() == 'ARMED':
                r = self.request('COMPENSATING')
                if r is not None and not r.success and 'RESET' in r.message:
                    self.request('RESET')        # the servo driver or amplifier latched
            return self.mode() == 'COMPENSATING'
        deadline = time.monotonic() + 90.0
        while True:
            Probe.wait(ready, 45.0, f'COMPENSATING (mode {self.mode()}, faults '
                       f'{self.status().faults if self.status() else None})', interval_s=0.2)
            t0 = time.monotonic()
            hit = self.wait_frame('SERVO_CMD', lambda s: s['Servo_Mode'] == MODE_ENUM['COMPENSATING']
                                  and s['Servo_BrakeRelease'] == 1
                                  and abs(s['Servo_SpoolCommand']) > 0.02, 5.0, t0)
            if hit is not None:
                return hit
            assert time.monotonic() < deadline, \
                f'no released SERVO_CMD while COMPENSATING (mode {self.mode()})'

    def wait_safe(self, t0: float, what: str, modes=SAFE) -> float:
        hit = self.wait_frame('SERVO_CMD', lambda s: s['Servo_SpoolCommand'] == 0.0
                              and s['Servo_BrakeRelease'] == 0 and s['Servo_Mode'] in modes,
                              BOUND_S, t0)
        assert hit is not None, f'{what}: no spool-0 / brake SERVO_CMD within {BOUND_S} s ' \
                                f'(controller {self.mode()})'
        print(f'{what}: spool 0, brake engaged ({_mode(hit[1])}) after '
              f'{1000 * (hit[0] - t0):.1f} ms')
        return hit[0]

    def assert_held(self, since: float, what: str, until: float | None = None):
        """No SERVO_CMD released the brake or moved the spool since `since`, and the
        amplifier reported its brake engaged."""
        frames = [(t, d) for t, d in self.cmds(since) if until is None or t <= until]
        assert frames, f'{what}: no SERVO_CMD frames at all'
        bad = [(round(t - since, 3), d.signals) for t, d in frames
               if d.signals['Servo_BrakeRelease'] or d.signals['Servo_SpoolCommand'] != 0.0]
        assert not bad, f'{what}: released / non-zero frames {bad[:3]}'
        # the amplifier's status frames: a frame sent just before it took the first safe
        # command still shows the old state, so the brake must be reported engaged within
        # AMP_BRAKE_BOUND_S of `since` and in every status from then on
        amp = [(t, d) for t, d in self.amp(since) if until is None or t <= until]
        assert amp, f'{what}: no SERVO_STATUS frames'
        engaged_t = next((t for t, d in amp if d.signals['ServoSt_BrakeEngaged'] == 1), None)
        assert engaged_t is not None and engaged_t - since <= AMP_BRAKE_BOUND_S, \
            (what, 'brake not reported engaged', [(round(t - since, 3), d.signals) for t, d in amp[:3]])
        released = [round(t - since, 3) for t, d in amp
                    if t >= engaged_t and d.signals['ServoSt_BrakeEngaged'] != 1]
        assert not released, (what, 'brake reported released again at', released[:5])

    def driver(self, key: str, default=-1):
        return self.probe.diag_int('servo_driver: CAN', key, default)


def _mode(d) -> str:
    return [k for k, v in MODE_ENUM.items() if v == d.signals['Servo_Mode']][0]


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    r = Rig(tmp_path_factory.mktemp('safety_authority'))
    try:
        yield r
    finally:
        r.close()


def _publish_for(duration_s: float, period_s: float, fn):
    stop = time.monotonic() + duration_s
    while time.monotonic() < stop:
        fn()
        time.sleep(period_s)


def test_rogue_servo_command_publisher_is_refused_and_latches(rig):
    rig.compensate()
    refused0 = rig.driver('commands_refused', 0)
    t0 = time.monotonic()
    # a second rclpy publisher (this process) with its own token: as a controller would
    # send, ARMED first, then COMPENSATING at 100 Hz
    rig.probe.publish_command(0.0, 'ARMED')
    th = threading.Thread(target=_publish_for, args=(1.0, 0.01, lambda: rig.probe.publish_command(
        0.8, 'COMPENSATING')), daemon=True)
    th.start()
    t_safe = rig.wait_safe(t0, 'rogue /hcs/servo/command publisher', {MODE_ENUM['FAULT']})
    th.join(5.0)
    Probe.wait(lambda: rig.mode() == 'FAULT' and 'ACTUATOR' in rig.status().faults, 10.0,
               'controller FAULT (ACTUATOR)')
    Probe.wait(lambda: rig.driver('commands_refused', 0) > refused0, 10.0,
               'refusals counted on /diagnostics')
    d = rig.probe.diag('servo_driver: CAN')
    print(f"rogue publisher: refused {int(d['commands_refused']) - refused0} "
          f"(second_source {d['refused_second_source']}), latched {d['latched']}")
    assert d['latched'] != 'none'
    # the rogue is gone: it stays latched until RESET
    t_quiet = time.monotonic()
    time.sleep(1.0)
    rig.assert_held(t_safe, 'after the rogue publisher')
    assert rig.mode() == 'FAULT' and rig.probe.diag('servo_driver: CAN')['latched'] != 'none'
    assert rig.cmds(t_quiet)
    rig.compensate()


def test_rogue_can_sender_latches_the_amplifier(rig):
    rig.compensate()
    cmd_id = CODEC.frame_id('SERVO_CMD')
    counter = AliveCounter()
    for _ in range(7):
        counter.next()                  # out of step with the servo driver's counter
    t0 = time.monotonic()

    def rogue_frame():
        data = CODEC.encode('SERVO_CMD', {'Servo_SpoolCommand': 0.9, 'Servo_Mode': MODE_ENUM['COMPENSATING'],
                                          'Servo_BrakeRelease': 1}, counter=counter.next())
        rig.devices.send_raw(can.Message(arbitration_id=cmd_id, is_extended_id=False, data=data))
    _publish_for(0.5, 0.01, rogue_frame)
    hit = rig.wait_frame('SERVO_STATUS', lambda s: s['ServoSt_FaultLatched'] == 1
                         and s['ServoSt_BrakeEngaged'] == 1, BOUND_S, t0)
    assert hit is not None, 'the amplifier did not latch on a second SERVO_CMD sender'
    print(f'rogue CAN sender: amplifier latched, brake engaged after {1000 * (hit[0] - t0):.1f} ms')
    Probe.wait(lambda: rig.mode() == 'FAULT' and 'ACTUATOR' in rig.status().faults, 10.0,
               'controller FAULT (ACTUATOR: amplifier fault latched)')
    t1 = time.monotonic()
    time.sleep(1.0)
    amp = rig.amp(t1)
    assert amp and all(d.signals['ServoSt_FaultLatched'] == 1 and d.signals['ServoSt_BrakeEngaged'] == 1
                       for _t, d in amp), 'the amplifier released without RESET'
    Probe.wait(lambda: int(float(rig.probe.diag('plant_sim').get('rejected_counter_jump', 0))) > 0
               or int(float(rig.probe.diag('plant_sim').get('rejected_counter', 0))) > 0, 10.0,
               'counter refusals on the plant diagnostics')
    rig.compensate()                    # RESET -> IDLE frames clear it; compensating again
    assert rig.amp(time.monotonic() - 0.5)[-1][1].signals['ServoSt_FaultLatched'] == 0


def test_rogue_estop_publisher_releases_nothing(rig):
    rig.compensate()
    rogue = rig.probe.node.create_publisher(EStop, '/hcs/safety/estop', 10)
    stop = threading.Event()

    def released():
        while not stop.is_set():
            rogue.publish(EStop(active=False, source='rogue'))
            time.sleep(0.005)
    th = threading.Thread(target=released, daemon=True)
    th.start()
    try:
        t0 = time.monotonic()
        rig.devices.set('ESTOP', EStop_Active=1)
        rig.devices.send('ESTOP')
        t_safe = rig.wait_safe(t0, 'E-stop pressed beside a rogue "released" publisher',
                               {MODE_ENUM['STOP']})
        Probe.wait(lambda: rig.mode() == 'STOP', 5.0, 'controller STOP')
        for _ in range(5):               # the rogue's "released" does not let RESET through
            r = rig.request('RESET')
            assert r is not None and not r.success, r
            time.sleep(0.1)
        assert rig.mode() == 'STOP'
        rig.assert_held(t_safe, 'E-stop pressed, rogue releasing')
        # the counter reaches /diagnostics with the controller's next report
        Probe.wait(lambda: rig.probe.diag_int('controller', 'estop_releases_held', 0) > 0, 10.0,
                   'held "released" messages counted on /diagnostics')
        held = rig.probe.diag_int('controller', 'estop_releases_held', 0)
        print(f'rogue E-stop publisher: {held} "released" messages held, RESET refused')
    finally:
        stop.set()
        th.join(2.0)
        rig.devices.set('ESTOP', EStop_Active=0)
        rig.probe.node.destroy_publisher(rogue)
    rig.compensate()


def test_controller_stall_trips_latches_and_reengages_without_a_jump(rig):
    rig.compensate()
    ctrl = rig.graph.procs['controller']
    t0 = time.monotonic()
    ctrl.signal(signal.SIGSTOP)
    try:
        t_safe = rig.wait_safe(t0, 'controller SIGSTOP (servo watchdog)')
        while time.monotonic() < t0 + 0.5:
            time.sleep(0.01)
    finally:
        ctrl.signal(signal.SIGCONT)
    t_cont = time.monotonic()
    Probe.wait(lambda: rig.mode() in ('HOLD', 'FAULT'), 10.0, 'controller out of COMPENSATING')
    time.sleep(1.0)
    rig.assert_held(t_safe, 'after SIGCONT, before RESET')
    assert rig.mode() in ('HOLD', 'FAULT'), rig.mode()
    print(f'controller stall: left COMPENSATING for {rig.mode()} ({rig.status().faults}) '
          f'after SIGCONT; watchdog latched {rig.probe.diag("servo_driver: CAN")["latched"]}')
    t_re = time.monotonic()
    rig.compensate()
    time.sleep(1.0)
    frames = [d.signals['Servo_SpoolCommand'] for _t, d in rig.cmds(t_re)]
    steps = [abs(b - a) for a, b in zip(frames, frames[1:])]
    first = next((abs(d.signals['Servo_SpoolCommand']) for _t, d in rig.cmds(t_re)
                  if d.signals['Servo_BrakeRelease']), None)
    peak = max(steps)
    print(f're-engaged after RESET: first released spool {first:.4f}, peak step {peak:.4f} '
          f'per frame (max_output_step {MAX_OUTPUT_STEP}) over {len(frames)} frames; '
          f'{1000 * (t_cont - t0):.0f} ms stopped')
    assert first <= MAX_OUTPUT_STEP + 1e-3
    assert peak <= MAX_OUTPUT_STEP + 1e-3


def test_servo_driver_killed_and_restarted_while_compensating(rig):
    rig.compensate()
    proc = rig.graph.procs['servo_driver']
    t0 = time.monotonic()
    proc.signal(signal.SIGKILL)
    proc.proc.wait(10)
    hit = rig.wait_frame('SERVO_STATUS', lambda s: s['ServoSt_BrakeEngaged'] == 1
                         and s['ServoSt_FaultLatched'] == 1, BOUND_S, t0)
    assert hit is not None, 'the amplifier did not time out and latch'
    print(f'servo driver SIGKILL: amplifier timeout latched, brake engaged after '
          f'{1000 * (hit[0] - t0):.1f} ms')
    Probe.wait(lambda: rig.mode() == 'FAULT' and 'ACTUATOR' in rig.status().faults, 10.0,
               'controller FAULT (ACTUATOR: servo status lost)')
    print(f'controller: {rig.mode()} ({rig.status().faults}) '
          f'{1000 * (time.monotonic() - t0):.0f} ms after the kill (or sooner)')
    del rig.graph.procs['servo_driver']
    t_restart = time.monotonic()
    rig.graph.start_node(rig.spec.node('servo_driver'))
    Probe.wait(lambda: rig.cmds(t_restart), 60.0, 'SERVO_CMD from the restarted driver')
    time.sleep(1.0)
    rig.assert_held(t_restart, 'after the servo driver restart, before RESET')
    rig.compensate()


def test_estop_released_while_the_controller_is_down_stays_latched(rig):
    rig.compensate()
    ctrl = rig.graph.procs['controller']
    ctrl.signal(signal.SIGKILL)
    ctrl.proc.wait(10)
    t0 = time.monotonic()
    rig.devices.set('ESTOP', EStop_Active=1)
    rig.devices.send('ESTOP')
    t_safe = rig.wait_safe(t0, 'E-stop with the controller down', {MODE_ENUM['STOP']})
    time.sleep(0.3)
    rig.devices.set('ESTOP', EStop_Active=0)
    del rig.graph.procs['controller']
    rig.graph.start_node(rig.spec.node('controller'))
    Probe.wait(lambda: rig.probe.status and rig.probe.status[-1][0] > t0 + 0.5, 60.0,
               'the new controller')
    def armed():
        if rig.mode() == 'IDLE':
            rig.request('ARMED')
        return rig.mode() == 'ARMED'
    Probe.wait(armed, 30.0, 'the new controller ARMED', interval_s=0.2)
    r = rig.request('COMPENSATING')
    assert r is not None and not r.success and 'latched' in r.message, r
    print(f'E-stop released while the controller was down: COMPENSATING refused: {r.message}')
    time.sleep(0.5)
    rig.assert_held(t_safe, 'E-stop released, new controller, before RESET')
    rig.compensate()


def test_silent_estop_panel_is_stop_latched(rig):
    rig.compensate()
    t0 = time.monotonic()
    rig.devices.silent.add('ESTOP')
    try:
        t_safe = rig.wait_safe(t0, f'silent E-stop panel (timeout {ESTOP_TIMEOUT_S} s)',
                               {MODE_ENUM['STOP']})
        Probe.wait(lambda: rig.mode() == 'STOP', 5.0, 'controller STOP (panel_silent)')
        Probe.wait(lambda: rig.probe.diag('servo_driver: CAN').get('latched') == 'estop_silent',
                   5.0, 'servo driver latched estop_silent')
    finally:
        rig.devices.silent.discard('ESTOP')
    time.sleep(1.0)                      # the panel is back: still latched
    rig.assert_held(t_safe, 'panel back, before RESET')
    assert rig.mode() == 'STOP'
    rig.compensate()


def test_plant_panel_falls_silent_by_parameter(rig):
    """The plant's own panel (estop_silent_at_s): the E-stop chain as the demo runs it."""
    rig.devices.silent.add('ESTOP')      # the test's panel off, the plant's on until 20 s
    plant = rig.graph.procs['plant_sim']
    plant.signal(signal.SIGINT)
    plant.proc.wait(20)
    del rig.graph.procs['plant_sim']
    rig.spec = rig.spec.with_params('plant_sim', {'estop_silent_at_s': 20.0})
    t_start = time.monotonic()
    rig.graph.start_node(rig.spec.node('plant_sim'))
    t_comp = rig.compensate()[0]
    hit = rig.wait_frame('SERVO_CMD', lambda s: s['Servo_Mode'] == MODE_ENUM['STOP']
                         and s['Servo_SpoolCommand'] == 0.0, 60.0, t_comp)
    assert hit is not None, 'no STOP after the plant panel fell silent'
    Probe.wait(lambda: rig.mode() == 'STOP', 5.0, 'controller STOP')
    sim_t = float(rig.probe.diag('plant_sim').get('sim_time_s', math.nan))
    print(f'plant panel silent at sim 20.0 s: STOP on the bus {hit[0] - t_start:.2f} s after the '
          f'plant start (sim now {sim_t:.1f} s)')
    time.sleep(0.5)
    rig.assert_held(hit[0], 'plant panel silent')
    r = rig.request('RESET')
    assert r is not None and not r.success       # the panel is still silent
