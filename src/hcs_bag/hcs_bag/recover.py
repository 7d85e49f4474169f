"""Restore a crashed recording (ROS-free).

Reads a truncated (or partly corrupt) MCAP up to its last complete record, skipping
chunks that fail their CRC, and writes a finished MCAP with the same schemas, channels,
metadata and messages (bytes and both times unchanged), plus a fresh summary, index and
``rosbag2`` metadata record.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from hcs_bag.bag_reader import BagError, ScanReport, scan
from hcs_bag.bag_writer import LIBRARY, PROFILE


@dataclass
class RecoverResult:
    source: str
    output: str
    messages: int
    dropped_messages: int           # messages on channels whose definition was lost
    per_topic: dict
    scan: ScanReport
    first_log_time_ns: int
    last_log_time_ns: int

    def describe(self) -> str:
        s = self.scan
        span = (self.last_log_time_ns - self.first_log_time_ns) / 1e9 if self.messages else 0.0
        lines = [f'recovered {self.messages} messages ({span:.3f} s, {len(self.per_topic)} topics) '
                 f'from {self.source} into {self.output}']
        if s.complete:
            lines.append('source was a complete file')
        else:
            lines.append(f'source: {s.problem} at byte offset {s.problem_offset}; '
                         f'kept everything up to offset {s.good_until} of {s.size}')
        for off, why in s.skipped_chunks:
            lines.append(f'skipped a corrupt chunk at byte offset {off}: {why}')
        if self.dropped_messages:
            lines.append(f'dropped {self.dropped_messages} messages whose channel record was lost')
        return '\n'.join(lines)


def recover(src: str, dst: str, chunk_size: int = 1 << 20) -> RecoverResult:
    if os.path.abspath(src) == os.path.abspath(dst):
        raise BagError(src, 0, 'output must differ from the input')
    rep = ScanReport(src)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    metadata: list[Metadata] = []
    # first pass validates and collects definitions; message order is preserved in the 2nd
    tmp = dst + '.part'
    os.makedirs(os.path.dirname(os.path.abspath(dst)), exist_ok=True)
    with open(tmp, 'wb') as out:
        w = Writer(out, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start(PROFILE, LIBRARY + ' recover')
        schema_map: dict[int, int] = {}
        channel_map: dict[int, int] = {}
        per_topic: dict[str, int] = {}
        count = dropped = 0
        first = last = 0
        for r in scan(src, strict=False, report=rep):
            if isinstance(r, Schema):
                if r.id not in schemas:
                    schemas[r.id] = r
                    schema_map[r.id] = w.register_schema(r.name, r.encoding, r.data)
            elif isinstance(r, Channel):
                if r.id not in channels:
                    channels[r.id] = r
                    channel_map[r.id] = w.register_channel(
                        r.topic, r.message_encoding, schema_map.get(r.schema_id, 0), dict(r.metadata))
            elif isinstance(r, Message):
                cid = channel_map.get(r.channel_id)
                if cid is None:
                    dropped += 1
                    continue
                w.add_message(cid, r.log_time, r.data, r.publish_time, r.sequence)
                topic = channels[r.channel_id].topic
                per_topic[topic] = per_topic.get(topic, 0) + 1
                first = r.log_time if count == 0 else min(first, r.log_time)
                last = max(last, r.log_time)
                count += 1
            elif isinstance(r, Metadata):
                metadata.append(r)
        if not rep.complete and rep.good_until <= 8:  # not even the header survived
            out.close()
            os.unlink(tmp)
            raise BagError(src, rep.problem_offset, f'nothing to recover: {rep.problem}')
        names = {m.name for m in metadata}
        for m in metadata:
            w.add_metadata(m.name, dict(m.metadata))
        if 'rosbag2' not in names:
            w.add_metadata('rosbag2', {'serialized_metadata': _rosbag2_metadata(
                dst, channels, schemas, per_topic, first, last, count)})
        w.finish()
    os.replace(tmp, dst)
    return RecoverResult(src, dst, count, dropped, per_topic, rep, first, last)


def _rosbag2_metadata(dst, channels, schemas, per_topic, first, last, count) -> str:
    import yaml
    name = os.path.basename(dst)
    topics = [{'topic_metadata': {
        'name': c.topic, 'type': schemas[c.schema_id].name if c.schema_id in schemas else '',
        'serialization_format': c.message_encoding,
        'offered_qos_profiles': c.metadata.get('offered_qos_profiles', ''),
        'type_description_hash': c.metadata.get('topic_type_hash', '')},
        'message_count': per_topic.get(c.topic, 0)} for c in channels.values()]
    duration = max(0, last - first)
    doc = {'rosbag2_bagfile_information': {
        'version': 8, 'storage_identifier': 'mcap', 'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': first}, 'message_count': count,
        'topics_with_message_count': topics, 'compression_format': '', 'compression_mode': '',
        'relative_file_paths': [name],
        'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': first},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': {'recovered_by': LIBRARY}, 'ros_distro': 'jazzy'}}
    return yaml.safe_dump(doc, sort_keys=False)
