"""Shared helpers of the hcs_can unit tests: socketpairs and frame checks (no server)."""
from __future__ import annotations

import contextlib
import socket

import can

# frames of every kind python-can-remote's binary encoding carries
FRAMES = [can.Message(timestamp=123.25, arbitration_id=0x101, is_extended_id=False, data=[1, 2, 3]),
          can.Message(timestamp=124.5, arbitration_id=0x1ABCDE, is_extended_id=True, data=b''),
          can.Message(timestamp=2.0, arbitration_id=0x55, is_extended_id=False, is_remote_frame=True,
                      dlc=4),
          can.Message(timestamp=1.0, arbitration_id=0x7FF, is_extended_id=False, is_fd=True,
                      bitrate_switch=True, data=bytes(range(64)))]


@contextlib.contextmanager
def socket_pair():
    """A connected pair of local sockets (no listening socket), closed afterwards."""
    a, b = socket.socketpair()
    try:
        yield a, b
    finally:
        a.close()
        b.close()


def assert_receives(protocol, sent, timeout_s: float = 2.0):
    """`protocol` (a python-can-remote protocol) receives exactly `sent`, in order,
    timestamps included."""
    for m in sent:
        got = protocol.recv(timeout_s)
        assert isinstance(got, can.Message), got
        assert got.equals(m, timestamp_delta=None), (got, m)
        assert got.timestamp == m.timestamp
