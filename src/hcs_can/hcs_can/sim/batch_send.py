"""Several CAN frames in one write, for a python-can-remote client.

python-can-remote's client sends each frame as one websocket frame with its own
`sendall`, masking the payload byte by byte in Python. The simulated plant sends the
frames of one sensor instant together (MRU, deck range, winch sensors, servo status:
up to 7 frames every 5 ms), so each instant would cost up to 7 system calls, 7 TCP
segments and 7 wake-ups of the CAN server. `batch_writer(bus)` returns a function that frames a
list of messages exactly as RemoteProtocolBase.send_msg and WebSocket.send_frame would
(binary protocol, masked client frames with a fresh random key per frame) and writes
them with one `sendall` under the websocket's own send lock, in order. The server reads
them as separate frames: nothing changes on the bus but the number of writes.

For any other bus (socketcan, virtual, a JSON-protocol client, other python-can-remote
internals) it returns None and the caller sends frame by frame; on socketcan each frame
is a write of its own anyway. Needs the internals of python-can-remote 0.3 (pinned in
constraints.txt).
"""
from __future__ import annotations

import os
from typing import Callable, Sequence

import can

from hcs_can.sim.ws_frames import binary_payload


def _mask(payload: bytes, key: bytes) -> bytes:
    """payload XOR the repeated 4-byte key (RFC 6455 section 5.3), as one integer XOR."""
    n = len(payload)
    reps = (key * ((n + 3) // 4))[:n]
    return (int.from_bytes(payload, 'big') ^ int.from_bytes(reps, 'big')).to_bytes(n, 'big')


def encode_client_frame(msg: can.Message, key: bytes) -> bytes:
    """The masked binary websocket frame a python-can-remote client writes for msg."""
    payload = binary_payload(msg)
    n = len(payload)  # <= 79 bytes (CAN FD: 64 data bytes), so always the short length form
    return bytes([0x82, 0x80 | n]) + key + _mask(payload, key)


def batch_writer(bus) -> Callable[[Sequence[can.Message]], None] | None:
    """A function that writes a list of frames in one sendall, or None for a bus
    where that does not apply (see the module docstring). It raises what sendall
    raises (the caller's error handling treats that as a bus error)."""
    protocol = getattr(bus, 'remote_protocol', None)
    ws = getattr(protocol, '_ws', None)
    sock = getattr(ws, 'socket', None)
    send_lock = getattr(ws, '_send_lock', None)
    if protocol is None or not getattr(protocol, '_use_binary', False) or sock is None \
            or send_lock is None or not getattr(ws, 'mask', False):
        return None
    try:
        from can_remote import protocol as P  # the binary protocol's constants
        for name in ('BINARY_MSG_STRUCT', 'BINARY_MESSAGE_TYPE', 'IS_EXTENDED_ID', 'IS_ESI'):
            getattr(P, name)
    except (ImportError, AttributeError):
        return None

    def write(msgs: Sequence[can.Message]) -> None:
        keys = os.urandom(4 * len(msgs))
        data = b''.join(encode_client_frame(m, keys[4 * i:4 * i + 4]) for i, m in enumerate(msgs))
        with send_lock:
            if ws.closed:
                raise OSError('websocket closed')
            sock.sendall(data)
    return write
