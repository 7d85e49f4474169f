"""Direct delivery in the simulation CAN server: a frame is written to each receiving
client's socket by the thread that read it from the sender, not queued for the
receiver's own server thread.

python-can-remote's server runs two threads per client: one reads the client's
websocket and sends the frame on the client's bus (here filtered_virtual), one waits on
that bus and writes what arrives to the client, so a queued frame crosses a thread
hand-off (a queue, a wake-up, the GIL) between the two sockets; direct delivery removes
that hand-off from every hop.

`install()` wraps python-can-remote's RemoteServerProtocol so that each new client's
bus gets a `deliver` writer (FilteredVirtualBus.send calls it instead of queueing). The
writer frames the message exactly as RemoteProtocolBase.send_msg does (binary
protocol, an unmasked websocket frame, under the websocket's own send lock), but never
blocks the sender: if the receiver's socket buffer is full (a client stopped reading for
seconds) the frame is dropped and counted, as a CAN controller's receive FIFO overruns.
A client on the JSON protocol keeps the queued path. Needs the internals of
python-can-remote 0.3 (pinned in constraints.txt); with other internals install()
leaves the server as it is and says so.
"""
from __future__ import annotations

import logging
import socket
import threading

from can import Message
# python-can-remote's framing and server class (patched here, started by hcs_can.sim.server)
from can_remote import protocol as P, server as S

from hcs_can.sim.ws_frames import binary_payload

LOG = logging.getLogger('hcs.can_server')
_lock = threading.Lock()
dropped_total = 0   # frames a full receiver buffer refused, all clients
_last_frame = (None, b'')   # (message, its websocket frame): one encoding per frame, not per receiver


def _encode(msg: Message) -> bytes:
    """The unmasked binary websocket frame (server to client) that RemoteProtocolBase.send_msg
    and WebSocket.send_frame would write for msg. FilteredVirtualBus hands every direct
    receiver the same message object, so the last encoding is reused (a tuple is
    replaced atomically: a race only costs an extra encoding)."""
    global _last_frame
    last_msg, frame = _last_frame
    if last_msg is msg:
        return frame
    payload = binary_payload(msg)
    n = len(payload)  # <= 79 bytes (CAN FD: 64 data bytes)
    frame = (bytes([0x82, n]) if n <= 125 else bytes([0x82, 126]) + n.to_bytes(2, 'big')) + payload
    _last_frame = (msg, frame)
    return frame


def _frame_writer(protocol):
    """The deliver callable for one client, or None when it cannot be direct."""
    ws = getattr(protocol, '_ws', None)
    sock = getattr(ws, 'socket', None)
    send_lock = getattr(ws, '_send_lock', None)
    if not getattr(protocol, '_use_binary', False) or sock is None or send_lock is None \
            or getattr(ws, 'mask', True):
        return None
    state = {'dropped': 0}

    def deliver(msg: Message) -> None:
        global dropped_total
        frame = _encode(msg)
        with send_lock:
            if ws.closed:
                return
            try:
                sent = sock.send(frame, socket.MSG_DONTWAIT)
            except BlockingIOError:
                sent = 0
            except OSError:
                return  # the client is gone; its reader thread ends the connection
            if sent == 0:
                state['dropped'] += 1
                with _lock:
                    dropped_total += 1
                if state['dropped'] in (1, 10, 100, 1000) or state['dropped'] % 10000 == 0:
                    LOG.warning('client not reading: %d frames dropped (receive buffer full)',
                                state['dropped'])
                return
            if sent < len(frame):
                try:   # never leave half a websocket frame: the rest fits shortly
                    sock.sendall(frame[sent:])
                except OSError:
                    return
    return deliver


def install() -> bool:
    """Make every client connected from now on get direct delivery; False (server
    unchanged) when python-can-remote's internals are not the expected ones."""
    try:
        for name in ('BINARY_MSG_STRUCT', 'BINARY_MESSAGE_TYPE', 'IS_EXTENDED_ID', 'IS_ESI'):
            getattr(P, name)
        S.RemoteServerProtocol.__init__
    except AttributeError as exc:
        LOG.warning('direct delivery not installed (%s): frames go through the queues', exc)
        return False
    original_init = S.RemoteServerProtocol.__init__
    if getattr(original_init, '_hcs_direct', False):
        return True

    def init(self, config, websocket):
        original_init(self, config, websocket)
        bus = getattr(self, 'bus', None)
        if bus is not None and hasattr(bus, 'deliver'):
            bus.deliver = _frame_writer(self)

    init._hcs_direct = True
    S.RemoteServerProtocol.__init__ = init
    return True
