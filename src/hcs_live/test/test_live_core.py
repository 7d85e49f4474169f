"""hcs_live's ROS-free cores: the Foxglove protocol frames, the bind check, the page state,
and the WebSocket server's bounded queues (a real server on 127.0.0.1)."""
from __future__ import annotations

import asyncio
import json
import math
import struct

import pytest

from hcs_live import foxglove_protocol as fp
from hcs_live.loopback import BindRefused, check_bind_host
from hcs_live.operator_state import OperatorState


def test_message_data_frame_layout():
    frame = fp.message_data(7, 123456789012, b'\x00\x01\x00\x00abc')
    assert frame[0] == 0x01
    assert struct.unpack_from('<IQ', frame, 1) == (7, 123456789012)
    assert fp.parse_message_data(frame) == (7, 123456789012, b'\x00\x01\x00\x00abc')


@pytest.mark.parametrize('frame, why', [
    (b'\x01\x02', 'binary frame'), ('not json', 'not JSON'), ('[1]', 'JSON object'),
    ('{"op": "advertise"}', "op 'advertise'"), ('{"op": "subscribe"}', 'non-empty list'),
    ('{"op": "subscribe", "subscriptions": [{"id": -1, "channelId": 1}]}', 'subscriptions[0].id'),
    ('{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": true}]}', 'channelId'),
    ('{"op": "unsubscribe", "subscriptionIds": ["a"]}', 'subscriptionIds[0]'),
])
def test_client_garbage_is_a_protocol_error_naming_the_field(frame, why):
    with pytest.raises(fp.ProtocolError, match=why.replace('[', r'\[').replace(']', r'\]')):
        fp.parse_client(frame)


def test_client_subscribe_and_unsubscribe():
    assert fp.parse_client('{"op":"subscribe","subscriptions":[{"id":0,"channelId":3}]}') == \
        ('subscribe', [(0, 3)])
    assert fp.parse_client('{"op":"unsubscribe","subscriptionIds":[0, 4]}') == ('unsubscribe', [0, 4])


def test_advertise_carries_cdr_and_ros2msg():
    c = fp.ChannelInfo(1, '/x', 'std_msgs/msg/String', 'string data\n')
    doc = json.loads(fp.advertise([c]))
    assert doc == {'op': 'advertise', 'channels': [{'id': 1, 'topic': '/x', 'encoding': 'cdr',
                   'schemaName': 'std_msgs/msg/String', 'schema': 'string data\n',
                   'schemaEncoding': 'ros2msg'}]}


@pytest.mark.parametrize('host', ['0.0.0.0', '192.168.1.4', '::', 'example.org', ''])
def test_non_loopback_hosts_are_refused(host):
    with pytest.raises(BindRefused):
        check_bind_host('page_host', host, False)


def test_loopback_hosts_and_the_deployment_flag():
    assert check_bind_host('host', '127.0.0.1', False) == '127.0.0.1'
    assert check_bind_host('host', '::1', False) == '::1'
    assert check_bind_host('host', 'localhost', False) == '127.0.0.1'
    assert check_bind_host('host', '10.0.0.5', True) == '10.0.0.5'


def test_operator_state_keeps_the_window_at_the_sample_rate():
    st = OperatorState(window_s=2.0, sample_hz=10.0)
    for i in range(500):               # 5 s at 100 Hz
        t = i * 0.01
        st.update(t, mode='COMPENSATING', faults=[], fault_flags=0, setpoint_mps=-0.3,
                  measurement_mps=math.nan if i == 499 else -0.29, output=0.1, kp=0.1, ki=1.0,
                  kd=0.0, gains_revision=3, compensating=True)
    snap = st.snapshot()
    assert 20 <= len(snap['samples']) <= 21
    ts = [s[0] for s in snap['samples']]
    assert ts[-1] - ts[0] <= 2.0 + 1e-9
    assert snap['latest']['gains_revision'] == 3 and snap['latest']['mode'] == 'COMPENSATING'
    later = st.snapshot(since=snap['seq'])
    assert later['samples'] == []
    json.dumps(snap, allow_nan=False)   # NaN becomes null: the page's JSON stays valid


def test_slow_client_is_dropped_for_and_publish_never_blocks():
    from websockets.asyncio.client import connect
    from hcs_live.ws_server import LiveServer
    srv = LiveServer('t', '127.0.0.1', 0, queue_messages=5, idle_timeout_s=30.0, max_clients=2,
                     max_frame_bytes=4096)
    srv.add_channels([fp.ChannelInfo(1, '/x', 'std_msgs/msg/String', 'string data\n')])
    port = srv.start()
    try:
        async def run():
            async with connect(f'ws://127.0.0.1:{port}', subprotocols=[fp.SUBPROTOCOL], max_queue=1) as ws:
                assert json.loads(await ws.recv())['op'] == 'serverInfo'
                assert json.loads(await ws.recv())['channels'][0]['topic'] == '/x'
                await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': 9, 'channelId': 1}]}))
                for _ in range(200):
                    if srv.wanted(1):
                        break
                    await asyncio.sleep(0.01)
                # ~120 MB offered to a client that reads nothing: publish returns every
                # time (a blocking publish would hang here), the queue keeps 5
                for _ in range(2000):
                    srv.publish(1, 1, b'\x00' * 60000)
        asyncio.run(run())
        stats = srv.stats()
        assert stats['messages_dropped_slow_client'] > 1000, stats
    finally:
        srv.stop()
