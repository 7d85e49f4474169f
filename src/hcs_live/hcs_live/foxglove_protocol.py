"""The Foxglove WebSocket protocol, subprotocol ``foxglove.websocket.v1`` (ROS-free).

Server to client: JSON text frames ``serverInfo``, ``advertise``, ``unadvertise``,
``status``; binary frames ``message data``: opcode 0x01, uint32 LE subscription id,
uint64 LE receive time (ns), then the message bytes (here the CDR as it came off
DDS). Client to server: ``subscribe`` {subscriptions: [{id, channelId}]} and
``unsubscribe`` {subscriptionIds: [...]}. Anything else a client sends (a binary
frame, text that is not JSON, an unknown op, a malformed field) is a ProtocolError:
this server advertises no client capability, so there is nothing else to accept.
"""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass

SUBPROTOCOL = 'foxglove.websocket.v1'
OP_MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')   # opcode, subscription id, timestamp ns
STATUS_INFO, STATUS_WARNING, STATUS_ERROR = 0, 1, 2
_U32_MAX = 0xFFFFFFFF


class ProtocolError(ValueError):
    """A client frame this server does not accept; the text says which field."""


@dataclass(frozen=True)
class ChannelInfo:
    id: int
    topic: str
    schema_name: str        # pkg/msg/Type
    schema: str             # ros2msg text (hcs_bag.schema.schema_text)
    encoding: str = 'cdr'
    schema_encoding: str = 'ros2msg'

    def advert(self) -> dict:
        return {'id': self.id, 'topic': self.topic, 'encoding': self.encoding,
                'schemaName': self.schema_name, 'schema': self.schema,
                'schemaEncoding': self.schema_encoding}


def server_info(name: str, session_id: str) -> str:
    return json.dumps({'op': 'serverInfo', 'name': name, 'capabilities': [],
                       'supportedEncodings': [], 'metadata': {}, 'sessionId': session_id})


def advertise(channels) -> str:
    return json.dumps({'op': 'advertise', 'channels': [c.advert() for c in channels]})


def unadvertise(channel_ids) -> str:
    return json.dumps({'op': 'unadvertise', 'channelIds': list(channel_ids)})


def status(level: int, message: str) -> str:
    return json.dumps({'op': 'status', 'level': level, 'message': message})


def message_data(subscription_id: int, timestamp_ns: int, payload) -> bytes:
    return _HEADER.pack(OP_MESSAGE_DATA, subscription_id, timestamp_ns) + bytes(payload)


def parse_message_data(frame: bytes) -> tuple[int, int, bytes]:
    """(subscription id, timestamp ns, payload) of a binary message data frame."""
    if len(frame) < _HEADER.size or frame[0] != OP_MESSAGE_DATA:
        raise ProtocolError(f'not a message data frame ({len(frame)} bytes, opcode '
                            f'{frame[0] if frame else None})')
    _, sub, ts = _HEADER.unpack_from(frame)
    return sub, ts, bytes(frame[_HEADER.size:])


def _u32(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= _U32_MAX:
        raise ProtocolError(f'{what} must be an integer in [0, 2^32), got {value!r:.40}')
    return value


def parse_client(frame) -> tuple[str, list]:
    """A client frame -> ('subscribe', [(subscription id, channel id), ...]) or
    ('unsubscribe', [subscription id, ...]); ProtocolError for anything else."""
    if isinstance(frame, (bytes, bytearray, memoryview)):
        raise ProtocolError(f'binary frame of {len(frame)} bytes: this server accepts no '
                            'client publishing (no clientPublish capability)')
    try:
        msg = json.loads(frame)
    except ValueError as exc:
        raise ProtocolError(f'text frame is not JSON: {exc}') from None
    if not isinstance(msg, dict):
        raise ProtocolError(f'a JSON object with "op" expected, got {type(msg).__name__}')
    op = msg.get('op')
    if op == 'subscribe':
        subs = msg.get('subscriptions')
        if not isinstance(subs, list) or not subs:
            raise ProtocolError('subscribe: "subscriptions" must be a non-empty list')
        out = []
        for i, s in enumerate(subs):
            if not isinstance(s, dict):
                raise ProtocolError(f'subscribe: subscriptions[{i}] must be an object')
            out.append((_u32(s.get('id'), f'subscriptions[{i}].id'),
                        _u32(s.get('channelId'), f'subscriptions[{i}].channelId')))
        return op, out
    if op == 'unsubscribe':
        ids = msg.get('subscriptionIds')
        if not isinstance(ids, list) or not ids:
            raise ProtocolError('unsubscribe: "subscriptionIds" must be a non-empty list')
        return op, [_u32(v, f'subscriptionIds[{i}]') for i, v in enumerate(ids)]
    raise ProtocolError(f'op {op!r:.40} not accepted (subscribe, unsubscribe)')
