"""The live view against a real running graph (graph_spec.hcs_graph(live=True): plant,
drivers, controller, mode_client following paper_case1, and hcs_live's foxglove_bridge).

- A Foxglove WebSocket client written here (websockets, subprotocol
  foxglove.websocket.v1, not the server's code) gets serverInfo and the advertised
  channels, subscribes to /hcs/controller/status and decodes a message data frame with
  rosbags (an independent CDR reader) from the advertised ros2msg schema.
- Garbage-sending, idle and slow clients are closed or dropped for (counted on
  /diagnostics), and the controller's status rate is printed without and with them.
- The operator page in headless Chromium shows the live mode and a moving plot (two
  screenshots differ in the plot area; docs/operator_page.png is the reference layout,
  written again with HCS_LIVE_WRITE_REFERENCE=1).
- The page's HTTP server: no path outside its files, no non-loopback bind, no POST of
  a mode without allow_commands.
"""
from __future__ import annotations

import asyncio
import json
import math
import os
import re
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
websockets = pytest.importorskip('websockets')

from websockets.asyncio.client import connect  # noqa: E402

from hcs_sim_tools.graph import Graph, free_port, start_graph, wait_for  # noqa: E402
from hcs_sim_tools.graph_spec import hcs_graph  # noqa: E402
from hcs_sim_tools.probe import Probe  # noqa: E402
from hcs_sim_tools import http_probe

ROOT = Path(__file__).resolve().parents[1]
SUBPROTOCOL = 'foxglove.websocket.v1'
STATUS = '/hcs/controller/status'
MODES = ('IDLE', 'ARMED', 'COMPENSATING', 'HOLD', 'FAULT', 'STOP')
CANVAS_RGB = (12, 16, 21)   # page.css: canvas { background: #0c1015 }
REFERENCE_PNG = ROOT / 'docs' / 'operator_page.png'
IDLE_TIMEOUT_S = 5.0


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    ws_port, page_port = free_port(), free_port()
    spec = hcs_graph('separate', tuner=False, recorder=False, live=True, scenario='paper_case1',
                     setpoint=(-0.3, 0.1),
                     overrides={'foxglove_bridge': {'port': ws_port, 'page_port': page_port,
                                                    'idle_timeout_s': IDLE_TIMEOUT_S,
                                                    'client_queue_messages': 20}})
    g = start_graph(spec, tmp_path_factory.mktemp('live'), timeout_s=150.0)
    probe = Probe(g.domain.domain_id, name='live_probe', topics=('status', 'diagnostics'))
    try:
        Probe.wait(lambda: len(probe.status) > 50, 30.0, 'controller status at the probe')
        yield {'graph': g, 'probe': probe, 'ws': f'ws://127.0.0.1:{ws_port}',
               'page_port': page_port, 'page': f'http://127.0.0.1:{page_port}/'}
    finally:
        probe.close()
        g.stop_all()
        g.domain.release()


def loop_figures(probe: Probe, t0: float, t1: float) -> dict:
    """The controller's loop between monotonic times t0 and t1, from its own status
    fields (loop_period_s measured per step, missed_periods counted by it), and the rate
    the probe received (which also counts what this test process itself lost)."""
    got = [(ts, m) for ts, m in list(probe.status) if t0 <= ts <= t1]
    if len(got) < 3:
        return {'loop_hz': 0.0, 'period_p99_ms': math.inf, 'missed': -1, 'rx_hz': 0.0}
    periods = np.array([m.loop_period_s for _, m in got])
    return {'loop_hz': float(1.0 / periods.mean()),
            'period_p99_ms': float(np.percentile(periods, 99) * 1e3),
            'missed': int(got[-1][1].missed_periods - got[0][1].missed_periods),
            'rx_hz': (len(got) - 1) / (got[-1][0] - got[0][0])}


def measure(probe: Probe, seconds: float) -> dict:
    t0 = time.monotonic()
    time.sleep(seconds)
    return loop_figures(probe, t0, time.monotonic())


def fmt_loop(f: dict) -> str:
    return (f"loop {f['loop_hz']:.1f} Hz (period p99 {f['period_p99_ms']:.2f} ms, missed periods "
            f"+{f['missed']}), status received here {f['rx_hz']:.1f} Hz")


# ---------------------------------------------------------------- a Foxglove client, here
async def recv_json(ws, timeout_s: float = 10.0) -> dict:
    while True:
        frame = await asyncio.wait_for(ws.recv(), timeout_s)
        if isinstance(frame, str):
            return json.loads(frame)


async def channels_until(ws, topic: str, timeout_s: float = 20.0) -> dict:
    """Advertised channels (by topic) once `topic` is among them."""
    seen = {}
    deadline = time.monotonic() + timeout_s
    while topic not in seen:
        msg = await recv_json(ws, max(0.1, deadline - time.monotonic()))
        if msg['op'] == 'advertise':
            seen.update({c['topic']: c for c in msg['channels']})
    return seen


def parse_data_frame(frame: bytes) -> tuple[int, int, bytes]:
    assert frame[0] == 0x01, f'opcode {frame[0]} is not message data'
    sub = int.from_bytes(frame[1:5], 'little')
    ts = int.from_bytes(frame[5:13], 'little')
    return sub, ts, frame[13:]


def rosbags_decode(schema_name: str, schema: str, payload: bytes):
    """Decode CDR with rosbags from a ros2msg schema text (the type, then '=' * 80 and
    'MSG: pkg/Type' per dependency)."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    types = {}
    parts = schema.split('=' * 80 + '\n')
    types.update(get_types_from_msg(parts[0], schema_name))
    for part in parts[1:]:
        head, _, text = part.partition('\n')
        assert head.startswith('MSG: '), head
        pkg, name = head[5:].strip().split('/')
        types.update(get_types_from_msg(text, f'{pkg}/msg/{name}'))
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return store.deserialize_cdr(payload, schema_name)


def test_foxglove_client_subscribes_and_decodes_status_with_rosbags(live):
    async def run():
        async with connect(live['ws'], subprotocols=[SUBPROTOCOL]) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info = await recv_json(ws)
            assert info['op'] == 'serverInfo' and 'sessionId' in info, info
            chans = await channels_until(ws, STATUS)
            ch = chans[STATUS]
            assert (ch['encoding'], ch['schemaEncoding'], ch['schemaName']) == \
                ('cdr', 'ros2msg', 'hcs_msgs/msg/ControllerStatus'), ch
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': 7, 'channelId': ch['id']}]}))
            while True:
                frame = await asyncio.wait_for(ws.recv(), 15.0)
                if isinstance(frame, bytes):
                    return ch, parse_data_frame(frame), chans
    ch, (sub, ts_ns, payload), chans = asyncio.run(run())
    topics = sorted(chans)
    assert sub == 7
    assert abs(ts_ns * 1e-9 - time.time()) < 30.0, 'receive timestamp is not wall time (ns)'
    msg = rosbags_decode(ch['schemaName'], ch['schema'], payload)
    print(f'\nadvertised {len(topics)} topics: {" ".join(topics)}')
    print(f'decoded {STATUS} by rosbags: mode={msg.mode} kp={msg.kp:.4g} ki={msg.ki:.4g} '
          f'kd={msg.kd:.4g} rev={msg.gains_revision} setpoint={msg.setpoint_mps:.3f} '
          f'measurement={msg.measurement_mps:.3f} stamp={msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d}')
    assert msg.mode in MODES
    assert all(math.isfinite(v) for v in (msg.kp, msg.ki, msg.kd, msg.setpoint_mps))
    assert abs(msg.header.stamp.sec - time.time()) < 60
    last = live['probe'].last(live['probe'].status)
    assert (msg.kp, msg.ki, msg.kd) == (last.kp, last.ki, last.kd), 'gains differ from rclpy\'s view'
    for topic in ('/hcs/mru/motion', '/hcs/winch/state', '/hcs/servo/command', '/diagnostics'):
        assert topic in topics, f'{topic} not advertised'
    # the shipped Foxglove layout plots fields that exist on topics the bridge offers
    layout = json.loads((ROOT / 'config' / 'foxglove_layout.json').read_text())
    paths = [p['value'] for c in layout['configById'].values() for p in c.get('paths', [])]
    paths += [c['topicPath'] for c in layout['configById'].values() if 'topicPath' in c]
    for path in paths:
        topic, _, fld = path.partition('.')
        assert topic in chans, f'layout path {path}: {topic} is not advertised'
        top = chans[topic]['schema'].split('=' * 80)[0]
        assert re.search(rf'^\S+\s+{re.escape(fld)}\s*$', top, re.M), f'layout path {path}: no field {fld}'
    print(f'layout: {len(paths)} paths, each a field of an advertised topic')


def test_garbage_idle_and_slow_clients_are_dropped_and_the_loop_keeps_its_rate(live):
    probe = live['probe']
    without = measure(probe, 4.0)

    async def garbage(payload):
        async with connect(live['ws'], subprotocols=[SUBPROTOCOL]) as ws:
            await ws.send(payload)
            try:
                while True:
                    await asyncio.wait_for(ws.recv(), 10.0)
            except websockets.ConnectionClosed as exc:
                return exc.rcvd.code if exc.rcvd else None

    async def idle():
        async with connect(live['ws'], subprotocols=[SUBPROTOCOL]) as ws:
            t0 = time.monotonic()
            try:
                while True:
                    await asyncio.wait_for(ws.recv(), 10.0 * IDLE_TIMEOUT_S)
            except websockets.ConnectionClosed as exc:
                return exc.rcvd.code if exc.rcvd else None, time.monotonic() - t0

    async def slow(hold_s):
        """Subscribes to every channel and reads nothing (tiny receive buffer)."""
        s = socket.socket()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.connect(('127.0.0.1', int(live['ws'].rsplit(':', 1)[1])))
        async with connect(live['ws'], subprotocols=[SUBPROTOCOL], sock=s, max_queue=1) as ws:
            await recv_json(ws)
            chans = await channels_until(ws, STATUS)
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': i, 'channelId': c['id']} for i, c in enumerate(chans.values())]}))
            await asyncio.sleep(hold_s)

    async def attack():
        codes = await asyncio.gather(*[garbage(p) for p in (
            'not json', b'\x01\x02\x03', json.dumps({'op': 'subscribe', 'subscriptions': 'x'}),
            json.dumps({'op': 'advertise', 'channels': []}), json.dumps([1, 2]),
            json.dumps({'op': 'subscribe', 'subscriptions': [{'id': -1, 'channelId': 1}]})
        )], idle(), slow(6.0))
        return codes

    t0 = time.monotonic()
    results = asyncio.run(attack())
    attack_s = time.monotonic() - t0
    during = loop_figures(probe, t0, t0 + attack_s)
    garbage_codes, (idle_code, idle_s) = results[:6], results[6]
    print(f'\nwithout clients: {fmt_loop(without)}\n'
          f'with 6 garbage, 1 idle, 1 slow client ({attack_s:.1f} s): {fmt_loop(during)}')
    assert garbage_codes == [1008] * 6, garbage_codes
    assert idle_code == 1008 and idle_s >= IDLE_TIMEOUT_S * 0.9, (idle_code, idle_s)
    d = Probe.wait(lambda: (lambda v: v if int(v.get('clients_dropped_garbage', 0)) >= 6 and
                            int(v.get('clients_dropped_idle', 0)) >= 1 else None)(
        probe.diag('foxglove_bridge')), 10.0, 'bridge diagnostics counting the drops')
    print('bridge diagnostics: ' + ', '.join(f'{k}={d[k]}' for k in (
        'clients_dropped_garbage', 'clients_dropped_idle', 'messages_sent',
        'messages_dropped_slow_client', 'queued_max', 'last_garbage')))
    assert int(d['messages_dropped_slow_client']) > 0, 'the slow client lost nothing: not slow?'
    # the graph kept running (a behaviour, not a timing target: the figures are printed)
    assert during['loop_hz'] > 0.5 * without['loop_hz'], (without, during)


def test_loop_with_and_without_a_connected_client(live):
    probe = live['probe']

    without = measure(probe, 4.0)

    async def client(seconds):
        n = 0
        async with connect(live['ws'], subprotocols=[SUBPROTOCOL]) as ws:
            await recv_json(ws)
            chans = await channels_until(ws, STATUS)
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': i, 'channelId': c['id']} for i, c in enumerate(chans.values())]}))
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    if isinstance(await asyncio.wait_for(ws.recv(), 1.0), bytes):
                        n += 1
                except asyncio.TimeoutError:
                    pass
        return n

    import threading
    got = {}
    th = threading.Thread(target=lambda: got.update(n=asyncio.run(client(6.0))))
    th.start()
    time.sleep(1.5)          # subscribed and forwarding
    with_client = measure(probe, 4.0)
    th.join(20.0)
    print(f'\nwithout a client: {fmt_loop(without)}\nwith a client on every topic: {fmt_loop(with_client)}')
    print(f'the client received {got.get("n")} messages in 6 s')
    assert got.get('n', 0) > 100


# ---------------------------------------------------------------- the operator page
def http(port: int, raw: bytes, timeout_s: float = 5.0) -> tuple[int, bytes]:
    """One raw HTTP request (the path exactly as written, no client-side normalising)."""
    return http_probe.raw_request(port, raw, timeout_s)


def get(port: int, path: str, host: str | None = None) -> tuple[int, bytes]:
    host = host or f'127.0.0.1:{port}'
    return http(port, f'GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n'.encode())


def test_page_serves_only_its_files(live):
    port = live['page_port']
    code, body = get(port, '/')
    assert code == 200 and b'<canvas id="plot"' in body
    assert get(port, '/page.js')[0] == 200
    setup_text = (ROOT / 'src' / 'hcs_live' / 'setup.py').read_bytes()[:40]
    for path in ('/../../../../etc/passwd', '/%2e%2e/%2e%2e/%2e%2e/etc/passwd', '/..%2f..%2fsetup.py',
                 '/web/../bridge_node.py', '/page.js/../../setup.py', '//etc/passwd',
                 '/bridge_node.py', '/web/page.js', '/index.html%00.py', '/?/../../setup.py/..'):
        code, body = get(port, path)
        assert code == 404 or (code == 200 and path.startswith('/?')), (path, code)
        assert b'root:' not in body and setup_text not in body, path
    code, body = get(port, '/', host='evil.example:80')
    assert code == 403, 'a foreign Host header was served'
    state = json.loads(get(port, '/api/state')[1])
    assert state['allow_commands'] is False and state['latest']['mode'] in MODES, state


def test_read_only_page_refuses_a_mode_post(live):
    probe, port = live['probe'], live['page_port']
    before = probe.last(probe.status).mode
    body = json.dumps({'mode': 'STOP'}).encode()
    code, answer = http(port, b'POST /api/mode HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n'
                              b'Content-Type: application/json\r\nContent-Length: %d\r\n'
                              b'Connection: close\r\n\r\n%s' % (port, len(body), body))
    assert code == 403 and b'read-only' in answer, (code, answer)
    time.sleep(0.5)
    after = probe.last(probe.status).mode
    assert after != 'STOP' and (before == 'STOP') is False, (before, after)
    d = Probe.wait(lambda: (lambda v: v if int(v.get('page_commands_refused_read_only', 0)) >= 1
                            else None)(probe.diag('foxglove_bridge')), 5.0, 'refusal counted')
    assert int(d['page_commands_sent']) == 0


def non_loopback_address() -> str | None:
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(('192.0.2.1', 9))       # no packet is sent: only the route is chosen
            addr = s.getsockname()[0]
    except OSError:
        return None
    return None if addr.startswith('127.') else addr


def test_page_and_bridge_refuse_non_loopback_binds(live, tmp_path):
    addr = non_loopback_address()
    if addr:   # the running page is not reachable on the machine's other address
        with pytest.raises(OSError):
            socket.create_connection((addr, live['page_port']), timeout=2.0).close()
    with Graph(tmp_path / 'g') as g:
        for key, host in (('page_host', '0.0.0.0'), ('host', addr or '10.1.2.3'), ('page_host', 'example.org')):
            p = g.start('hcs_live', 'foxglove_bridge', 'foxglove_bridge.yaml',
                        {key: host, 'port': 0, 'page_port': 0}, name=f'refuse_{key}_{host}')
            wait_for(lambda: not p.alive(), 30.0, what='the bridge to refuse its bind')
            log = p.log_text()
            assert p.proc.poll() == 2, log
            assert f'{key}:' in log and 'Traceback' not in log, log
            print(f'\n{key}={host}: exit 2: {log.strip().splitlines()[-1]}')


def png_array(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg
    img = mpimg.imread(str(path))
    return (img[..., :3] * 255).round().astype(np.int16)


def canvas_box(img: np.ndarray) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) of the plot canvas: its background colour's extent."""
    mask = np.all(np.abs(img - np.array(CANVAS_RGB)) <= 2, axis=-1)
    rows, cols = np.where(mask.sum(axis=1) > 100)[0], np.where(mask.sum(axis=0) > 50)[0]
    assert len(rows) and len(cols), 'no plot canvas in the screenshot'
    return int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1])


CHROMIUM_FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage',
                  '--no-first-run', '--disable-extensions', '--disable-background-networking',
                  '--disable-component-update', '--disable-sync', '--disable-default-apps',
                  '--disable-domain-reliability', '--no-pings', '--hide-scrollbars',
                  # nothing leaves the machine: every name but loopback fails to resolve
                  '--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1',
                  '--remote-debugging-address=127.0.0.1', '--remote-debugging-port=0',
                  '--window-size=1000,620')


class Chromium:
    """Headless Chromium on one page, driven over the DevTools protocol (a websockets
    client here): evaluate an expression, take a screenshot."""

    def __init__(self, url: str, log_dir: Path):
        exe = shutil.which('chromium') or shutil.which('chromium-browser')
        self.profile = Path(tempfile.mkdtemp(prefix='hcs-live-chromium-'))
        self.log = open(log_dir / 'chromium.log', 'w')
        # its own process group: /usr/bin/chromium is a wrapper script, close() ends them all
        self.proc = subprocess.Popen([exe, *CHROMIUM_FLAGS, f'--user-data-dir={self.profile}', url],
                                     stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            self._connect(url)
        except BaseException:
            self.close()
            raise

    def _connect(self, url: str):
        port_file = self.profile / 'DevToolsActivePort'
        wait_for(lambda: port_file.is_file() and port_file.read_text().strip(), 60.0,
                 what='chromium DevTools port')
        port = int(port_file.read_text().split()[0])
        import urllib.request

        def page_target():
            try:
                with urllib.request.urlopen(f'http://127.0.0.1:{port}/json/list', timeout=10) as r:
                    pages = [t for t in json.load(r) if t.get('type') == 'page' and t['url'].startswith(url)]
            except OSError:          # still starting (a loaded machine)
                return None
            return pages[0]['webSocketDebuggerUrl'] if pages else None
        self.ws_url = Probe.wait(page_target, 60.0, 'the page target', interval_s=0.5)
        self.n = 0
        self.call('Emulation.setDeviceMetricsOverride',
                  {'width': 1000, 'height': 560, 'deviceScaleFactor': 1, 'mobile': False})

    def call(self, method: str, params: dict | None = None, timeout_s: float = 30.0) -> dict:
        async def run():
            async with connect(self.ws_url, max_size=1 << 26) as ws:
                self.n += 1
                await ws.send(json.dumps({'id': self.n, 'method': method, 'params': params or {}}))
                while True:
                    doc = json.loads(await asyncio.wait_for(ws.recv(), timeout_s))
                    if doc.get('id') == self.n:
                        assert 'error' not in doc, doc
                        return doc['result']
        return asyncio.run(run())

    def evaluate(self, expression: str):
        return self.call('Runtime.evaluate', {'expression': expression, 'returnByValue': True})['result'].get('value')

    def screenshot(self, path: Path) -> Path:
        import base64
        path.write_bytes(base64.b64decode(self.call('Page.captureScreenshot', {'format': 'png'})['data']))
        return path

    def close(self):
        import signal
        for sig, wait_s in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 5.0)):
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait_s)
                os.killpg(self.proc.pid, 0)      # the browser itself may outlive the wrapper
                time.sleep(0.5)
            except ProcessLookupError:
                break
            except subprocess.TimeoutExpired:
                continue
        self.log.close()
        shutil.rmtree(self.profile, ignore_errors=True)


@pytest.mark.skipif(not (shutil.which('chromium') or shutil.which('chromium-browser')),
                    reason='chromium is not installed (apt-get install -y chromium; scripts/test.sh does it)')
def test_page_in_headless_chromium_shows_live_mode_and_a_moving_plot(live, tmp_path):
    url, probe = live['page'], live['probe']
    browser = Chromium(url, tmp_path)
    try:
        shown = Probe.wait(lambda: browser.evaluate(
            "document.getElementById('link').textContent == 'live' && "
            "document.getElementById('mode').textContent != '-' && "
            "document.getElementById('mode').textContent"), 30.0, 'the page to show a mode')
        recent = {m.mode for ts, m in list(probe.status) if ts > time.monotonic() - 2.0}
        print(f'\npage shows mode {shown}; the controller in the last 2 s: {sorted(recent)}')
        assert shown in recent and shown in MODES
        assert browser.evaluate("document.getElementById('rev').textContent") == \
            str(probe.last(probe.status).gains_revision)
        assert browser.evaluate("document.querySelector('button[data-mode=HOLD]').disabled") is True, \
            'read-only page with active buttons'
        Probe.wait(lambda: browser.evaluate('samples.length') > 20, 20.0, 'plot samples on the page')
        shots = [browser.screenshot(tmp_path / 'shot0.png')]
        time.sleep(3.0)   # the plot scrolls by the time that passed
        shots.append(browser.screenshot(tmp_path / 'shot1.png'))
    finally:
        browser.close()
    a, b = png_array(shots[0]), png_array(shots[1])
    top, bottom, left, right = canvas_box(a)
    assert (bottom - top) > 150 and (right - left) > 400, (top, bottom, left, right)
    region = (slice(top, bottom), slice(left, right))
    changed_plot = int(np.any(a[region] != b[region], axis=-1).sum())
    print(f'screenshots {a.shape[1]}x{a.shape[0]}; plot area {right - left}x{bottom - top} at '
          f'({left},{top}); {changed_plot} plot pixels changed in 3 s')
    assert changed_plot > 500, 'the plot did not move between the screenshots'
    lines = np.any(np.abs(a[region] - np.array(CANVAS_RGB)) > 40, axis=-1).sum()
    assert lines > 500, 'the plot area is blank'
    if os.environ.get('HCS_LIVE_WRITE_REFERENCE') == '1':   # regenerate docs/operator_page.png
        REFERENCE_PNG.write_bytes(shots[1].read_bytes())
    assert REFERENCE_PNG.is_file(), f'{REFERENCE_PNG} (the committed screenshot) is missing'
    ref = png_array(REFERENCE_PNG)
    assert ref.shape == a.shape, (ref.shape, a.shape)
    rt, rb, rl, rr = canvas_box(ref)
    assert max(abs(rt - top), abs(rb - bottom), abs(rl - left), abs(rr - right)) <= 10, \
        ('the layout moved against docs/operator_page.png', (rt, rb, rl, rr), (top, bottom, left, right))


def test_page_with_allow_commands_sends_the_mode(live):
    """Last in this module: it puts the graph's controller in STOP (accepted from any mode,
    so the answer does not depend on where the scenario is)."""
    g, probe = live['graph'], live['probe']
    port = free_port()
    p = g.start('hcs_live', 'foxglove_bridge', 'foxglove_bridge.yaml',
                {'port': 0, 'page_port': port, 'allow_commands': True}, name='bridge_commands')

    def up():
        try:
            return get(port, '/api/state')[0] == 200
        except OSError:
            return False
    wait_for(up, 30.0, what='the commanding page')
    assert json.loads(get(port, '/api/state')[1])['allow_commands'] is True

    def post(doc) -> tuple[int, dict]:
        body = json.dumps(doc).encode()
        code, answer = http(port, b'POST /api/mode HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n'
                                  b'Content-Type: application/json\r\nContent-Length: %d\r\n'
                                  b'Connection: close\r\n\r\n%s' % (port, len(body), body), timeout_s=10.0)
        return code, json.loads(answer)
    code, answer = post({'mode': 'FLY'})
    assert code == 400 and 'FLY' in answer['error'], answer
    assert probe.last(probe.status).mode != 'STOP'
    code, answer = Probe.wait(lambda: (lambda r: r if r[0] != 409 or 'not offered' not in r[1].get(
        'message', '') else None)(post({'mode': 'STOP'})), 20.0, 'set_mode through the page')
    print(f'\nPOST STOP -> {code} {answer}')
    assert code == 200 and answer['success'] is True and answer['mode'] == 'STOP', answer
    Probe.wait(lambda: probe.last(probe.status).mode == 'STOP', 10.0, 'the controller in STOP')
    assert p.alive()
