"""python-can's virtual bus, with each receiver's acceptance filters applied by the sender.

Registered as the python-can interface `filtered_virtual` (entry point `can.interface`
in setup.py, python-can's plugin mechanism) and used inside the simulation's CAN server
(hcs_can.sim.server): python-can-remote's server opens one bus per connected client,
with the client's `can_filters`, and runs one thread per client that waits on that bus.

Why: `virtual` queues a deep copy of every frame for every other bus and leaves the
filtering to the receiver, so each frame wakes every client's server thread, most of
them only to drop it, and those wake-ups contend for one GIL on the path of every
frame. Here a frame is copied and queued only for buses whose filters accept it, which is what a
CAN controller's acceptance filter does in hardware: nothing reaches the CPU.

Semantics are `virtual`'s otherwise (the same channels: plain VirtualBus instances on
the same channel still get every frame; the receive side still checks its filters).
"""
from __future__ import annotations

import queue
import threading
import time
from typing import Any

from can import CanOperationError, Message
from can.interfaces.virtual import VirtualBus

# queue -> its bus, for every FilteredVirtualBus alive (a plain VirtualBus's queue is absent)
_bus_of_queue: dict[int, 'FilteredVirtualBus'] = {}
_registry_lock = threading.Lock()


class FilteredVirtualBus(VirtualBus):
    """A VirtualBus whose send() skips receivers whose acceptance filters drop the frame.

    `deliver`: None (frames for this bus are queued; recv() returns them), or a callable
    that takes each accepted frame instead, in the sender's thread (the CAN server sets
    one per client: hcs_can.sim.direct_delivery). Every direct receiver of a frame
    gets the same Message object: deliver must not modify it."""

    deliver = None

    def __init__(self, channel: Any = 'channel-0', receive_own_messages: bool = False,
                 rx_queue_size: int = 0, preserve_timestamps: bool = False, **kwargs: Any):
        super().__init__(channel=channel, receive_own_messages=receive_own_messages,
                         rx_queue_size=rx_queue_size, preserve_timestamps=preserve_timestamps,
                         **kwargs)
        self.channel_info = f'Filtered virtual bus channel {self.channel_id}'
        with _registry_lock:
            _bus_of_queue[id(self.queue)] = self

    def send(self, msg: Message, timeout: float | None = None) -> None:
        self._check_if_open()
        timestamp = msg.timestamp if self.preserve_timestamps else time.time()
        all_sent = True
        shared = None  # one message for every receiver with a `deliver` (they only read it)
        for bus_queue in list(self.channel):
            if bus_queue is self.queue and not self.receive_own_messages:
                continue
            peer = _bus_of_queue.get(id(bus_queue))
            if peer is not None and not peer._matches_filters(msg):
                continue  # the receiver's acceptance filter drops it: never queued
            if peer is not None and peer.deliver is not None:
                if shared is None:
                    shared = self._stamped(msg, timestamp, True)
                peer.deliver(shared)
                continue
            try:  # a new Message per queue, as virtual's deepcopy (data copied, not shared)
                bus_queue.put(self._stamped(msg, timestamp, bus_queue is not self.queue),
                              block=True, timeout=timeout)
            except queue.Full:
                all_sent = False
        if not all_sent:
            raise CanOperationError('Could not send message to one or more recipients')

    def _stamped(self, msg: Message, timestamp: float, is_rx: bool) -> Message:
        return Message(timestamp=timestamp, arbitration_id=msg.arbitration_id,
                       is_extended_id=msg.is_extended_id, is_remote_frame=msg.is_remote_frame,
                       is_error_frame=msg.is_error_frame, channel=self.channel_id,
                       dlc=msg.dlc, data=bytearray(msg.data), is_fd=msg.is_fd,
                       is_rx=is_rx, bitrate_switch=msg.bitrate_switch,
                       error_state_indicator=msg.error_state_indicator, check=False)

    def shutdown(self) -> None:
        with _registry_lock:
            _bus_of_queue.pop(id(self.queue), None)
        super().shutdown()
