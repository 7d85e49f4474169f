"""filtered_virtual: python-can's virtual bus with the receivers' filters applied by the
sender (the simulation CAN server's per-client bus, hcs_can.sim.filtered_virtual)."""
from __future__ import annotations

import itertools

import can
import pytest

from hcs_can.sim.filtered_virtual import FilteredVirtualBus

_names = itertools.count()


@pytest.fixture
def channel():
    return f'fv-test-{next(_names)}'


def only(can_id):
    return [{'can_id': can_id, 'can_mask': 0x7FF, 'extended': False}]


def frame(can_id, data=b'\x01\x02'):
    return can.Message(arbitration_id=can_id, is_extended_id=False, data=data)


def test_is_a_python_can_interface():
    # registered through python-can's plugin entry point (hcs_common/setup.py)
    assert 'filtered_virtual' in can.VALID_INTERFACES
    bus = can.Bus(interface='filtered_virtual', channel='fv-plugin', can_filters=only(0x100))
    try:
        assert isinstance(bus, FilteredVirtualBus)
    finally:
        bus.shutdown()


def test_a_frame_is_queued_only_for_receivers_whose_filters_take_it(channel):
    tx = FilteredVirtualBus(channel)
    a = FilteredVirtualBus(channel, can_filters=only(0x100))
    b = FilteredVirtualBus(channel, can_filters=only(0x200))
    everything = FilteredVirtualBus(channel)
    try:
        tx.send(frame(0x100))
        tx.send(frame(0x200))
        # what a receiver does not read is never queued for it (no wake-up in its thread)
        assert a.queue.qsize() == 1 and b.queue.qsize() == 1
        assert everything.queue.qsize() == 2
        assert a.recv(1.0).arbitration_id == 0x100
        assert b.recv(1.0).arbitration_id == 0x200
        assert [everything.recv(1.0).arbitration_id for _ in range(2)] == [0x100, 0x200]
        assert tx.queue.qsize() == 0  # not its own frames (receive_own_messages False)
    finally:
        for bus in (tx, a, b, everything):
            bus.shutdown()


def test_each_receiver_gets_its_own_copy(channel):
    tx = FilteredVirtualBus(channel)
    a = FilteredVirtualBus(channel)
    b = FilteredVirtualBus(channel)
    try:
        sent = frame(0x123, b'\xaa\xbb')
        tx.send(sent)
        ma, mb = a.recv(1.0), b.recv(1.0)
        assert ma is not mb and ma.data is not mb.data and ma.data is not sent.data
        ma.data[0] = 0
        assert mb.data == bytearray(b'\xaa\xbb') and sent.data == bytearray(b'\xaa\xbb')
        assert ma.is_rx and ma.channel == channel and ma.dlc == 2
    finally:
        for bus in (tx, a, b):
            bus.shutdown()


def test_plain_virtual_buses_on_the_channel_still_get_everything(channel):
    tx = FilteredVirtualBus(channel)
    plain = can.Bus(interface='virtual', channel=channel, can_filters=only(0x100))
    try:
        tx.send(frame(0x300))
        # a plain VirtualBus filters on receive, as python-can always did
        assert plain.queue.qsize() == 1
        assert plain.recv(0.05) is None
        plain.send(frame(0x100))
        filtered = FilteredVirtualBus(channel, can_filters=only(0x300))
        plain.send(frame(0x300))
        assert filtered.recv(1.0).arbitration_id == 0x300
        filtered.shutdown()
    finally:
        tx.shutdown()
        plain.shutdown()


def test_a_shut_down_receiver_is_forgotten(channel):
    tx = FilteredVirtualBus(channel)
    rx = FilteredVirtualBus(channel)
    rx.shutdown()
    try:
        tx.send(frame(0x100))          # no error, nobody left to queue for
        with pytest.raises(can.CanOperationError):
            rx.send(frame(0x100))
    finally:
        tx.shutdown()
