"""The simulation CAN server (hcs_can.sim.server: python-can-remote's server) serves
each client a `filtered_virtual` bus, and our clients send without Nagle's delay. It
binds loopback only, whatever spelling the host option takes; serves no files over its
HTTP port; refuses client-scheduled periodic sends (hcs_can.sim.server_guard)."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time

import can
import pytest

from hcs_can.bus import open_bus
from hcs_sim_tools.graph import Graph, free_port, ros_env, wait_for
from hcs_sim_tools import http_probe

pytestmark = pytest.mark.graph


def only(can_id):
    return [{'can_id': can_id, 'can_mask': 0x7FF, 'extended': False}]


def test_server_relays_to_the_clients_whose_filters_take_the_frame(tmp_path):
    with Graph(tmp_path) as g:
        srv = g.start_can()
        tx = open_bus('remote', srv.url)
        a = open_bus('remote', srv.url, can_filters=only(0x101))
        b = open_bus('remote', srv.url, can_filters=only(0x102))
        try:
            wait_for(lambda: srv.log_text().count('Filtered virtual bus channel') >= 3, 10.0,
                     what='three filtered_virtual buses in the server')
            assert 'filtered_virtual bus per client, direct delivery' in srv.log_text()
            for bus in (tx, a, b):
                assert bus.socket.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY) == 1
            for k in range(20):
                tx.send(can.Message(arbitration_id=0x101 + k % 2, is_extended_id=False, data=[k]))
            got_a, got_b = [], []
            deadline = time.monotonic() + 10.0
            while (len(got_a) < 10 or len(got_b) < 10) and time.monotonic() < deadline:
                for bus, got in ((a, got_a), (b, got_b)):
                    m = bus.recv(0.01)
                    if m is not None:
                        got.append((m.arbitration_id, m.data[0]))
            assert got_a == [(0x101, k) for k in range(0, 20, 2)]
            assert got_b == [(0x102, k) for k in range(1, 20, 2)]
            assert a.recv(0.2) is None and b.recv(0.2) is None
        finally:
            for bus in (tx, a, b):
                bus.shutdown()


REFUSED_HOSTS = [
    ['--host=0.0.0.0'], ['-H0.0.0.0'], ['--ho', '0.0.0.0'], ['--ho=0.0.0.0'], ['-H=0.0.0.0'],
    ['-H', '0.0.0.0'], ['--host', '0.0.0.0'], ['-vH0.0.0.0'], ['-vv', '--hos=0.0.0.0'],
    ['-H', '127.0.0.1', '--host', '0.0.0.0'],      # the later option is the one argparse keeps
    ['-H', ''], ['-H', 'localhost'], ['-H', '::'], ['-H', '::1'], ['-H', '10.0.0.1'],
    ['-H', '127.0.0.1', '--rt-priority', '0', '-H192.168.1.5'],
]


def _server_argv(port, host_args):
    return [sys.executable, '-m', 'hcs_can.sim.server', *host_args, '-p', str(port), '-c', f'hcs{port}']


def _accepting(port):
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(('127.0.0.1', port)) == 0


@pytest.mark.parametrize('host_args', REFUSED_HOSTS, ids=' '.join)
def test_server_refuses_every_spelling_of_a_non_loopback_host(host_args):
    port = free_port()
    proc = subprocess.run(_server_argv(port, host_args), env=ros_env(), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert 'refused (refusal 1): not a loopback IPv4 address literal' in proc.stderr
    assert 'Server listening' not in proc.stderr and not _accepting(port)


@pytest.mark.parametrize('host_args', [[], ['--host=127.0.0.1'], ['-H127.0.0.1'], ['--ho', '127.0.0.1'],
                                       ['-vH127.0.0.1']], ids=lambda a: ' '.join(a) or 'none')
def test_server_binds_loopback_for_every_spelling(tmp_path, host_args):
    port = free_port()
    log = tmp_path / 'server.log'
    with open(log, 'wb') as f:
        proc = subprocess.Popen(_server_argv(port, host_args + ['--rt-priority', '0']), env=ros_env(),
                                stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        wait_for(lambda: _accepting(port) or proc.poll() is not None, 30.0, what='server to listen')
        assert proc.poll() is None, log.read_text()[-2000:]
        wait_for(lambda: f'Server listening on 127.0.0.1:{port}' in log.read_text(), 10.0,
                 what="python-can-remote's own listening line")
    finally:
        proc.terminate()
        proc.wait(10)


def _http_get(port, raw_path):
    """(status, body) of a raw GET (the path is sent as given, not normalised)."""
    return http_probe.get(port, raw_path)


def _traversal_paths(secret):
    import can_remote
    web = os.path.join(os.path.dirname(can_remote.__file__), 'web')
    rel = os.path.relpath(secret, web)             # ../../../../tmp/.../secret.txt
    up = '/..' * 12
    return [
        '/' + rel,
        up + str(secret),
        '/' + rel.replace('..', '%2e%2e'),
        '/' + rel.replace('/', '%2f'),
        up + '/etc/passwd', '/../../../../../../../../etc/passwd', '/%2e%2e/%2e%2e/%2e%2e/etc/passwd',
        '/..%2f..%2f..%2f..%2fetc%2fpasswd', '/', '/index.html',
    ]


def test_http_port_serves_no_files(tmp_path):
    secret = tmp_path / 'secret.txt'
    token = os.urandom(16).hex()
    secret.write_text(token)
    paths = _traversal_paths(secret)
    # python-can-remote's own server, unguarded and on 127.0.0.1 in this process: the
    # first request reads the file (what the guard is for)
    from can_remote.server import RemoteServer
    plain = RemoteServer(host='127.0.0.1', port=0, channel='plain', bustype='virtual')
    assert plain.server_address[0] == '127.0.0.1'   # its default host is 0.0.0.0: never here
    t = threading.Thread(target=plain.serve_forever, daemon=True)
    t.start()
    try:
        status, body = _http_get(plain.server_port, paths[0])
        assert status == 200 and token in body.decode(errors='replace')
    finally:
        plain.shutdown()
        plain.server_close()
    with Graph(tmp_path / 'logs') as g:
        srv = g.start_can(rt_priority=0)
        for k, path in enumerate(paths, start=1):
            status, body = _http_get(srv.port, path)
            assert status == 404, path
            assert token.encode() not in body and b'root:' not in body, path
            wait_for(lambda: f'refused (refusal {k}): this server serves no files' in srv.log_text(),
                     10.0, what=f'refusal {k} in the server log')
        # the CAN clients (websocket upgrade) are served as before
        tx = open_bus('remote', srv.url)
        rx = open_bus('remote', srv.url, can_filters=only(0x321))
        try:
            wait_for(lambda: srv.log_text().count('Filtered virtual bus channel') >= 2, 10.0,
                     what='two clients')
            tx.send(can.Message(arbitration_id=0x321, is_extended_id=False, data=[7]))
            m = rx.recv(10.0)
            assert m is not None and m.arbitration_id == 0x321 and list(m.data) == [7]
        finally:
            tx.shutdown()
            rx.shutdown()


def test_client_scheduled_periodic_sends_are_refused(tmp_path):
    from can_remote.protocol import RemoteError
    with Graph(tmp_path / 'logs') as g:
        srv = g.start_can(rt_priority=0)
        tx = open_bus('remote', srv.url)
        rx = open_bus('remote', srv.url, can_filters=only(0x123))
        try:
            wait_for(lambda: srv.log_text().count('Filtered virtual bus channel') >= 2, 10.0,
                     what='two clients')
            task = tx.send_periodic(can.Message(arbitration_id=0x123, is_extended_id=False,
                                                data=[1]), 0.005)
            wait_for(lambda: 'periodic_start request refused (refusal 1)' in srv.log_text(), 10.0,
                     what='the refusal in the server log')
            with pytest.raises(RemoteError, match='periodic_start refused'):
                deadline = time.monotonic() + 10.0
                while time.monotonic() < deadline:
                    tx.recv(0.1)   # the server's error to the requesting client
            # a frame the client sends itself still goes through, and it is the first
            # 0x123 frame on the bus: no periodic frame went before it
            tx.send(can.Message(arbitration_id=0x123, is_extended_id=False, data=[9]))
            m = rx.recv(10.0)
            assert m is not None and list(m.data) == [9]
            task.stop()
            wait_for(lambda: 'periodic_stop request refused (refusal 2)' in srv.log_text(), 10.0,
                     what='the stop request refused too')
            assert rx.recv(0.3) is None
        finally:
            tx.shutdown()
            rx.shutdown()
