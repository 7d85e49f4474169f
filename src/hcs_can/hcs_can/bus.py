"""One way to open a CAN bus, whatever the backend (python-can's can.Bus).

    socketcan  on hardware (channel 'can0')
    remote     python-can-remote across processes here (channel 'ws://127.0.0.1:PORT/')
    virtual    in-process (tests)

`SupervisedBus` owns a bus, counts rx/tx/bus errors and reopens it after an error
without the node restarting (back-off between attempts).
"""
from __future__ import annotations

import socket
import threading
import time

import can


class BusConfigError(ValueError):
    pass


def open_bus(interface: str, channel: str, bitrate: int = 0, **kwargs) -> can.BusABC:
    """Open a python-can bus; unknown interface names are a clear BusConfigError."""
    if interface not in can.VALID_INTERFACES:
        raise BusConfigError(
            f"unknown CAN interface '{interface}'; valid: {', '.join(sorted(can.VALID_INTERFACES))}")
    if interface == 'udp_multicast':
        raise BusConfigError("interface 'udp_multicast' sends off this machine; not allowed")
    if not channel:
        raise BusConfigError(f"CAN interface '{interface}' needs a channel")
    kw = dict(kwargs)
    if bitrate and interface not in ('virtual', 'remote'):
        kw['bitrate'] = int(bitrate)
    if interface == 'virtual':
        kw.setdefault('receive_own_messages', False)
    return no_delay(can.Bus(interface=interface, channel=channel, **kw))


def no_delay(bus: can.BusABC) -> can.BusABC:
    """Send each frame at once (TCP_NODELAY) on a bus that runs over TCP (python-can-remote:
    its server sets it on its side, its client does not). With Nagle's algorithm a frame
    sent while the previous one is not yet acknowledged waits for that ACK, which the
    peer may delay by up to 40 ms. Other buses are returned unchanged."""
    sock = getattr(bus, 'socket', None)
    if isinstance(sock, socket.socket) and sock.type == socket.SOCK_STREAM:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return bus


class SupervisedBus:
    """A bus that survives errors: send/recv never raise; failures are counted and
    the bus is reopened after `reconnect_backoff_s` (doubling up to a cap)."""

    def __init__(self, interface: str, channel: str, bitrate: int = 0,
                 reconnect_backoff_s: float = 0.2, max_backoff_s: float = 5.0, opener=open_bus,
                 can_filters: list[dict] | None = None, batch_writer=None):
        # Validate the configuration now: a bad interface name is a start-up error.
        if interface not in can.VALID_INTERFACES:
            raise BusConfigError(
                f"unknown CAN interface '{interface}'; valid: {', '.join(sorted(can.VALID_INTERFACES))}")
        self.interface, self.channel, self.bitrate = interface, channel, bitrate
        # acceptance filters, given to every (re)opened bus (None = receive everything)
        self.can_filters = can_filters
        self._opener = opener
        self._lock = threading.Lock()
        self._bus: can.BusABC | None = None
        # batch_writer(bus) -> a function writing a list of frames in one write, or None
        # (then send_many sends frame by frame); given by a caller that knows its backend
        self._batch_writer = batch_writer
        self._writer = self._writer_for = None   # the batch writer of the opened bus
        self._backoff0 = reconnect_backoff_s
        self._backoff = reconnect_backoff_s
        self._max_backoff = max_backoff_s
        self._next_attempt = 0.0
        # each starts at 0
        self.rx = self.tx = self.tx_failed = self.bus_errors = self.reconnects = 0
        self.last_error = ''
        self._ensure_open()

    @property
    def connected(self) -> bool:
        return self._bus is not None

    def _ensure_open(self) -> bool:
        if self._bus is not None:
            return True
        now = time.monotonic()
        if now < self._next_attempt:
            return False
        try:
            kw = {} if self.can_filters is None else {'can_filters': self.can_filters}
            self._bus = self._opener(self.interface, self.channel, self.bitrate, **kw)
            if self.bus_errors:
                self.reconnects += 1
            self._backoff = self._backoff0
            return True
        except Exception as exc:  # noqa: BLE001 - any backend error means "not connected"
            self._fail(exc)
            return False

    def _fail(self, exc: Exception):
        self.bus_errors += 1
        self.last_error = f'{type(exc).__name__}: {exc}'
        bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001
                pass
        self._next_attempt = time.monotonic() + self._backoff
        self._backoff = min(self._backoff * 2.0, self._max_backoff)

    def send(self, msg: can.Message, timeout: float = 0.01) -> bool:
        with self._lock:
            if not self._ensure_open():
                self.tx_failed += 1
                return False
            try:
                self._bus.send(msg, timeout=timeout)
                self.tx += 1
                return True
            except Exception as exc:  # noqa: BLE001
                self.tx_failed += 1
                self._fail(exc)
                return False

    def send_many(self, msgs: list[can.Message], timeout: float = 0.01) -> int:
        """Send msgs in order; the number sent. Where the batch_writer given at construction
        returns a writer for the opened bus they go out in one write; otherwise frame by frame. A failure counts every
        frame not sent in tx_failed and is a bus error, as in send."""
        if not msgs:
            return 0
        with self._lock:
            if not self._ensure_open():
                self.tx_failed += len(msgs)
                return 0
            bus = self._bus
            if self._writer_for is not bus:
                writer = self._batch_writer(bus) if self._batch_writer is not None else None
                self._writer, self._writer_for = writer, bus
            sent = 0
            try:
                if self._writer is not None:
                    self._writer(msgs)
                    sent = len(msgs)
                else:
                    for m in msgs:
                        bus.send(m, timeout=timeout)
                        sent += 1
            except Exception as exc:  # noqa: BLE001
                self._fail(exc)
            self.tx += sent
            self.tx_failed += len(msgs) - sent
            return sent

    def recv(self, timeout: float = 0.1) -> can.Message | None:
        bus = self._bus
        if bus is None:
            with self._lock:
                ok = self._ensure_open()
            if not ok:
                time.sleep(min(timeout, 0.05))
                return None
            bus = self._bus
        try:
            msg = bus.recv(timeout=timeout)
        except Exception as exc:  # noqa: BLE001
            with self._lock:
                if self._bus is bus:
                    self._fail(exc)
            return None
        if msg is not None:
            self.rx += 1
        return msg

    def inject_fault(self, reason: str = 'injected'):
        """Close the bus as if the backend had failed (for fault tests)."""
        with self._lock:
            self._fail(can.CanOperationError(reason))

    def counters(self) -> dict:
        return {'rx': self.rx, 'tx': self.tx, 'tx_failed': self.tx_failed,
                'bus_errors': self.bus_errors, 'reconnects': self.reconnects,
                'connected': self.connected}

    def shutdown(self):
        with self._lock:
            bus, self._bus = self._bus, None
            self._next_attempt = float('inf')
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001
                pass
