"""Synthetic hcs runs for tests and benchmarks (needs the message packages, no rclpy.init).

`synthetic_run(path)` writes an MCAP with the contract topics of a run whose figures are
known in closed form: the deck/tip disturbance is a sine of amplitude A (RMS A/sqrt 2), the
payload's relative velocity is setpoint + a residual sine of amplitude r, so over the
scoring window compensation_ratio = 1 - r/A exactly (same frequency, whole periods).
"""
from __future__ import annotations

import math

from rclpy.serialization import serialize_message

from hcs_bag.bag_writer import BagWriter
from hcs_bag.qos import Qos, qos_yaml
from hcs_bag.schema import TopicInfo

T0_NS = 1_700_000_000 * 10**9


def synthetic_messages(duration_s=40.0, rate_hz=50.0, disturbance_amp=0.8, residual_amp=0.08,
                       period_s=8.0, timeline=((0.0, 'IDLE'), (2.0, 'ARMED'), (4.0, 'COMPENSATING'),
                                               (36.0, 'HOLD')),
                       setpoint_steps=((20.0, -0.3),), saturate=((25.0, 26.0),)):
    """Yield (topic, type, cdr bytes, t_ns) in time order."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from hcs_msgs.msg import ControllerStatus, PlantTruth, ServoCommand, TuningReport
    w = 2 * math.pi / period_s
    n = int(duration_s * rate_hz)
    decoded = rejected = 0
    gains = [1.0, 0.1, 0.0]
    for k in range(n):
        t = k / rate_hz
        t_ns = T0_NS + int(round(t * 1e9))
        mode = [m for ts, m in timeline if ts <= t][-1]
        comp = mode == 'COMPENSATING'
        sp = 0.0
        for ts, v in setpoint_steps:
            if comp and t >= ts:
                sp = v
        stamp_sec, stamp_ns = divmod(t_ns, 10**9)
        tr = PlantTruth()
        tr.header.stamp.sec, tr.header.stamp.nanosec = stamp_sec, stamp_ns
        tr.crane_tip_vz_mps = disturbance_amp * math.sin(w * t)
        tr.crane_tip_z_m = -disturbance_amp / w * math.cos(w * t)
        tr.target_deck_vz_mps = 0.0
        tr.relative_velocity_mps = sp + (residual_amp * math.sin(w * t) if comp else tr.crane_tip_vz_mps)
        tr.payload_vz_mps = tr.relative_velocity_mps
        tr.payload_z_m = tr.crane_tip_z_m - 20.0 + sp * (t - 20.0 if t > 20.0 else 0.0)
        tr.rope_length_m = 20.0 - sp * (t - 20.0 if t > 20.0 else 0.0)
        tr.swing_alpha_rad = math.pi / 2 + 0.01 * math.sin(1.3 * t)   # pi/2 = hanging down
        tr.swing_beta_rad = math.pi / 2 + 0.005 * math.cos(0.7 * t)
        tr.target_deck_z_m = -45.0
        tr.crane_tip_z_m += 35.0
        tr.wave_elevation_m = 0.5 * math.sin(w * t)
        yield '/hcs/sim/truth', 'hcs_msgs/msg/PlantTruth', serialize_message(tr), t_ns
        st = ControllerStatus()
        st.header = tr.header
        st.setpoint_mps, st.measurement_mps = sp, tr.relative_velocity_mps
        st.error_mps = sp - st.measurement_mps
        sat = any(a <= t < b for a, b in saturate)
        st.output = 1.0 if sat else 0.3 * math.sin(w * t)
        st.compensating, st.mode = comp, mode
        if abs(t - 30.0) < 1e-9:
            gains = [1.5, 0.2, 0.01]
        st.kp, st.ki, st.kd = gains
        yield '/hcs/controller/status', 'hcs_msgs/msg/ControllerStatus', serialize_message(st), t_ns + 1000
        sc = ServoCommand()
        sc.header, sc.spool_command, sc.mode = tr.header, st.output, mode
        yield '/hcs/servo/command', 'hcs_msgs/msg/ServoCommand', serialize_message(sc), t_ns + 2000
        if k % int(rate_hz) == 0:   # 1 Hz
            decoded += 200
            rejected += 1 if 10 <= t < 12 else 0
            d = DiagnosticArray()
            d.header = tr.header
            d.status = [DiagnosticStatus(name='winch_sensor_driver', values=[
                KeyValue(key='accepted', value=str(decoded)),
                KeyValue(key='rejected_total', value=str(rejected)),
                KeyValue(key='rejected_checksum', value=str(rejected))])]
            yield '/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', serialize_message(d), t_ns + 3000
            tu = TuningReport()
            tu.header = tr.header
            tu.generation = int(t)
            tu.best_objective = 10.0 / (1 + t)
            tu.applied = abs(t - 30.0) < 1e-9
            tu.active_kp, tu.active_ki, tu.active_kd = gains
            yield '/hcs/tuner/report', 'hcs_msgs/msg/TuningReport', serialize_message(tu), t_ns + 4000


def dds_aligned(data: bytes) -> bytes:
    """CDR bytes as DDS delivers them (Fast DDS pads the payload to a multiple of 4),
    i.e. as a recording holds them; rclpy's serialize_message does not pad."""
    return data + b'\0' * (-len(data) % 4)


def synthetic_run(path: str, **kw) -> dict:
    """Write the synthetic run to `path`; returns {topic: count}."""
    counts: dict[str, int] = {}
    w = BagWriter(path, clock=lambda: 0)
    for topic, typ, data, t_ns in synthetic_messages(**kw):
        if topic not in w.topics:
            w.add_topic(TopicInfo.from_installed(topic, typ, qos_yaml([Qos()])))
        w.write(topic, dds_aligned(data), t_ns + 100_000, t_ns)
        counts[topic] = counts.get(topic, 0) + 1
    w.close()
    return counts
