"""plant_sim as a real process on a python-can-remote bus: device frames out, SERVO_CMD
in (spool follows, bad frames counted, watchdog), /hcs/sim/truth consistent, clean
SIGINT exit."""
from __future__ import annotations

import math
import os
import threading
import time

import can
import pytest

from hcs_can.codec import AliveCounter, CanCodec
from hcs_sim_tools.graph import Graph

pytestmark = pytest.mark.graph
rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from hcs_msgs.msg import PlantTruth  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

CODEC = CanCodec()


class TruthProbe:
    def __init__(self, domain_id):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node('plant_probe', context=self.ctx)
        self.truth, self.diag, self.level, self.message = [], {}, None, ''
        self.node.create_subscription(PlantTruth, '/hcs/sim/truth', self.truth.append, 100)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.th = threading.Thread(target=self._spin, daemon=True)
        self.th.start()

    def _spin(self):
        try:
            self.ex.spin()
        except Exception:  # noqa: BLE001
            pass

    def _on_diag(self, arr):
        for st in arr.status:
            if st.name == 'plant_sim':
                self.diag = {kv.key: kv.value for kv in st.values}
                self.level = st.level[0] if isinstance(st.level, bytes) else st.level
                self.message = st.message

    def close(self):
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)
        self.th.join(2.0)


def wait(pred, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.02)
    raise TimeoutError(what)


def test_plant_sim_node(tmp_path):
    g = Graph(tmp_path)
    probe = bus = None
    try:
        g.start_can()
        proc = g.start('hcs_plant_sim', 'plant_sim', 'plant_sim.yaml', can=True)
        probe = TruthProbe(g.domain.domain_id)
        bus = can.Bus(interface='remote', channel=g.can.url)
        seen = set()

        def frames():
            m = bus.recv(0.05)
            while m is not None:
                seen.add(CODEC.decode_message(m).name)
                m = bus.recv(0.0)
            return {'MRU_HEAVE', 'MRU_ATTITUDE', 'MRU_RATES', 'WINCH_RELVEL', 'WINCH_ENCODER',
                    'WINCH_PRESSURE', 'SERVO_STATUS'} <= seen
        wait(frames, 30.0, 'device frames on the bus')
        wait(lambda: len(probe.truth) > 20, 30.0, 'truth messages')
        for msg in list(probe.truth):
            assert msg.relative_velocity_mps == msg.payload_vz_mps - msg.target_deck_vz_mps
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in list(probe.truth)]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))

        # SERVO_CMD: hoist at 0.3, brake released, COMPENSATING
        counter = AliveCounter()
        stop = threading.Event()

        def sender():
            while not stop.is_set():
                bus.send(CODEC.make_message('SERVO_CMD', {'Servo_SpoolCommand': 0.3, 'Servo_Mode': 2,
                                                          'Servo_BrakeRelease': 1},
                                            counter=counter.next()))
                time.sleep(0.01)
        th = threading.Thread(target=sender, daemon=True)
        th.start()
        wait(lambda: probe.truth and abs(probe.truth[-1].spool_position - 0.3) < 0.01, 20.0, 'spool follows')
        wait(lambda: probe.truth[-1].rope_speed_mps < -0.1, 20.0, 'hoisting')
        # a corrupt command frame is rejected and counted
        good = CODEC.encode('SERVO_CMD', {'Servo_SpoolCommand': 0.3, 'Servo_Mode': 2}, counter=3)
        bad = bytearray(good)
        bad[7] ^= 0xFF
        bus.send(can.Message(arbitration_id=CODEC.frame_id('SERVO_CMD'), is_extended_id=False, data=bad))
        wait(lambda: int(float(probe.diag.get('commands_rejected', 0))) >= 1, 20.0, 'rejection counted')
        # commands stop: watchdog drives the spool to 0
        stop.set()
        th.join(1.0)
        wait(lambda: abs(probe.truth[-1].spool_position) < 0.01, 20.0, 'watchdog spool 0')
        assert proc.alive()
    finally:
        if bus is not None:
            bus.shutdown()
        if probe is not None:
            probe.close()
        codes = g.stop_all()
        g.domain.release()
    assert codes.get('plant_sim') == 0, codes


def test_non_finite_state_reports_fault_and_stops_truth(tmp_path):
    g = Graph(tmp_path)
    probe = None
    try:
        g.start_can()
        g.start('hcs_plant_sim', 'plant_sim', 'plant_sim.yaml', can=True,
                params={'fault_inject_nan_at_s': 3.0})
        probe = TruthProbe(g.domain.domain_id)
        wait(lambda: probe.diag.get('sim_time_s'), 30.0, 'diagnostics')
        wait(lambda: probe.level == 2, 30.0, 'FAULT on /diagnostics')
        assert probe.truth
        # truth stops at the fault (the state went NaN at 3.0 s): nothing later, no NaN
        assert max(m.sim_time_s for m in probe.truth) <= 3.0 + 0.0011
        assert all(math.isfinite(m.payload_z_m) for m in probe.truth)
        assert 'FAULT' in probe.message
    finally:
        if probe is not None:
            probe.close()
        g.stop_all()
        g.domain.release()
