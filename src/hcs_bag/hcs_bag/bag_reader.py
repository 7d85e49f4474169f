"""Sequential MCAP reading with exact error offsets (ROS-free).

One scanner serves the report, the player and ``recover``: it walks the top-level
records, validates each chunk (decompression, size, CRC) and yields schemas, channels,
messages and metadata in file order. ``strict=True`` (reading a finished file) raises
:class:`BagError` naming the file and byte offset of the first problem; ``strict=False``
(recovery) stops at a truncated or unparsable record, skips a chunk whose CRC fails, and
reports both through :class:`ScanReport`.
"""
from __future__ import annotations

import mmap
import os
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Metadata, Schema

MAGIC = b'\x89MCAP0\r\n'
_KNOWN = {int(o) for o in Opcode}


class BagError(Exception):
    """A file that cannot be read as MCAP: names the file and the byte offset."""

    def __init__(self, path: str, offset: int, reason: str):
        self.path, self.offset, self.reason = path, offset, reason
        super().__init__(f'{path}: {reason}' + (f' (at byte offset {offset})' if offset >= 0 else ''))


@dataclass
class ScanReport:
    path: str
    size: int = 0
    complete: bool = False          # footer and closing magic found
    good_until: int = 0             # end offset of the last complete, valid record
    problem: str = ''               # why scanning stopped early ('' = clean)
    problem_offset: int = -1
    skipped_chunks: list = field(default_factory=list)  # (offset, reason)
    chunks: int = 0
    messages: int = 0
    last_log_time_ns: int = 0


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == 'zstd':
        import zstandard
        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == 'lz4':
        import lz4.frame
        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == '':
        data = bytes(chunk.data)
    else:
        raise ValueError(f'unsupported chunk compression {chunk.compression!r}')
    if len(data) != chunk.uncompressed_size:
        raise ValueError(f'chunk decompresses to {len(data)} bytes, header says {chunk.uncompressed_size}')
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError('chunk CRC mismatch')
    return data


def _inner_records(data: bytes):
    pos, n = 0, len(data)
    while pos < n:
        if pos + 9 > n:
            raise ValueError('record header cut inside chunk')
        op, length = data[pos], struct.unpack_from('<Q', data, pos + 1)[0]
        body_start, body_end = pos + 9, pos + 9 + length
        if body_end > n:
            raise ValueError(f'record of {length} bytes overruns chunk')
        stream = ReadDataStream(BytesIO(data[body_start:body_end]))
        if op == Opcode.MESSAGE:
            yield Message.read(stream, length)
        elif op == Opcode.SCHEMA:
            yield Schema.read(stream)
        elif op == Opcode.CHANNEL:
            yield Channel.read(stream)
        pos = body_end


def scan(path: str, strict: bool = True, report: ScanReport | None = None) -> Iterator:
    """Yield Schema / Channel / Message / Metadata records of ``path`` in file order."""
    rep = report if report is not None else ScanReport(path)
    try:
        fh = open(path, 'rb')
    except OSError as exc:
        raise BagError(path, -1, f'cannot open: {exc.strerror}') from None
    with fh:
        size = os.fstat(fh.fileno()).st_size
        rep.size = size
        if size < len(MAGIC) or (mm := mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ))[:8] != MAGIC:
            raise BagError(path, 0, 'not an MCAP file (bad or missing magic)')
        try:
            yield from _scan(mm, path, size, strict, rep)
        finally:
            mm.close()


def _stop(rep: ScanReport, strict: bool, offset: int, reason: str) -> None:
    rep.problem, rep.problem_offset = reason, offset
    if strict:
        raise BagError(rep.path, offset, reason + (
            '' if 'truncated' not in reason else
            f'; data is complete up to offset {rep.good_until}: run `recover` to restore it'))


def _scan(mm, path, size, strict, rep):
    pos = len(MAGIC)
    rep.good_until = pos
    seen_header = False
    while True:
        if pos + 9 > size:
            _stop(rep, strict, pos, 'file truncated: no footer (recording did not finish)')
            return
        op = mm[pos]
        length = struct.unpack_from('<Q', mm, pos + 1)[0]
        body_start, body_end = pos + 9, pos + 9 + length
        if op not in _KNOWN and op < 0x80:
            _stop(rep, strict, pos, f'corrupt record: unknown opcode 0x{op:02x}')
            return
        if body_end > size:
            what = Opcode(op).name if op in _KNOWN else f'0x{op:02x}'
            _stop(rep, strict, pos, f'file truncated inside a {what} record of {length} bytes')
            return
        if not seen_header and op != Opcode.HEADER:
            _stop(rep, strict, pos, 'corrupt: first record is not a Header')
            return
        stream = ReadDataStream(BytesIO(mm[body_start:body_end]))
        try:
            if op == Opcode.HEADER:
                seen_header = True
            elif op == Opcode.CHUNK:
                chunk = Chunk.read(stream)
                try:
                    records = list(_inner_records(_decompress(chunk)))
                except Exception as exc:  # corrupt compressed data, CRC, inner framing
                    if strict:
                        _stop(rep, strict, pos, f'corrupt chunk: {exc}')
                    rep.skipped_chunks.append((pos, str(exc)))
                    pos = body_end
                    continue
                rep.chunks += 1
                for r in records:
                    if isinstance(r, Message):
                        rep.messages += 1
                        rep.last_log_time_ns = max(rep.last_log_time_ns, r.log_time)
                    yield r
            elif op in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA):
                yield {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel,
                       Opcode.METADATA: Metadata}[op].read(stream)
            elif op == Opcode.MESSAGE:
                r = Message.read(stream, length)
                rep.messages += 1
                rep.last_log_time_ns = max(rep.last_log_time_ns, r.log_time)
                yield r
            elif op == Opcode.DATA_END:
                pass
            elif op == Opcode.FOOTER:
                if mm[body_end:body_end + 8] != MAGIC:
                    rep.good_until = body_end
                    _stop(rep, strict, body_end, 'file truncated after the footer (closing magic missing)')
                    return
                rep.good_until = body_end + 8
                rep.complete = True
                return
        except BagError:
            raise
        except Exception as exc:
            _stop(rep, strict, pos, f'corrupt {Opcode(op).name} record: {exc}')
            return
        pos = body_end
        rep.good_until = pos


@dataclass
class RawMessage:
    topic: str
    type: str           # pkg/msg/Type
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    channel_id: int


class Bag:
    """A finished MCAP file: its channels, schemas, rosbag2 metadata and messages."""

    def __init__(self, path: str, strict: bool = True):
        self.path = path
        self.strict = strict
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict] = {}
        self.report = ScanReport(path)

    def messages(self, topics=None) -> Iterator[RawMessage]:
        self.report = ScanReport(self.path)
        for r in scan(self.path, self.strict, self.report):
            if isinstance(r, Message):
                ch = self.channels.get(r.channel_id)
                if ch is None:
                    if self.strict:
                        raise BagError(self.path, self.report.good_until,
                                       f'message on undeclared channel {r.channel_id}')
                    continue
                if topics is None or ch.topic in topics:
                    sch = self.schemas.get(ch.schema_id)
                    yield RawMessage(ch.topic, sch.name if sch else '', r.data, r.log_time,
                                     r.publish_time, r.channel_id)
            elif isinstance(r, Channel):
                self.channels[r.id] = r
            elif isinstance(r, Schema):
                self.schemas[r.id] = r
            elif isinstance(r, Metadata):
                self.metadata[r.name] = dict(r.metadata)

    def topic_types(self) -> dict[str, str]:
        return {c.topic: (self.schemas[c.schema_id].name if c.schema_id in self.schemas else '')
                for c in self.channels.values()}
