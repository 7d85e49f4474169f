"""The mode set and the fault bits have one definition, hcs_common.modes; the DBC's
Servo_Mode value table, the ControllerStatus FAULT_* constants and the messages' mode
comments must say the same (ROS-free: message classes import without rclpy)."""
from __future__ import annotations

import re
from pathlib import Path

from hcs_can.codec import CanCodec
from hcs_common import modes
from hcs_msgs.msg import ControllerStatus

MSG_DIR = Path(__file__).resolve().parents[1] / 'src' / 'hcs_msgs' / 'msg'


def test_servo_mode_value_table_of_the_dbc_is_the_mode_set():
    sig = CanCodec().db.get_message_by_name('SERVO_CMD').get_signal_by_name('Servo_Mode')
    table = {int(k): str(v) for k, v in (sig.choices or {}).items()}
    assert table == {int(m): m.name for m in modes.Mode}, \
        f'config/hcs.dbc VAL_ 512 Servo_Mode {table} differs from hcs_common.modes.Mode'
    assert (sig.minimum, sig.maximum) == (0, max(modes.Mode)), \
        f'config/hcs.dbc Servo_Mode range [{sig.minimum}|{sig.maximum}] differs from the mode set'
    comment = ', '.join(f'{int(m)} {m.name}' for m in modes.Mode)
    assert sig.comment == comment, f'config/hcs.dbc CM_ SG_ 512 Servo_Mode: {sig.comment!r}'


def test_controller_status_fault_constants_are_the_fault_bits():
    msg = {n: getattr(ControllerStatus, n) for n in dir(ControllerStatus) if n.startswith('FAULT_')}
    mine = {'FAULT_' + name: bit for bit, name in modes.FLAG_NAMES.items()}
    diff = sorted(set(msg.items()) ^ set(mine.items()))
    assert msg == mine, (f'ControllerStatus.msg FAULT_* constants and hcs_common.modes differ in '
                         f'{diff} (rebuild with ./scripts/setup.sh after editing the .msg)')
    for name, bit in mine.items():
        assert getattr(modes, name) == bit
    bits = sorted(modes.FLAG_NAMES)
    assert all(b > 0 and b & (b - 1) == 0 for b in bits), f'fault flags are single bits: {bits}'
    assert modes.TIMEOUT_FLAGS & modes.FAULT_FLAGS == 0
    assert modes.FAULT_ESTOP & (modes.TIMEOUT_FLAGS | modes.FAULT_FLAGS) == 0
    assert modes.TIMEOUT_FLAGS | modes.FAULT_FLAGS | modes.FAULT_ESTOP == sum(bits)


def test_flag_names_in_bit_order():
    assert modes.flag_names(modes.FAULT_ESTOP | modes.FAULT_MRU_TIMEOUT) == ['MRU_TIMEOUT', 'ESTOP']
    assert modes.flag_names(0) == []


def test_message_mode_comments_list_the_mode_set():
    seen = 0
    for path in sorted(MSG_DIR.glob('*.msg')):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            m = re.search(r'\bIDLE\b(?:,\s*[A-Z_]+)*', line)
            if m:
                seen += 1
                names = tuple(x.strip() for x in m.group(0).split(','))
                assert names == modes.MODES, f'{path.name}:{n} lists modes {names}, not {modes.MODES}'
    assert seen >= 2     # ControllerStatus.mode, ServoCommand.mode
