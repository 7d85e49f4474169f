"""One raw HTTP request to a server on 127.0.0.1, the path exactly as written (no
client-side normalising), for tests that check what a server refuses (path traversal,
foreign hosts, methods)."""
from __future__ import annotations

import socket


def raw_request(port: int, raw: bytes, timeout_s: float = 10.0) -> tuple[int, bytes]:
    """(status, body) of one request sent as the bytes given."""
    with socket.create_connection(('127.0.0.1', port), timeout=timeout_s) as s:
        s.sendall(raw)
        data = b''
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    head, _, body = data.partition(b'\r\n\r\n')
    return int(head.split()[1]), body


def get(port: int, raw_path: str, timeout_s: float = 10.0) -> tuple[int, bytes]:
    """(status, body) of a GET of raw_path."""
    return raw_request(port, f'GET {raw_path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n'
                       .encode(), timeout_s)
