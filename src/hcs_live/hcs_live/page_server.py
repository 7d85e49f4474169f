"""The operator's page over HTTP (ROS-free): a fixed set of files and a small JSON API.

- GET of one of the files in ``FILES`` (read into memory at start: no request ever
  reaches the filesystem, so no path can lead out of the page's folder); any other
  path is 404.
- GET /api/state?since=N: OperatorState.snapshot as JSON, with ``allow_commands``.
- GET /api/events: the same as server-sent events, one per new sample.
- POST /api/mode with a JSON body {"mode": "HOLD"}: only when started with
  allow_commands, then ``set_mode(mode)`` (the controller's set_mode service) answers;
  without it 403 and counted. A mode outside ``COMMANDS`` is 400.
- A request whose Host header is not the loopback address the server listens on is
  403 (a web page elsewhere cannot reach this one through a rebound DNS name).
"""
from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

WEB = Path(__file__).resolve().parent / 'web'
FILES = {'/': ('index.html', 'text/html; charset=utf-8'),
         '/index.html': ('index.html', 'text/html; charset=utf-8'),
         '/page.js': ('page.js', 'text/javascript; charset=utf-8'),
         '/page.css': ('page.css', 'text/css; charset=utf-8')}
COMMANDS = ('IDLE', 'ARMED', 'COMPENSATING', 'HOLD', 'STOP', 'RESET')
MAX_BODY_BYTES = 1024


class PageServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, host: str, port: int, state, *, allow_commands: bool, set_mode,
                 max_event_clients: int, allowed_hosts: tuple[str, ...] = ()):
        self.state = state
        self.allow_commands = allow_commands
        self.set_mode = set_mode
        self.max_event_clients = max_event_clients
        self.files = {path: ((WEB / name).read_bytes(), ctype) for path, (name, ctype) in FILES.items()}
        self.counts = {'requests': 0, 'not_found': 0, 'forbidden_host': 0, 'commands_refused_read_only': 0,
                       'commands_bad_request': 0, 'commands_sent': 0, 'commands_failed': 0,
                       'event_clients_refused': 0}
        self.event_clients = 0
        self._lock = threading.Lock()
        self.stopping = threading.Event()
        super().__init__((host, port), Handler)
        self.port = self.server_address[1]
        names = {host, '127.0.0.1', 'localhost', '[::1]'} | set(allowed_hosts)
        self.allowed_hosts = {f'{n}:{self.port}' for n in names}

    def count(self, key: str) -> None:
        with self._lock:
            self.counts[key] += 1

    def serve_in_thread(self) -> threading.Thread:
        t = threading.Thread(target=self.serve_forever, kwargs={'poll_interval': 0.2},
                             name='operator-page', daemon=True)
        t.start()
        return t

    def close(self) -> None:
        self.stopping.set()
        self.shutdown()
        self.server_close()


class Handler(BaseHTTPRequestHandler):
    server: PageServer
    server_version = 'hcs-operator-page'
    timeout = 10.0           # a client that stops reading is dropped, its thread ends

    def log_message(self, fmt, *args):   # no per-request lines in the node's log
        pass

    def _reply(self, code: int, body: bytes, ctype: str = 'application/json') -> None:
        self.send_response(code)
        self.send_header('Content-Type', ctype)
        self.send_header('Content-Length', str(len(body)))
        self.send_header('Cache-Control', 'no-store')
        self.send_header('X-Content-Type-Options', 'nosniff')
        self.send_header('Content-Security-Policy',
                         "default-src 'self'; connect-src 'self'; img-src 'self' data:")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, code: int, doc: dict) -> None:
        self._reply(code, json.dumps(doc).encode())

    def _host_ok(self) -> bool:
        self.server.count('requests')
        if self.headers.get('Host', '') in self.server.allowed_hosts:
            return True
        self.server.count('forbidden_host')
        self._json(403, {'error': f'Host {self.headers.get("Host", "")!r} refused: open the page '
                                  f'as http://127.0.0.1:{self.server.port}/'})
        return False

    def do_GET(self):
        if not self._host_ok():
            return
        url = urlsplit(self.path)
        if url.path in self.server.files:
            body, ctype = self.server.files[url.path]
            self._reply(200, body, ctype)
        elif url.path == '/api/state':
            self._json(200, self._state(url.query))
        elif url.path == '/api/events':
            self._events()
        else:
            self.server.count('not_found')
            self._json(404, {'error': 'not found'})

    def _since(self, query: str) -> int:
        try:
            return max(0, int(parse_qs(query).get('since', ['0'])[0]))
        except ValueError:
            return 0

    def _state(self, query: str) -> dict:
        doc = self.server.state.snapshot(self._since(query))
        doc['allow_commands'] = self.server.allow_commands
        return doc

    def _events(self):
        srv = self.server
        with srv._lock:
            if srv.event_clients >= srv.max_event_clients:
                srv.counts['event_clients_refused'] += 1
                full = True
            else:
                srv.event_clients += 1
                full = False
        if full:
            self._json(503, {'error': f'{srv.max_event_clients} pages already connected'})
            return
        try:
            self.send_response(200)
            self.send_header('Content-Type', 'text/event-stream')
            self.send_header('Cache-Control', 'no-store')
            self.end_headers()
            since = 0
            while not srv.stopping.is_set():
                doc = srv.state.snapshot(since)
                doc['allow_commands'] = srv.allow_commands
                since = doc['seq']
                self.wfile.write(b'data: ' + json.dumps(doc).encode() + b'\n\n')
                self.wfile.flush()
                srv.state.wait(since, 1.0)
        except OSError:
            pass                 # the page went away or stopped reading (timeout)
        finally:
            with srv._lock:
                srv.event_clients -= 1
            self.close_connection = True

    def do_POST(self):
        if not self._host_ok():
            return
        if urlsplit(self.path).path != '/api/mode':
            self.server.count('not_found')
            self._json(404, {'error': 'not found'})
            return
        if not self.server.allow_commands:
            self.server.count('commands_refused_read_only')
            self._json(403, {'error': 'read-only page: start the bridge with allow_commands: true '
                                      'to send modes'})
            return
        mode = self._mode_from_body()
        if mode is None:
            return
        ok, message, now = self.server.set_mode(mode)
        self.server.count('commands_sent' if ok else 'commands_failed')
        self._json(200 if ok else 409, {'success': ok, 'message': message, 'mode': now})

    def _mode_from_body(self) -> str | None:
        def bad(why):
            self.server.count('commands_bad_request')
            self._json(400, {'error': why})
        if self.headers.get('Content-Type', '').split(';')[0].strip() != 'application/json':
            return bad('Content-Type must be application/json')
        try:
            n = int(self.headers.get('Content-Length', ''))
        except ValueError:
            return bad('Content-Length missing')
        if not 0 < n <= MAX_BODY_BYTES:
            return bad(f'body of {n} bytes: 1..{MAX_BODY_BYTES} expected')
        try:
            doc = json.loads(self.rfile.read(n))
        except ValueError:
            return bad('body is not JSON')
        mode = doc.get('mode') if isinstance(doc, dict) else None
        if mode not in COMMANDS:
            return bad(f'mode {mode!r:.40}: one of {", ".join(COMMANDS)} expected')
        return mode

    def do_PUT(self):
        self._json(405, {'error': 'method not allowed'})

    do_DELETE = do_PATCH = do_PUT
