"""Batched client sends: the bytes are exactly python-can-remote's own client frames,
they decode with its own server-side protocol in order, and they go out in one write;
SupervisedBus.send_many falls back to frame-by-frame sends and counts failures."""
from __future__ import annotations

import sys
import types
from pathlib import Path

import can
import pytest

# python-can-remote's own protocol over socketpairs: no server, no listening socket
pytest.importorskip('can_remote')
from can_remote import websocket as W  # noqa: E402
from can_remote.protocol import RemoteProtocolBase  # noqa: E402

from hcs_can.sim.batch_send import batch_writer  # noqa: E402
from hcs_can.bus import SupervisedBus  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from can_test_helpers import FRAMES, assert_receives, socket_pair  # noqa: E402

class RecordingSocket:
    """Stands in for the client's socket: keeps what each sendall wrote."""

    def __init__(self):
        self.writes = []

    def sendall(self, data):
        self.writes.append(bytes(data))


def client_bus(sock):
    """What batch_writer needs of a python-can-remote client bus: its protocol over a
    websocket that masks (as a client's does)."""
    ws = W.WebSocket(None, 'can.binary+json.v1', sock=sock)
    ws.mask = True
    proto = RemoteProtocolBase(ws)
    proto._use_binary = True
    return types.SimpleNamespace(remote_protocol=proto)


def test_bytes_equal_the_remote_clients_own_frames(monkeypatch):
    batched = RecordingSocket()
    write = batch_writer(client_bus(batched))
    assert write is not None
    keys = [0x12, 0x34, 0x56, 0x78, 0x9A, 0xBC, 0xDE, 0xF0] * 2
    it = iter(bytes(keys))
    monkeypatch.setattr('hcs_can.sim.batch_send.os.urandom', lambda n: bytes(next(it) for _ in range(n)))
    write(FRAMES)
    assert len(batched.writes) == 1          # one write for the whole batch

    own = RecordingSocket()
    bus = client_bus(own)
    it2 = iter(keys)
    monkeypatch.setattr(W.random, 'getrandbits', lambda bits: next(it2))
    for m in FRAMES:
        bus.remote_protocol.send_msg(m)
    assert len(own.writes) == len(FRAMES)    # python-can-remote: one write per frame
    assert batched.writes[0] == b''.join(own.writes)


def test_a_batch_decodes_in_order_with_the_server_side_protocol():
    with socket_pair() as (a, b):
        write = batch_writer(client_bus(a))
        write(FRAMES)
        write(FRAMES[:1])
        server = RemoteProtocolBase(W.WebSocket(None, 'can.binary+json.v1', sock=b))
        assert_receives(server, FRAMES + FRAMES[:1])


def test_other_buses_get_no_batch_writer():
    bus = can.Bus(interface='virtual', channel='hcs_batch_none')
    try:
        assert batch_writer(bus) is None
    finally:
        bus.shutdown()
    unmasked = client_bus(RecordingSocket())
    unmasked.remote_protocol._ws.mask = False      # a server-side websocket
    assert batch_writer(unmasked) is None
    json_client = client_bus(RecordingSocket())
    json_client.remote_protocol._use_binary = False
    assert batch_writer(json_client) is None


def test_send_many_on_a_virtual_bus_sends_in_order_and_counts():
    tx = SupervisedBus('virtual', 'hcs_send_many', reconnect_backoff_s=0.0)
    rx = SupervisedBus('virtual', 'hcs_send_many', reconnect_backoff_s=0.0)
    try:
        assert tx.send_many([]) == 0
        assert tx.send_many(FRAMES[:2]) == 2
        assert [rx.recv(1.0).arbitration_id for _ in range(2)] == [0x101, 0x1ABCDE]
        assert tx.tx == 2 and tx.tx_failed == 0
    finally:
        tx.shutdown()
        rx.shutdown()


def test_send_many_counts_a_failed_write_and_reopens():
    class Broken(can.BusABC):
        def __init__(self, fail_after, **kw):
            self.sent, self.fail_after = [], fail_after
            super().__init__(channel='x', **kw)

        def send(self, msg, timeout=None):
            if len(self.sent) >= self.fail_after:
                raise can.CanOperationError('cable pulled')
            self.sent.append(msg)

        def _recv_internal(self, timeout):
            return None, False

    opened = []

    def opener(interface, channel, bitrate, **kw):
        opened.append(Broken(fail_after=1))
        return opened[-1]

    bus = SupervisedBus('virtual', 'x', reconnect_backoff_s=0.0, opener=opener)
    assert bus.send_many(FRAMES[:3]) == 1
    assert bus.tx == 1 and bus.tx_failed == 2 and bus.bus_errors == 1 and not bus.connected
    assert bus.send_many(FRAMES[:1]) == 1      # reopened
    assert len(opened) == 2 and bus.reconnects == 1
    bus.shutdown()
