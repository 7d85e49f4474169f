"""python-can-remote's binary message encoding (RemoteProtocolBase.send_msg), once, for
the two places that write its websocket frames themselves: the server's direct delivery
(unmasked, server to client) and the plant's batched sends (masked, client to server).
Needs the internals of python-can-remote 0.3 (pinned in constraints.txt)."""
from __future__ import annotations

import can
from can_remote import protocol as P  # framing constants only


def binary_payload(msg: can.Message) -> bytes:
    """The websocket payload python-can-remote's binary protocol carries for msg."""
    flags = ((P.IS_EXTENDED_ID if msg.is_extended_id else 0)
             | (P.IS_REMOTE_FRAME if msg.is_remote_frame else 0)
             | (P.IS_ERROR_FRAME if msg.is_error_frame else 0)
             | (P.IS_FD if msg.is_fd else 0)
             | (P.IS_BRS if msg.bitrate_switch else 0)
             | (P.IS_ESI if msg.error_state_indicator else 0))
    return (bytes([P.BINARY_MESSAGE_TYPE])
            + P.BINARY_MSG_STRUCT.pack(msg.timestamp, msg.arbitration_id, msg.dlc, flags)
            + bytes(msg.data))
