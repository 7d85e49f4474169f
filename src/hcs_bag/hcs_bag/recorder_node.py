"""recorder: every topic of the graph into MCAP, as rosbag2 writes it.

Discovers topics every ``discovery_period_s`` (late topics are picked up), subscribes
with ``raw=True`` and a QoS adapted to the publishers' offers, and writes the CDR bytes
unchanged: log time = receive time, publish time = the header stamp when the message
starts with one, else the receive time. Chunks close after ``chunk_duration_s`` so a
SIGKILL loses at most that much (``recover`` restores the rest). SIGINT/SIGTERM finish
the file. It never overwrites: when the output (or a split) exists, for instance the
file of a crashed run a supervisor restarted it over, it records to ``NAME.1.mcap``,
``NAME.2.mcap``, ... instead and says so in its log and on /diagnostics (WARN,
existing_files_kept). Reports on /diagnostics: messages, bytes, drops (middleware message-lost
events + messages not written after a disk error), disk errors; on a write error (full
disk) it reports ERROR, closes what it has and stops writing, the rest of the graph is
unaffected.

    install/lib/hcs_bag/recorder --ros-args --params-file config/recorder.yaml -p output:=runs/x/run.mcap
"""
from __future__ import annotations

import sys
import time

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

from hcs_common.ros_helpers import (EXECUTOR, ERROR, OK, WARN, DiagnosticsPublisher,
                                    declare_parameters, diag_status, param, parameter_counters)

from hcs_bag.bag_writer import COMPRESSIONS, BagWriteError, BagWriter
from hcs_bag.qos import Qos, adapt_to_offers, qos_yaml
from hcs_bag.schema import SchemaError, TopicInfo, header_stamp_ns
from hcs_bag.topic_filter import TopicFilter
from hcs_bag.typesupport import get_message

PARAMS = [
    param('output', 'string', 'MCAP file to write (split files get _1, _2, ... suffixes)'),
    param('include', 'string', 'regex (full match) of topics to record; empty = all'),
    param('exclude', 'string', 'regex (full match) of topics not to record; empty = none'),
    param('discovery_period_s', 'double', 'how often the graph is searched for new topics',
          min=0.05, max=60.0),
    param('queue_depth', 'int', 'subscription history depth (keep last)', min=1, max=100000),
    param('chunk_size_bytes', 'int', 'close a chunk at this size', min=1024, max=1 << 30),
    param('chunk_duration_s', 'double', 'close a chunk when its first message is this old '
          '(bounds the loss after a SIGKILL)', min=0.01, max=60.0),
    param('compression', 'string', 'chunk compression', choices=COMPRESSIONS),
    param('max_file_size_bytes', 'int', 'split the recording at this size; 0 = never', min=0),
    param('max_file_duration_s', 'double', 'split the recording after this long; 0 = never',
          min=0.0),
    param('fsync', 'bool', 'fsync each chunk (power-loss safety, costs I/O)'),
    param('diagnostics_period_s', 'double', 'period of /diagnostics reports', min=0.1, max=60.0),
    param('write_enabled', 'bool', 'false = subscribe and count only (benchmark baseline)'),
    param('stats_file', 'string', 'if set, a JSON of the final counters is written here on exit'),
    EXECUTOR,
]


def _qos_from_rclpy(q) -> Qos:
    return Qos(history=int(q.history), depth=int(q.depth), reliability=int(q.reliability),
               durability=int(q.durability), deadline_ns=q.deadline.nanoseconds,
               lifespan_ns=q.lifespan.nanoseconds, liveliness=int(q.liveliness),
               liveliness_lease_ns=q.liveliness_lease_duration.nanoseconds,
               avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


class Recorder(Node):
    def __init__(self):
        super().__init__('recorder')
        p = self.params = declare_parameters(self, PARAMS)   # read-only: refusals counted
        self.filter = TopicFilter(p['include'], p['exclude'])
        try:
            self.writer = BagWriter(p['output'], chunk_size=p['chunk_size_bytes'],
                                    chunk_duration_s=p['chunk_duration_s'], compression=p['compression'],
                                    max_file_size_bytes=p['max_file_size_bytes'],
                                    max_file_duration_s=p['max_file_duration_s'], fsync=p['fsync'],
                                    if_exists='rename')
        except BagWriteError as exc:
            raise ValueError(f'parameter output: {exc}') from None
        self.subs = {}
        self.skipped: dict[str, str] = {}     # topic -> why it is not recorded
        self.lost = 0                         # middleware message-lost events
        self.not_written = 0                  # received after a disk error
        self.disk_errors = 0
        self.last_error = ''
        self.received = 0
        self.received_per_topic: dict[str, int] = {}
        self.first_rx_ns = self.last_rx_ns = 0
        self._rate_mark = (time.monotonic(), 0)
        self._rate = 0.0
        self.create_timer(p['discovery_period_s'], self.discover)
        self.create_timer(p['chunk_duration_s'] / 10, self.poll)
        self.diag = DiagnosticsPublisher(self, self.collect, p['diagnostics_period_s'])
        self._renames_logged = 0
        self._log_renames()
        self.get_logger().info(f'recording to {self.writer.current_path} (include {p["include"]!r}, '
                               f'exclude {p["exclude"]!r}, chunks <= {p["chunk_duration_s"]} s)')
        self.discover()

    # -- discovery ---------------------------------------------------------------
    def discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.skipped or not self.filter(topic):
                continue
            if len(types) != 1:
                self._skip(topic, f'{len(types)} types on one topic: {", ".join(types)}')
                continue
            typ = types[0]
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            try:
                msg_cls = get_message(typ)
                info = TopicInfo.from_installed(
                    topic, typ, qos_yaml([_qos_from_rclpy(e.qos_profile) for e in pubs]),
                    hash_override='')
            except (SchemaError, LookupError) as exc:
                self._skip(topic, f'type {typ} not installed here: {exc}')
                continue
            if not info.type_hash:
                info.type_hash = str(pubs[0].topic_type_hash)
            sub_q = adapt_to_offers([_qos_from_rclpy(e.qos_profile) for e in pubs], self.params['queue_depth'])
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=sub_q.depth,
                             reliability=ReliabilityPolicy(sub_q.reliability),
                             durability=DurabilityPolicy(sub_q.durability))
            self.writer.add_topic(info)
            # message-lost events: only with the SingleThreadedExecutor; the EventsExecutor of
            # rclpy 7.1.6 spins forever in EventHandler.take_data once such an event fires
            events = (SubscriptionEventCallbacks(message_lost=self._on_lost, use_default_callbacks=False)
                      if self.params['executor'] == 'single' else SubscriptionEventCallbacks(use_default_callbacks=False))
            self.subs[topic] = self.create_subscription(
                msg_cls, topic, self._callback(topic, info.has_stamp), qos, raw=True,
                event_callbacks=events)
            self.get_logger().info(f'recording {topic} [{typ}] '
                                   f'{"reliable" if sub_q.reliability == 1 else "best effort"}')

    def _skip(self, topic, why):
        self.skipped[topic] = why
        self.get_logger().warning(f'not recording {topic}: {why}')

    def _on_lost(self, info):
        self.lost += int(info.total_count_change)

    def _callback(self, topic, has_stamp):
        writer = self.writer
        now = time.time_ns
        counts = self.received_per_topic
        counts[topic] = 0
        write = self.params['write_enabled']   # false: count only

        def cb(data):
            t = now()
            self.received += 1
            counts[topic] += 1
            if not self.first_rx_ns:
                self.first_rx_ns = t
            self.last_rx_ns = t
            if not write:
                return
            if writer.closed:
                self.not_written += 1
                return
            stamp = header_stamp_ns(data) if has_stamp else None
            try:
                writer.write(topic, data, t, stamp if stamp else t)
            except BagWriteError as exc:
                self._disk_error(exc)
        return cb

    def _log_renames(self):
        """One warning per file name the writer found taken (BagWriter never overwrites)."""
        for wanted, used in self.writer.renamed[self._renames_logged:]:
            self.get_logger().warning(f'{wanted} exists (an earlier recording, left as it is): '
                                      f'recording to {used} instead')
        self._renames_logged = len(self.writer.renamed)

    def poll(self):
        if self.writer.closed:
            return
        if len(self.writer.renamed) != self._renames_logged:
            self._log_renames()
        try:
            self.writer.poll()
        except BagWriteError as exc:
            self._disk_error(exc)

    def _disk_error(self, exc):
        self.disk_errors += 1
        self.last_error = str(exc)
        self.get_logger().error(f'disk error, recording stopped: {exc}')
        try:
            self.writer.close()
        except BagWriteError as exc2:
            self.last_error += f'; closing failed too: {exc2}'
            self.writer.abandon()
        self.diag.publish_now()

    # -- diagnostics / shutdown ----------------------------------------------------
    def collect(self):
        w = self.writer
        now = time.monotonic()
        t0, n0 = self._rate_mark
        if now - t0 >= 0.5:
            self._rate = (self.received - n0) / (now - t0)
            self._rate_mark = (now, self.received)
        drops = self.lost + self.not_written
        if self.disk_errors:
            level, msg = ERROR, f'recording stopped: {self.last_error}'
        elif drops or self.skipped:
            level, msg = WARN, f'{drops} dropped, {len(self.skipped)} topics not recorded'
        elif w.renamed:
            level, msg = WARN, (f'recording to {w.current_path}: {w.renamed[-1][0]} existed '
                                f'(not overwritten)')
        else:
            level, msg = OK, f'recording {len(self.subs)} topics'
        values = {'output': w.current_path, 'files': len(w.files), 'topics': len(self.subs),
                  'messages': w.total_messages, 'bytes': w.total_bytes, 'received': self.received,
                  'msgs_per_s': round(self._rate, 1), 'drops': drops, 'message_lost_events': self.lost,
                  'not_written': self.not_written, 'disk_errors': self.disk_errors,
                  'existing_files_kept': len(w.renamed),
                  'last_existing_file': w.renamed[-1][0] if w.renamed else '',
                  **parameter_counters(self)}
        for topic, why in self.skipped.items():
            values[f'skipped {topic}'] = why
        return [diag_status('recorder', level, msg, values)]

    def close(self):
        if self.params['stats_file']:
            self._write_stats()
        if self.writer.closed:
            return
        try:
            files = self.writer.close()
            print(f'[recorder] wrote {self.writer.total_messages} messages '
                  f'({self.writer.total_bytes} bytes) to {", ".join(files)}', file=sys.stderr, flush=True)
        except BagWriteError as exc:
            print(f'[recorder] cannot finish the recording: {exc}', file=sys.stderr, flush=True)
            self.writer.abandon()


    def _write_stats(self):
        import json
        import os
        w = self.writer
        stats = {'received': self.received, 'received_per_topic': self.received_per_topic,
                 'written': w.total_messages, 'bytes': w.total_bytes,
                 'message_lost_events': self.lost, 'not_written': self.not_written,
                 'disk_errors': self.disk_errors, 'first_rx_ns': self.first_rx_ns,
                 'last_rx_ns': self.last_rx_ns, 'write_enabled': self.params['write_enabled'],
                 'executor': self.params['executor']}
        path = self.params['stats_file']
        try:
            with open(path + '.tmp', 'w') as f:
                json.dump(stats, f)
            os.replace(path + '.tmp', path)
        except OSError as exc:
            print(f'[recorder] cannot write {path}: {exc.strerror}', file=sys.stderr, flush=True)


def spin_node(factory, args=None) -> int:
    """Check the params files, rclpy.init, build the node, spin it on the executor its
    ``executor`` parameter names, finish cleanly on SIGINT/SIGTERM; a configuration
    error is one line and exit 2."""
    from rclpy.executors import ExternalShutdownException
    from hcs_common.ros_helpers import (CONFIG_ERRORS, check_shared_overrides, configuration_error,
                                        init, make_executor, spin)
    try:
        init(args)
    except CONFIG_ERRORS as exc:
        return configuration_error(exc)
    node = None
    try:
        try:
            node = factory()
            check_shared_overrides([node])
        except CONFIG_ERRORS as exc:
            return configuration_error(exc)
        kind = node.params['executor']
        executor = make_executor(kind)
        executor.add_node(node)
        spin(executor, kind)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - shutting down anyway
                pass
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def main(args=None) -> int:
    import faulthandler
    import signal
    faulthandler.register(signal.SIGUSR1)  # `kill -USR1 PID` prints every thread's stack
    return spin_node(Recorder, args)


if __name__ == '__main__':
    sys.exit(main())
