"""Direct delivery in the CAN server: frames written exactly as python-can-remote frames
them (its own client protocol decodes them), and a receiver that stops reading loses
frames instead of blocking the sender."""
from __future__ import annotations

import socket
import sys
import time
from pathlib import Path

import can
import pytest

# python-can-remote's own protocol over socketpairs: no server, no listening socket
pytest.importorskip('can_remote')
from can_remote.protocol import RemoteProtocolBase  # noqa: E402
from can_remote.websocket import WebSocket  # noqa: E402

from hcs_can.sim import direct_delivery as can_direct_delivery  # noqa: E402
from hcs_can.sim.filtered_virtual import FilteredVirtualBus  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from can_test_helpers import FRAMES, assert_receives, socket_pair  # noqa: E402


class ServerSide:
    """What the writer needs of python-can-remote's RemoteServerProtocol."""

    def __init__(self, sock):
        self._ws = WebSocket(None, 'can.binary+json.v1', sock=sock)  # server side: unmasked
        self._use_binary = True


def client_protocol(sock):
    ws = WebSocket(None, 'can.binary+json.v1', sock=sock)
    return RemoteProtocolBase(ws)


def test_frames_decode_with_the_remote_clients_own_protocol():
    with socket_pair() as (a, b):
        deliver = can_direct_delivery._frame_writer(ServerSide(a))
        assert deliver is not None
        for m in FRAMES:
            deliver(m)
        assert_receives(client_protocol(b), FRAMES)


def test_a_receiver_that_stops_reading_loses_frames_and_never_blocks_the_sender():
    with socket_pair() as (a, b):
        a.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
        b.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        deliver = can_direct_delivery._frame_writer(ServerSide(a))
        before = can_direct_delivery.dropped_total
        msg = can.Message(arbitration_id=0x101, is_extended_id=False, data=bytes(8))
        t0 = time.monotonic()
        for _ in range(20000):            # ~0.7 MB, far beyond both buffers; b never reads
            deliver(msg)
        assert time.monotonic() - t0 < 10.0
        assert can_direct_delivery.dropped_total - before > 10000
        # whatever was written is whole frames: the client decodes every one of them
        b.setblocking(False)
        rx = client_protocol(b)
        b.setblocking(True)
        n = 0
        while rx.recv(0.05) is not None:
            n += 1
        assert n > 0 and n + (can_direct_delivery.dropped_total - before) == 20000


def test_the_filtered_virtual_bus_hands_accepted_frames_to_its_writer():
    ch = 'direct-delivery-test'
    tx = FilteredVirtualBus(ch)
    rx = FilteredVirtualBus(ch, can_filters=[{'can_id': 0x101, 'can_mask': 0x7FF, 'extended': False}])
    got = []
    rx.deliver = got.append
    try:
        tx.send(can.Message(arbitration_id=0x101, is_extended_id=False, data=[1]))
        tx.send(can.Message(arbitration_id=0x102, is_extended_id=False, data=[2]))
        assert [m.arbitration_id for m in got] == [0x101]
        assert rx.queue.qsize() == 0   # handed over, not queued
    finally:
        tx.shutdown()
        rx.shutdown()


def test_a_json_client_keeps_the_queued_path():
    with socket_pair() as (a, _):
        side = ServerSide(a)
        side._use_binary = False
        assert can_direct_delivery._frame_writer(side) is None
