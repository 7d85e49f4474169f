"""Nothing leaves this machine: every process the project starts has
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and the UDP-on-127.0.0.1 Fast DDS profile, and
the CAN server listens on 127.0.0.1 only."""
from __future__ import annotations

import socket
import sys
from pathlib import Path

from hcs_sim_tools.graph import Graph, repo_root, wait_for

NODE = '''
import rclpy, time
rclpy.init()
n = rclpy.create_node('locality_probe')
time.sleep(30)
'''


def listening_addresses(port: int) -> set[str]:
    """Local addresses of sockets in LISTEN state on `port` (from /proc/net/tcp*)."""
    found = set()
    for table, family in (('/proc/net/tcp', socket.AF_INET), ('/proc/net/tcp6', socket.AF_INET6)):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr_hex, port_hex = local.split(':')
            if state != '0A' or int(port_hex, 16) != port:
                continue
            raw = bytes.fromhex(addr_hex)
            if family == socket.AF_INET:
                found.add(socket.inet_ntop(family, raw[::-1]))
            else:
                found.add(socket.inet_ntop(family, b''.join(raw[i:i + 4][::-1] for i in range(0, 16, 4))))
    return found


def environ_of(pid: int) -> dict:
    data = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
    return dict(item.decode(errors='replace').split('=', 1) for item in data if b'=' in item)


def test_can_server_binds_loopback_only(tmp_path):
    with Graph(tmp_path) as g:
        can = g.start_can()
        addrs = listening_addresses(can.port)
        assert addrs == {'127.0.0.1'}, addrs


def test_ros_processes_get_localhost_discovery(tmp_path):
    with Graph(tmp_path) as g:
        p = g.start_python('probe', ['-c', NODE])
        wait_for(lambda: p.alive(), 5.0)
        env = environ_of(p.pid)
        assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
        assert env['ROS_DOMAIN_ID'] == str(g.domain.domain_id)


def test_ros_processes_use_the_udp_localhost_profile(tmp_path):
    """config/fastdds_localhost.xml: UDP on 127.0.0.1, no shared-memory transport (a
    restarted node could lose a publisher's samples through it: the file's comment).
    Two nodes with it map no /dev/shm/fastrtps_port* file; a node without it maps its
    own ports (so the check can fail). A node with the profile still writes into the
    ports of a peer that announces them, so every process here must carry it."""
    from hcs_common import paths
    node = NODE.replace("time.sleep(30)", "time.sleep(2)\nprint('up', flush=True)\ntime.sleep(30)")

    def shm_ports(pid):
        return {ln.split('/')[-1] for ln in Path(f'/proc/{pid}/maps').read_text().splitlines()
                if '/dev/shm/fastrtps_port' in ln}
    with Graph(tmp_path) as g:
        nodes = [g.start_python(f'probe{i}', ['-c', node]) for i in range(2)]
        for p in nodes:
            wait_for(lambda p=p: 'up' in p.log_text(), 30.0, what='node up')
        for p in nodes:
            assert environ_of(p.pid)['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(paths.fastdds_profile())
            assert shm_ports(p.pid) == set(), p.name
    with Graph(tmp_path / 'default') as g:
        p = g.start_python('probe_shm', ['-c', node], env_extra={'FASTRTPS_DEFAULT_PROFILES_FILE': ''})
        wait_for(lambda: 'up' in p.log_text(), 30.0, what='node up')
        assert shm_ports(p.pid), 'the default transports map shared-memory ports'


def test_every_script_sources_env_or_sets_localhost():
    root = repo_root()
    for script in list((root / 'scripts').glob('*.sh')) + [root / '.ci' / 'run']:
        text = script.read_text()
        starts_ros = any(s in text for s in ('install/lib', 'can_remote', 'rclpy', 'pytest', 'bench/'))  # host 127.0.0.1 check below
        if script.name == 'env.sh' or not starts_ros:
            continue
        assert ('scripts/env.sh' in text or 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in text), script


def test_can_server_refuses_a_non_loopback_host_and_defaults_to_loopback():
    import pytest
    from hcs_can.sim.server import loopback_args, main
    assert loopback_args(['-p', '1']) == ['-H', '127.0.0.1', '-p', '1']
    assert loopback_args(['-H', '127.0.0.1', '-p', '1']) == ['-H', '127.0.0.1', '-p', '1']
    with pytest.raises(ValueError, match='127.0.0.1 only'):
        loopback_args(['-H', '0.0.0.0'])
    assert main(['--host', '0.0.0.0', '-p', '1']) == 2     # refused before anything binds
