"""foxglove_bridge: the graph's topics to Foxglove (foxglove.websocket.v1), and the
operator's page.

Every topic the graph offers (``include``/``exclude``, looked for every
``discovery_period_s``) is advertised as a channel with encoding ``cdr`` and its
``ros2msg`` schema (hcs_bag.schema, the text rosbag2 writes into MCAP). A topic is
subscribed once a client first subscribes to it, raw (the CDR bytes as they come,
taken on a thread of its own by hcs_bag.raw_receiver) and best effort (a reliable
publisher never waits for, nor resends to, the bridge); the bytes go to the clients
unchanged. Slow clients lose messages from their bounded queue, garbage-sending and
idle clients are closed (ws_server); all counted on /diagnostics.

With ``page_enabled`` it also serves the operator's page (page_server) from the
controller's status: mode, faults, gains with their revision, the last
``page_window_s`` of relative velocity against the set speed. The mode buttons call
/hcs/controller/set_mode only with ``allow_commands: true``. Both servers listen on
loopback addresses only, unless ``allow_non_loopback`` (the deployment flag).

    install/lib/hcs_live/foxglove_bridge --ros-args --params-file config/foxglove_bridge.yaml
"""
from __future__ import annotations

import sys
import threading

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from hcs_bag.raw_receiver import RawReceiver
from hcs_bag.schema import SchemaError, TypeName, schema_text
from hcs_bag.topic_filter import TopicFilter
from hcs_bag.typesupport import get_message
from hcs_common.ros_helpers import (ERROR, EXECUTOR, OK, WARN, DiagnosticsPublisher, declare_parameters,
                                    diag_status, param, parameter_counters, run_nodes)
from hcs_msgs.msg import ControllerStatus
from hcs_msgs.srv import SetMode

from hcs_live.foxglove_protocol import ChannelInfo
from hcs_live.loopback import check_bind_host
from hcs_live.operator_state import OperatorState
from hcs_live.page_server import PageServer
from hcs_live.ws_server import LiveServer

PARAMS = [
    param('host', 'string', 'address the Foxglove WebSocket server listens on (loopback)'),
    param('port', 'int', 'its TCP port (0 = any free port, reported on /diagnostics)',
          min=0, max=65535),
    param('allow_non_loopback', 'bool', 'deployment flag: allow host/page_host outside '
          '127.0.0.0/8 (an isolated vessel network); false on a workstation'),
    param('include', 'string', 'regex (full match) of topics to offer; empty = all'),
    param('exclude', 'string', 'regex (full match) of topics not to offer; empty = none'),
    param('discovery_period_s', 'double', 'how often the graph is searched for new topics',
          min=0.05, max=60.0),
    param('queue_depth', 'int', 'keep-last depth of each raw subscription', min=1, max=10000),
    param('client_queue_messages', 'int', 'bound of each client\'s send queue; beyond it the '
          'oldest message is dropped and counted', min=1, max=1_000_000),
    param('idle_timeout_s', 'double', 'a client holding no subscription this long is closed',
          min=0.1, max=3600.0),
    param('max_clients', 'int', 'WebSocket clients at once; more are closed at connect',
          min=1, max=100),
    param('max_frame_bytes', 'int', 'largest frame a client may send (subscribe lists); '
          'larger closes the client', min=1024, max=1 << 24),
    param('page_enabled', 'bool', 'serve the operator page'),
    param('page_host', 'string', 'address the operator page listens on (loopback)'),
    param('page_port', 'int', 'its TCP port (0 = any free port)', min=0, max=65535),
    param('allow_commands', 'bool', 'the page\'s mode buttons call set_mode (false = read-only)'),
    param('page_window_s', 'double', 'seconds of relative velocity the page plots', min=1.0, max=3600.0),
    param('page_sample_hz', 'double', 'samples per second kept for the plot', min=0.5, max=200.0),
    param('page_max_clients', 'int', 'pages connected at once (live event streams)', min=1, max=50),
    param('status_topic', 'string', 'the controller status the page shows'),
    param('set_mode_service', 'string', 'the service the mode buttons call'),
    param('set_mode_timeout_s', 'double', 'how long a mode button waits for the answer',
          min=0.1, max=30.0),
    param('diagnostics_period_s', 'double', 'period of /diagnostics reports', min=0.1, max=60.0),
    EXECUTOR,
]

BEST_EFFORT = dict(history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)


class FoxgloveBridge(Node):
    def __init__(self):
        super().__init__('foxglove_bridge')
        p = self.params = declare_parameters(self, PARAMS)
        host = check_bind_host('host', p['host'], p['allow_non_loopback'])
        page_host = check_bind_host('page_host', p['page_host'], p['allow_non_loopback'])
        self.filter = TopicFilter(p['include'], p['exclude'])
        self.channel_of: dict[str, int] = {}      # topic -> channel id
        self.types: dict[str, type] = {}
        self.skipped: dict[str, str] = {}
        self.subscribed: set[int] = set()
        self._wanted: set[int] = set()
        self._wanted_lock = threading.Lock()
        self.forwarded = 0
        self.decode_errors = 0
        self.server = LiveServer('hcs foxglove_bridge', host, p['port'],
                                 queue_messages=p['client_queue_messages'],
                                 idle_timeout_s=p['idle_timeout_s'], max_clients=p['max_clients'],
                                 max_frame_bytes=p['max_frame_bytes'], on_subscribe=self._want)
        self.state = OperatorState(p['page_window_s'], p['page_sample_hz'])
        self.page = None
        self.mode_client = self.create_client(SetMode, p['set_mode_service'])
        self.rx = RawReceiver(self, self._on_message)
        try:
            self.server.start()
        except OSError as exc:
            raise ValueError(f'parameter port: cannot listen on {host}:{p["port"]}: {exc}') from None
        self.url = f'ws://{host}:{self.server.port}'
        if p['page_enabled']:
            try:
                self.page = PageServer(page_host, p['page_port'], self.state,
                                       allow_commands=p['allow_commands'], set_mode=self._set_mode,
                                       max_event_clients=p['page_max_clients'])
            except OSError as exc:
                self.server.stop()
                raise ValueError(f'parameter page_port: cannot listen on {page_host}:'
                                 f'{p["page_port"]}: {exc}') from None
            self.page.serve_in_thread()
            self.page_url = f'http://{page_host}:{self.page.port}/'
        self.create_timer(p['discovery_period_s'], self.discover)
        self.create_timer(0.05, self._subscribe_wanted)
        self.diag = DiagnosticsPublisher(self, self.collect, p['diagnostics_period_s'])
        self.get_logger().info(
            f'Foxglove: open {self.url} (foxglove.websocket.v1)'
            + (f'; operator page: {self.page_url} ('
               f'{"commands allowed" if p["allow_commands"] else "read-only"})' if self.page else ''))
        self.discover()

    # -- topics ----------------------------------------------------------------------
    def discover(self):
        new = []
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channel_of or topic in self.skipped or not self.filter(topic):
                continue
            if len(types) != 1:
                self.skipped[topic] = f'{len(types)} types on one topic'
                continue
            try:
                cls = get_message(types[0])
                full = TypeName.parse(types[0]).full
                info = ChannelInfo(len(self.channel_of) + 1, topic, full, schema_text(full))
            except (SchemaError, LookupError) as exc:
                self.skipped[topic] = f'type {types[0]}: {exc}'
                self.get_logger().warning(f'not offering {topic}: {exc}')
                continue
            self.channel_of[topic] = info.id
            self.types[topic] = cls
            new.append(info)
        if new:
            self.server.add_channels(new)
        status = self.params['status_topic']
        if self.page and status in self.channel_of:
            self._want(self.channel_of[status])

    def _want(self, channel_id: int):
        """Server thread (a client subscribed) or this node: subscribe to it soon."""
        with self._wanted_lock:
            self._wanted.add(channel_id)

    def _subscribe_wanted(self):
        with self._wanted_lock:
            todo, self._wanted = self._wanted - self.subscribed, set()
        for topic, cid in self.channel_of.items():
            if cid in todo:
                self.rx.add(topic, self.types[topic],
                            QoSProfile(depth=self.params['queue_depth'], **BEST_EFFORT))
                self.subscribed.add(cid)
                self.get_logger().info(f'subscribed to {topic} (raw, best effort)')

    def _on_message(self, topic, data, _source_ns, receive_ns, _sequence=None):
        """Receive thread: to the clients as it came; the status also to the page."""
        self.forwarded += 1
        self.server.publish(self.channel_of[topic], receive_ns, data)
        if self.page is not None and topic == self.params['status_topic']:
            t_s = receive_ns * 1e-9
            if self.state.due(t_s):
                try:
                    m = deserialize_message(bytes(data), ControllerStatus)
                except Exception:  # noqa: BLE001 - a message this build cannot read
                    self.decode_errors += 1
                    return
                self.state.update(t_s, mode=m.mode, faults=m.faults, fault_flags=m.fault_flags,
                                  setpoint_mps=m.setpoint_mps, measurement_mps=m.measurement_mps,
                                  output=m.output, kp=m.kp, ki=m.ki, kd=m.kd,
                                  gains_revision=m.gains_revision, compensating=m.compensating)

    # -- the page's mode buttons ---------------------------------------------------------
    def _set_mode(self, mode: str) -> tuple[bool, str, str]:
        """HTTP thread: call set_mode and wait for the answer (the executor spins it)."""
        if not self.mode_client.service_is_ready():
            return False, f'{self.params["set_mode_service"]} is not offered', ''
        req = SetMode.Request()
        req.mode = mode
        future = self.mode_client.call_async(req)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self.params['set_mode_timeout_s']):
            future.cancel()
            return False, f'no answer within {self.params["set_mode_timeout_s"]} s', ''
        r = future.result()
        return bool(r.success), r.message, r.mode

    # -- diagnostics / shutdown ----------------------------------------------------------
    def collect(self):
        s = self.server.stats()
        dropped_clients = (s['clients_dropped_garbage'] + s['clients_dropped_idle']
                           + s['clients_dropped_oversize'] + s['clients_refused_full'])
        if self.rx.errors:
            # a message the bridge could not handle: loud, with the last reason
            level, msg = ERROR, f'{self.rx.errors} messages failed in the receive path: {self.rx.last_error}'
        elif s['messages_dropped_slow_client'] or dropped_clients:
            level = WARN
            msg = (f'{s["clients"]} clients; {s["messages_dropped_slow_client"]} messages dropped '
                   f'for slow clients, {dropped_clients} clients closed')
        else:
            level, msg = OK, f'{s["clients"]} clients, {len(self.channel_of)} topics offered'
        values = {'url': self.url, 'port': self.server.port, 'topics_offered': len(self.channel_of),
                  'topics_subscribed': len(self.subscribed), 'forwarded': self.forwarded,
                  'receive_lost_events': self.rx.lost, 'receive_errors': self.rx.errors,
                  'last_receive_error': self.rx.last_error,
                  'last_garbage': self.server.last_garbage, **s, **parameter_counters(self)}
        if self.page:
            values.update({'page_url': self.page_url, 'page_port': self.page.port,
                           'allow_commands': self.params['allow_commands'],
                           'status_decode_errors': self.decode_errors,
                           **{f'page_{k}': v for k, v in self.page.counts.items()}})
        for topic, why in self.skipped.items():
            values[f'skipped {topic}'] = why
        return [diag_status('foxglove_bridge', level, msg, values)]

    def close(self):
        if self.page:
            self.page.close()
        self.server.stop()
        self.rx.stop_accepting()
        self.rx.destroy()


def main(args=None) -> int:
    return run_nodes([FoxgloveBridge], args)


if __name__ == '__main__':
    sys.exit(main())
