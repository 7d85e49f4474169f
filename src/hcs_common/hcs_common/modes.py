"""The mode set and the fault bits: the one definition every package imports (ROS-free).

Modes are the controller's safety states (CONTRACTS.md). Their integer values are the
Servo_Mode value table of SERVO_CMD in config/hcs.dbc; the messages carry the names
(ControllerStatus.mode, ServoCommand.mode). HOLD, FAULT and STOP are the safe state:
spool 0 and brake engaged.

Fault bits are the `fault_flags` bit set of hcs_msgs/ControllerStatus; its FAULT_*
constants hold the same values. test/test_mode_set.py checks the DBC value table, the
message constants and the messages' mode comments against this module.
"""
from __future__ import annotations

from enum import IntEnum


class Mode(IntEnum):
    IDLE = 0
    ARMED = 1
    COMPENSATING = 2
    HOLD = 3
    FAULT = 4
    STOP = 5


MODES = tuple(m.name for m in Mode)
MODE_ENUM = {m.name: int(m) for m in Mode}   # name -> Servo_Mode value
SAFE_MODES = (Mode.HOLD, Mode.FAULT, Mode.STOP)
SAFE_MODE_NAMES = tuple(m.name for m in SAFE_MODES)

FAULT_MRU_TIMEOUT = 1
FAULT_SENSOR_TIMEOUT = 2
FAULT_NON_FINITE = 4
FAULT_INVALID_STATUS = 8
FAULT_ROPE_LENGTH = 16
FAULT_ROPE_SPEED = 32
FAULT_OVER_PRESSURE = 64
FAULT_ESTOP = 128
FAULT_BAD_SETPOINT = 256
# the actuator is not doing what is commanded (servo driver or amplifier latched, brake
# held, status lost): hcs_controller.actuator
FAULT_ACTUATOR = 1024

# bit -> name without the FAULT_ prefix, from the constants above (defined before the masks)
FLAG_NAMES = {value: name[len('FAULT_'):] for name, value in dict(globals()).items()
              if name.startswith('FAULT_')}
TIMEOUT_FLAGS = FAULT_MRU_TIMEOUT | FAULT_SENSOR_TIMEOUT
FAULT_FLAGS = (FAULT_NON_FINITE | FAULT_INVALID_STATUS | FAULT_ROPE_LENGTH | FAULT_ROPE_SPEED
               | FAULT_OVER_PRESSURE | FAULT_BAD_SETPOINT | FAULT_ACTUATOR)


def flag_names(flags: int) -> list[str]:
    """Names of the bits set in `flags`, in bit order."""
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]
