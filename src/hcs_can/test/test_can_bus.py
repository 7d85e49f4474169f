import can
import pytest

from hcs_can.bus import BusConfigError, SupervisedBus, open_bus


def test_unknown_interface_is_clear():
    with pytest.raises(BusConfigError, match="unknown CAN interface 'vcanz'"):
        SupervisedBus('vcanz', 'x')
    with pytest.raises(BusConfigError, match='off this machine'):
        open_bus('udp_multicast', '239.0.0.1')


def test_virtual_roundtrip_and_reconnect():
    a = SupervisedBus('virtual', 'hcs_test_bus', reconnect_backoff_s=0.0)
    b = SupervisedBus('virtual', 'hcs_test_bus', reconnect_backoff_s=0.0)
    try:
        assert a.send(can.Message(arbitration_id=0x10, data=b'\x01', is_extended_id=False))
        msg = b.recv(timeout=1.0)
        assert msg is not None and msg.arbitration_id == 0x10
        b.inject_fault('cable pulled')
        assert not b.connected and b.bus_errors == 1
        b.recv(timeout=0.1)  # the next call reopens the bus
        assert b.connected and b.reconnects == 1
        assert a.send(can.Message(arbitration_id=0x11, data=b'\x02', is_extended_id=False))
        msg = b.recv(timeout=1.0)
        assert msg is not None and msg.arbitration_id == 0x11
    finally:
        a.shutdown()
        b.shutdown()


def test_acceptance_filters_pass_only_the_named_frames():
    from hcs_can.codec import CanCodec
    codec = CanCodec()
    tx = SupervisedBus('virtual', 'hcs_filter_bus', reconnect_backoff_s=0.0)
    rx = SupervisedBus('virtual', 'hcs_filter_bus', reconnect_backoff_s=0.0,
                       can_filters=codec.acceptance_filters(('SERVO_CMD',)))
    none = SupervisedBus('virtual', 'hcs_filter_bus', reconnect_backoff_s=0.0,
                         can_filters=codec.acceptance_filters(()))
    try:
        cmd = codec.frame_id('SERVO_CMD')
        for fid, ext in ((codec.frame_id('MRU_HEAVE'), False), (cmd, True), (cmd, False), (0x7E0, False)):
            assert tx.send(can.Message(arbitration_id=fid, is_extended_id=ext, data=bytes(8)))
        got = []
        while (m := rx.recv(timeout=0.2)) is not None:
            got.append((m.arbitration_id, m.is_extended_id))
        assert got == [(cmd, False)]
        assert none.recv(timeout=0.2) is None
    finally:
        for b in (tx, rx, none):
            b.shutdown()


def test_acceptance_filters_unknown_frame_name_is_an_error():
    from hcs_can.codec import CanCodec
    with pytest.raises(KeyError):
        CanCodec().acceptance_filters(('NO_SUCH_FRAME',))
