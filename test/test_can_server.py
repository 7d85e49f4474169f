"""The simulation CAN server (hcs_can.sim.server: python-can-remote's server) serves
each client a `filtered_virtual` bus, and our clients send without Nagle's delay."""
from __future__ import annotations

import socket
import time

import can
import pytest

from hcs_can.bus import open_bus
from hcs_sim_tools.graph import Graph, wait_for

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
