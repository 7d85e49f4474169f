"""A Foxglove WebSocket server (foxglove.websocket.v1) on a thread of its own (ROS-free).

``publish(channel_id, timestamp_ns, data)`` is called by whoever receives the messages
(the bridge's receive thread) and never blocks: each subscribed client has a bounded
queue (``queue_messages``); a full queue drops its oldest message and counts it, so a
slow client loses messages and nobody else waits for it. The client's sender coroutine
empties its queue onto the socket at whatever pace the client reads.

A client is closed (code 1008) when it sends anything but a well-formed subscribe or
unsubscribe (foxglove_protocol.parse_client), or holds no subscription for
``idle_timeout_s``; frames above ``max_frame_bytes`` close it (1009); beyond
``max_clients`` a new client is closed at once (1013). Every case is counted
(``stats()``, for the bridge's /diagnostics).
"""
from __future__ import annotations

import asyncio
import threading
import time
import uuid
from collections import deque

from hcs_live import foxglove_protocol as fp


class Session:
    def __init__(self, ws, loop, queue_messages: int, number: int):
        self.ws = ws
        self.number = number
        self.loop = loop
        self.subs: dict[int, int] = {}          # subscription id -> channel id
        self.queue: deque = deque()
        self.cap = queue_messages
        self.dropped = 0
        self.sent = 0
        self.event = asyncio.Event()
        self.wake_pending = False
        self.no_sub_since = time.monotonic()
        self.closing = False

    def offer(self, frame: bytes) -> None:
        """Any thread: queue a frame (the oldest goes when full, counted); wake the sender."""
        if len(self.queue) >= self.cap:
            try:
                self.queue.popleft()
                self.dropped += 1
            except IndexError:
                pass
        self.queue.append(frame)
        if not self.wake_pending:
            self.wake_pending = True
            self.loop.call_soon_threadsafe(self.event.set)


class LiveServer:
    def __init__(self, name: str, host: str, port: int, *, queue_messages: int,
                 idle_timeout_s: float, max_clients: int, max_frame_bytes: int,
                 on_subscribe=None):
        self.name = name
        self.host, self.port = host, port
        self.queue_messages = queue_messages
        self.idle_timeout_s = idle_timeout_s
        self.max_clients = max_clients
        self.max_frame_bytes = max_frame_bytes
        self.on_subscribe = on_subscribe         # called with a channel id (server thread)
        self.session_id = uuid.uuid4().hex
        self.channels: dict[int, fp.ChannelInfo] = {}
        self.sessions: set[Session] = set()
        self._routes: dict[int, tuple] = {}      # channel id -> ((session, sub id), ...)
        self._session_list: tuple = ()           # read by stats() from other threads
        self.loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._stop: asyncio.Event | None = None
        self._up = threading.Event()
        self._error: BaseException | None = None
        self.counts = {'clients_connected': 0, 'clients_refused_full': 0, 'clients_dropped_garbage': 0,
                       'clients_dropped_idle': 0, 'clients_dropped_oversize': 0,
                       'messages_sent': 0, 'messages_dropped_slow_client': 0,
                       'unknown_channel_subscribes': 0}
        self.last_garbage = ''

    # -- any thread ----------------------------------------------------------------
    def start(self, timeout_s: float = 10.0) -> int:
        """Bind and serve; the port bound (``port`` 0 = any free). Raises OSError."""
        self._thread = threading.Thread(target=self._run, name='foxglove-ws', daemon=True)
        self._thread.start()
        if not self._up.wait(timeout_s):
            raise OSError(f'foxglove server on {self.host}:{self.port} did not start in {timeout_s} s')
        if self._error:
            raise self._error
        return self.port

    def stop(self, timeout_s: float = 3.0) -> None:
        if self.loop and self._stop:
            self.loop.call_soon_threadsafe(self._stop.set)
        if self._thread:
            self._thread.join(timeout_s)

    def add_channels(self, channels) -> None:
        """Advertise new channels to every connected client (and to later ones)."""
        channels = list(channels)
        for c in channels:
            self.channels[c.id] = c
        if self.loop and channels:
            text = fp.advertise(channels)
            self.loop.call_soon_threadsafe(self._broadcast, text)

    def publish(self, channel_id: int, timestamp_ns: int, data) -> None:
        """Any thread, never blocks: a message to every client subscribed to the channel."""
        targets = self._routes.get(channel_id)
        if not targets:
            return
        for session, sub_id in targets:
            session.offer(fp.message_data(sub_id, timestamp_ns, data))

    def wanted(self, channel_id: int) -> bool:
        return bool(self._routes.get(channel_id))

    def stats(self) -> dict:
        live = self._session_list
        c = dict(self.counts)
        c['clients'] = len(live)
        c['messages_sent'] += sum(s.sent for s in live)
        c['messages_dropped_slow_client'] += sum(s.dropped for s in live)
        c['queued_max'] = max((len(s.queue) for s in live), default=0)
        return c

    # -- the server thread -----------------------------------------------------------
    def _run(self):
        self.loop = asyncio.new_event_loop()
        try:
            self.loop.run_until_complete(self._serve())
        except BaseException as exc:  # noqa: BLE001 - reported to start()
            self._error = exc
            self._up.set()
        finally:
            self.loop.close()

    async def _serve(self):
        from websockets.asyncio.server import serve
        self._stop = asyncio.Event()
        async with serve(self._handle, self.host, self.port, subprotocols=[fp.SUBPROTOCOL],
                         max_size=self.max_frame_bytes, ping_interval=20, ping_timeout=20,
                         close_timeout=2) as server:
            self.port = next(iter(server.sockets)).getsockname()[1]
            self._up.set()
            await self._stop.wait()

    def _broadcast(self, text: str):
        for s in list(self.sessions):
            asyncio.ensure_future(self._send_text(s, text))

    async def _send_text(self, s: Session, text: str):
        try:
            await s.ws.send(text)
        except Exception:  # noqa: BLE001 - a closed client: its handler cleans up
            pass

    def _rebuild_routes(self):
        routes: dict[int, list] = {}
        for s in self.sessions:
            for sub_id, cid in s.subs.items():
                routes.setdefault(cid, []).append((s, sub_id))
        self._routes = {cid: tuple(v) for cid, v in routes.items()}
        self._session_list = tuple(self.sessions)

    async def _sender(self, s: Session):
        while True:
            await s.event.wait()
            s.event.clear()
            s.wake_pending = False
            while s.queue:
                frame = s.queue.popleft()
                await s.ws.send(frame)
                s.sent += 1

    async def _idle_watch(self, s: Session):
        while True:
            await asyncio.sleep(min(0.5, self.idle_timeout_s / 4))
            if s.closing:
                return
            if not s.subs and time.monotonic() - s.no_sub_since > self.idle_timeout_s:
                s.closing = True
                self.counts['clients_dropped_idle'] += 1
                await s.ws.close(1008, f'no subscription for {self.idle_timeout_s:g} s')
                return

    async def _handle(self, ws):
        if len(self.sessions) >= self.max_clients:
            self.counts['clients_refused_full'] += 1
            await ws.close(1013, f'{self.max_clients} clients already connected')
            return
        self.counts['clients_connected'] += 1
        s = Session(ws, self.loop, self.queue_messages, self.counts['clients_connected'])
        self.sessions.add(s)
        self._rebuild_routes()
        tasks = []
        try:
            await ws.send(fp.server_info(self.name, self.session_id))
            await ws.send(fp.advertise(self.channels.values()))
            tasks = [asyncio.ensure_future(self._sender(s)), asyncio.ensure_future(self._idle_watch(s))]
            async for frame in ws:
                try:
                    op, items = fp.parse_client(frame)
                except fp.ProtocolError as exc:
                    s.closing = True
                    self.counts['clients_dropped_garbage'] += 1
                    self.last_garbage = str(exc)[:200]
                    await ws.send(fp.status(fp.STATUS_ERROR, f'closing: {exc}'))
                    await ws.close(1008, str(exc)[:100])
                    break
                self._apply(s, op, items)
        except Exception as exc:  # noqa: BLE001 - the connection ended (or was too big)
            if getattr(getattr(exc, 'rcvd', None), 'code', None) == 1009 or \
                    getattr(getattr(exc, 'sent', None), 'code', None) == 1009:
                self.counts['clients_dropped_oversize'] += 1
        finally:
            for t in tasks:
                t.cancel()
            self.sessions.discard(s)
            self._rebuild_routes()
            self.counts['messages_sent'] += s.sent
            self.counts['messages_dropped_slow_client'] += s.dropped

    def _apply(self, s: Session, op: str, items: list):
        if op == 'subscribe':
            for sub_id, cid in items:
                if cid not in self.channels:
                    self.counts['unknown_channel_subscribes'] += 1
                    asyncio.ensure_future(self._send_text(
                        s, fp.status(fp.STATUS_WARNING, f'channel {cid} is not advertised')))
                    continue
                s.subs[sub_id] = cid
                if self.on_subscribe:
                    self.on_subscribe(cid)
        else:
            for sub_id in items:
                s.subs.pop(sub_id, None)
            if not s.subs:
                s.no_sub_since = time.monotonic()
        self._rebuild_routes()
