"""single_process: the controller and the three CAN drivers in one process on one
executor (lowest frame-in to frame-out latency; the separate executables stay).

Parameters: each node reads its own section of config/<node>.yaml (controller,
mru_driver, winch_sensor_driver, servo_driver), which this executable loads first;
config/single_process.yaml (or any --params-file / -p given on the command line)
comes after them and overrides. With the servo driver's `in_process_commands`
(true in single_process.yaml) the controller's commands reach the servo driver by a
direct call (still published on /hcs/servo/command), and the drivers' MruMotion,
WinchState and EStop reach the controller the same way (still published), so one
sensor frame becomes a servo frame inside one CAN receive thread. Executor: the nodes'
`executor` parameter (hcs_common.ros_helpers.run_nodes), which all four must agree on.
"""
from __future__ import annotations

import importlib
import sys

from hcs_common import paths
from hcs_common.ros_helpers import run_nodes

from hcs_drivers.nodes.driver_base import tune_process_for_latency
from hcs_drivers.nodes.mru_driver import MruDriver
from hcs_drivers.nodes.servo_driver import ServoDriver
from hcs_drivers.nodes.winch_sensor_driver import WinchSensorDriver

NODE_YAMLS = ('controller', 'mru_driver', 'winch_sensor_driver', 'servo_driver')


def controller_factory():
    try:
        mod = importlib.import_module('hcs_controller.nodes.controller_node')
    except ImportError as exc:
        raise ValueError(f'single_process: controller node not available ({exc})') from None
    return mod.ControllerNode()


def with_node_yamls(argv: list[str]) -> list[str]:
    """argv with --params-file config/<node>.yaml for every node, placed before any
    params file or -p of the caller so that those override."""
    files = []
    for name in NODE_YAMLS:
        path = paths.config_dir() / f'{name}.yaml'
        if not path.is_file():
            raise ValueError(f'single_process: parameter file {path} not found')
        files += ['--params-file', str(path)]
    argv = list(argv)
    if '--ros-args' in argv:
        i = argv.index('--ros-args') + 1
        return argv[:i] + files + argv[i:]
    return argv + ['--ros-args'] + files


class _Tee:
    """Stands in for a publisher: hands each message to the consumer in this process
    first (controller -> servo driver: the CAN frame leaves without a DDS hop or an
    executor wake-up; driver -> controller: the step runs in the CAN receive thread
    right after decoding), then publishes it as before for everyone else."""

    def __init__(self, publisher, direct):
        self._publisher = publisher
        self._direct = direct

    def publish(self, msg):
        self._direct(msg)
        self._publisher.publish(msg)

    def __getattr__(self, name):
        return getattr(self._publisher, name)


def wire_in_process(nodes) -> bool:
    """Connect controller -> servo driver directly when the servo driver's
    in_process_commands is true; False (topic path kept) when not possible."""
    ctrl = next((n for n in nodes if n.get_name() == 'controller'), None)
    servo = next((n for n in nodes if isinstance(n, ServoDriver)), None)
    if ctrl is None or servo is None or not servo.params.get('in_process_commands'):
        return False
    pub = getattr(ctrl, 'cmd_pub', None)
    if pub is None or not hasattr(pub, 'publish'):
        servo.get_logger().warning('controller has no cmd_pub: servo commands via the topic')
        return False
    ctrl.cmd_pub = _Tee(pub, servo.on_command)
    servo.take_commands_in_process()
    servo.get_logger().info('servo commands from the controller in this process (direct call)')
    mru = next((n for n in nodes if isinstance(n, MruDriver)), None)
    winch = next((n for n in nodes if isinstance(n, WinchSensorDriver)), None)
    if mru is not None and winch is not None and hasattr(ctrl, 'take_inputs_in_process'):
        on_mru, on_winch, on_estop = ctrl.take_inputs_in_process()
        mru.pub = _Tee(mru.pub, on_mru)
        winch.pub = _Tee(winch.pub, on_winch)
        winch.estop_pub = _Tee(winch.estop_pub, on_estop)
        ctrl.get_logger().info('MRU, winch and E-stop samples from the drivers in this process '
                               '(direct calls from their CAN receive threads)')
    return True


def main(args=None):
    argv = list(sys.argv if args is None else args)
    try:
        argv = with_node_yamls(argv)
    except ValueError as exc:
        print(f'[hcs] configuration error: {exc}', file=sys.stderr, flush=True)
        return 2
    tune_process_for_latency()
    made = []

    def keep(factory):
        def make():
            node = factory()
            made.append(node)
            if len(made) == 4:
                wire_in_process(made)
            return node
        return make
    return run_nodes([keep(f) for f in (controller_factory, MruDriver, WinchSensorDriver,
                                        ServoDriver)],
                     args=argv)


if __name__ == '__main__':
    raise SystemExit(main())
