"""What the simulation CAN server refuses: a host that is not loopback, file requests
over its HTTP port, and client-scheduled periodic sends.

- Host: the arguments are parsed by python-can-remote's own argparse parser (taken from
  its ``__main__.main`` before it parses anything), so every spelling it accepts
  (``--host=X``, ``-HX``, ``--ho X``, ``-vHX``, a later option overriding an earlier one)
  gives the host it would bind; only an IPv4 loopback literal (127.0.0.0/8) passes. At
  bind time the server class checks the host once more.
- Files: python-can-remote's handler joins the request path to its web folder and sends
  whatever file that names (``GET /../../etc/passwd`` reads any file the server's user
  can read). The handler installed here serves no file at all: a plain GET is 404,
  counted and logged; the websocket upgrade (the CAN clients) is unchanged.
- Periodic sends: a client may ask the server to send a frame periodically from a thread
  of its own, inside the SCHED_FIFO server, where nobody on the bus side watches it.
  ``periodic_start``/``periodic_stop`` requests are refused (an error to the client,
  counted and logged); the client's own frames still go through.

Counters are module globals (``refused``), logged with each refusal: the server is not a
ROS node, so its log is where they are reported.
"""
from __future__ import annotations

import argparse
import ipaddress
import logging
import threading
from collections import Counter

LOG = logging.getLogger('hcs.can_server')
_lock = threading.Lock()
refused: Counter = Counter()   # reason kind -> count: host, http_file, periodic


class HostRefused(ValueError):
    """The server would bind a host other than loopback."""


def _count(kind: str) -> int:
    with _lock:
        refused[kind] += 1
        return refused[kind]


class _Captured(Exception):
    def __init__(self, parser: argparse.ArgumentParser):
        super().__init__('parser captured')
        self.parser = parser


def remote_parser() -> argparse.ArgumentParser:
    """python-can-remote's own argument parser: its ``main()`` runs until it calls
    ``parse_args``, which here hands the parser back instead of parsing."""
    from can_remote import __main__ as remote
    original = argparse.ArgumentParser.parse_args

    def capture(self, *args, **kwargs):
        raise _Captured(self)

    argparse.ArgumentParser.parse_args = capture
    try:
        remote.main()
    except _Captured as got:
        return got.parser
    finally:
        argparse.ArgumentParser.parse_args = original
    raise RuntimeError('python-can-remote main() returned without parsing its arguments')


def check_loopback(host) -> str:
    """host when it is an IPv4 loopback address literal, else HostRefused."""
    try:
        addr = ipaddress.ip_address(str(host))
    except ValueError:
        addr = None
    if addr is None or addr.version != 4 or not addr.is_loopback:
        n = _count('host')
        raise HostRefused(f'host {host!r} refused (refusal {n}): not a loopback IPv4 address literal; the '
                          f'simulation CAN server binds 127.0.0.1 only (or another 127.x.y.z)')
    return str(host)


def parse_remote_args(args: list[str]) -> argparse.Namespace:
    """The namespace python-can-remote's parser gives args, except that its host is None
    when no host option is given (python-can-remote would bind 0.0.0.0); argparse exits 2
    on an argument python-can-remote does not take. HostRefused when a host is given and
    is not loopback."""
    parser = remote_parser()
    parser.set_defaults(host=None)
    ns = parser.parse_args(args)
    if ns.host is not None:
        check_loopback(ns.host)
    return ns


def _guarded_server_class():
    from can_remote import server as S

    class NoFilesHandler(S.ClientRequestHandler):
        """python-can-remote's handler without its file server."""

        def send_trace_webpage(self):
            n = _count('http_file')
            LOG.warning('HTTP request for %r from %s refused (refusal %d): this server serves '
                        'no files', self.path[:200], self.address_string(), n)
            self.send_error(404, 'this server serves no files')

    class LoopbackServer(S.RemoteServer):
        def __init__(self, host='0.0.0.0', port=0, ssl_context=None, **config):
            check_loopback(host)
            super().__init__(host, port, ssl_context=ssl_context, **config)
            self.RequestHandlerClass = NoFilesHandler

    return LoopbackServer


def _refuse_periodic() -> None:
    from can_remote import server as S
    original_recv = S.RemoteServerProtocol.recv
    if getattr(original_recv, '_hcs_guard', False):
        return

    def recv(self, timeout=None):
        event = original_recv(self, timeout)
        if isinstance(event, dict) and str(event.get('type', '')).startswith('periodic_'):
            n = _count('periodic')
            LOG.warning('client %s request refused (refusal %d): periodic sends are not '
                        'scheduled inside this server', event['type'], n)
            self.send_error(RuntimeError(f"{event['type']} refused: this server schedules "
                                         f"no periodic sends; send each frame yourself"))
            return None   # the receive loop skips a None event
        return event

    recv._hcs_guard = True
    S.RemoteServerProtocol.recv = recv


def install() -> None:
    """Make python-can-remote's main() bind only loopback, serve no files and refuse
    periodic-send requests."""
    from can_remote import __main__ as remote
    if not getattr(remote.RemoteServer, '_hcs_guard', False):
        cls = _guarded_server_class()
        cls._hcs_guard = True
        remote.RemoteServer = cls
    _refuse_periodic()
