"""Where a server of hcs_live may listen (ROS-free): a loopback address only, unless
the deployment says otherwise (`allow_non_loopback`, for a vessel's isolated network)."""
from __future__ import annotations

import ipaddress


class BindRefused(ValueError):
    """A listen address outside loopback without the deployment flag."""


def check_bind_host(key: str, host: str, allow_non_loopback: bool) -> str:
    """`host` when it is a loopback address (127.0.0.0/8, ::1, 'localhost'), or any
    address when allow_non_loopback; BindRefused naming `key` otherwise."""
    if host == 'localhost':
        return '127.0.0.1'
    try:
        addr = ipaddress.ip_address(host)
    except ValueError:
        raise BindRefused(f'{key}: {host!r} is not an IP address (give 127.0.0.1)') from None
    if not addr.is_loopback and not allow_non_loopback:
        raise BindRefused(f'{key}: {host} is not a loopback address; the live view binds '
                          '127.0.0.1 only (allow_non_loopback: true is the deployment flag '
                          'for an isolated network)')
    return host
