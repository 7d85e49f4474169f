"""servo_driver: /hcs/servo/command (ServoCommand) -> SERVO_CMD frames; decodes
SERVO_STATUS; has its own watchdog.

Each command is sanitised (drivers.servo.ServoCommandCore: NaN -> 0 counted,
clamp to [-1, 1], mode enum, brake released only in COMPENSATING; spool 0 / STOP
while an ESTOP frame on the bus says active, whatever the controller sends) and
sent at once from the subscription callback. A watchdog thread sends spool 0 / HOLD /
brake engaged frames every `watchdog_resend_period_s` once
no command arrived for `watchdog_timeout_s`, and reports the trip on /diagnostics.

Input-to-output latency of the control stack: for every command computed from a fresh
measurement (ServoCommand.measurement_stamp_ns, the sensor frame's receive time in its
driver), the time until this driver hands the SERVO_CMD frame to the bus, on the ROS
clock; p50/p99/max over the last 2000 on /diagnostics (`input_to_output_*`). It leaves
out the bus itself (python-can-remote's relay here, the CAN wire on a vessel)."""
from __future__ import annotations

import threading
import time

import can
from hcs_msgs.msg import ServoCommand
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from hcs_can.codec import AliveCounter, FrameError
from hcs_common.latency_window import LatencyWindow
from hcs_common.ros_helpers import ERROR, OK, WARN, param, run_nodes

from hcs_drivers.servo_frames import MODE_ENUM, STATUS_OK, ServoCommandCore
from hcs_drivers.winch_frames import estop_fail_safe
from hcs_drivers.nodes.driver_base import CanDriverNode, tune_process_for_latency

PARAMS = [
    param('watchdog_timeout_s', 'double',
          'no /hcs/servo/command for this long -> spool 0, brake engaged', min=0.001,
          max=10.0),
    param('watchdog_resend_period_s', 'double',
          'period of the safe frames while the watchdog is tripped', min=0.001, max=10.0),
    param('in_process_commands', 'bool',
          'single_process only: take the commands of the controller in the same process by '
          'a direct call instead of the topic (one DDS hop less); ignored by servo_driver'),
]

# Best effort + depth 1: matches any publisher, and only the newest command matters.
CMD_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                     history=HistoryPolicy.KEEP_LAST)


class ServoDriver(CanDriverNode):
    def __init__(self, **kw):
        super().__init__('servo_driver', ('SERVO_STATUS', 'ESTOP'), PARAMS,
                         accept_repeat=estop_fail_safe, **kw)
        p = self.params
        self.core = ServoCommandCore(p['watchdog_timeout_s'], p['watchdog_resend_period_s'],
                                     time.monotonic())
        self._cmd_id = self.codec.frame_id('SERVO_CMD')
        self._alive = AliveCounter()
        self._lock = threading.Lock()
        self.encode_errors = 0
        self.send_failures = 0
        self.input_to_output = LatencyWindow()  # last 2000 measurement-triggered commands
        self.amp = {}
        self.amp_frames = 0
        self._reported_trips = 0
        self.in_process = False
        self.sub = self.create_subscription(ServoCommand, '/hcs/servo/command', self._on_command,
                                            CMD_QOS)
        self._wd_thread = threading.Thread(target=self._watchdog_loop, name='servo-watchdog',
                                           daemon=True)
        self._wd_thread.start()
        self.start_rx()

    def _send(self, signals: dict, status: int):
        # called with self._lock held: counter order == frame order
        try:
            data = self.codec.encode('SERVO_CMD', signals, counter=self._alive.next(), status=status)
        except FrameError:
            self.encode_errors += 1  # unreachable after sanitising; counted, never sent
            return
        msg = can.Message(arbitration_id=self._cmd_id, is_extended_id=False, data=data)
        if not self.bus.send(msg):
            self.send_failures += 1
            return False
        return True

    def take_commands_in_process(self) -> None:
        """single_process: commands come by direct calls of on_command(); the topic
        subscription goes, so no command is executed twice."""
        if self.sub is not None:
            self.destroy_subscription(self.sub)
            self.sub = None
        self.in_process = True

    def on_command(self, msg: ServoCommand):
        """Thread-safe: send the SERVO_CMD frame for one command now."""
        self._on_command(msg)

    def _on_command(self, msg: ServoCommand):
        with self._lock:
            signals, status = self.core.command(msg.spool_command, msg.mode, time.monotonic())
            sent = self._send(signals, status)
        if sent and msg.measurement_stamp_ns > 0:
            # sensor frame received in its driver -> this frame handed to the bus
            self.input_to_output.add((self.get_clock().now().nanoseconds - msg.measurement_stamp_ns) * 1e-9)

    def _watchdog_loop(self):
        while not self._stop.is_set():
            with self._lock:
                now = time.monotonic()
                out = self.core.check(now)
                if out is not None:
                    self._send(*out)
                wait = self.core.next_deadline(time.monotonic())
                tripped_now = self.core.watchdog_trips > self._reported_trips
                self._reported_trips = self.core.watchdog_trips
            if tripped_now and not self._stop.is_set() and self.context.ok():
                self.get_logger().warning(
                    f"no servo command for {self.core.timeout_s:.3f} s: spool 0, brake engaged")
                self.publish_diagnostics_now()
            self._stop.wait(max(wait, 0.0005))

    def on_frame(self, dec, stamp, t_s):
        s = dec.signals
        if dec.name == 'ESTOP':
            active = s['EStop_Active'] >= 0.5 or dec.status != 0
            with self._lock:
                out = self.core.set_estop(active)
                if out is not None:
                    self._send(*out)
            if out is not None:
                self.get_logger().error('E-stop on the bus: spool 0, STOP, brake engaged')
            return
        # SERVO_STATUS from the amplifier
        self.amp_frames += 1
        self.amp = {'amp_spool_position': s['ServoSt_SpoolPosition'],
                    'amp_watchdog_tripped': bool(round(s['ServoSt_WatchdogTripped'])),
                    'amp_command_clamped': bool(round(s['ServoSt_CommandClamped'])),
                    'amp_brake_engaged': bool(round(s['ServoSt_BrakeEngaged'])),
                    'amp_rejected_frames': int(round(s['ServoSt_RejectedFrames'])),
                    'amp_status': dec.status}

    def extra_diagnostics(self):
        st = self.core.stats()
        st.update(encode_errors=self.encode_errors, send_failures=self.send_failures,
                  amp_status_frames=self.amp_frames, in_process_commands=self.in_process)
        st.update(self.input_to_output.stats('input_to_output_'))
        st.update(self.amp)
        if self.core.estop_active:
            return ERROR, 'E-stop active: spool 0, STOP', st
        if self.core.tripped:
            return ERROR, 'servo watchdog tripped: no command, spool 0 sent', st
        if self.amp.get('amp_watchdog_tripped') or self.amp.get('amp_status'):
            return WARN, 'amplifier reports watchdog/status', st
        if self.core.non_finite or self.core.unknown_mode:
            return WARN, 'non-finite or invalid commands were replaced by 0', st
        return OK, '', st

    def close(self):
        # last word to the amplifier: spool 0, HOLD, brake engaged
        self._stop.set()
        if self._wd_thread.is_alive():
            self._wd_thread.join(2.0)
        with self._lock:
            self._send({'Servo_SpoolCommand': 0.0, 'Servo_Mode': MODE_ENUM['HOLD'],
                        'Servo_BrakeRelease': 0},
                       STATUS_OK)
        super().close()


def main(args=None):
    tune_process_for_latency()
    return run_nodes([ServoDriver], args=args)


if __name__ == '__main__':
    raise SystemExit(main())
