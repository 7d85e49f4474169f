"""What `ros2 bag info` prints about an MCAP recording (ROS-free).

Counts come from reading every message (hcs_bag.bag_reader), not from the summary
section, so a file whose summary is missing or wrong is still counted right. A path
is one .mcap file or a folder of them (a split recording: name_0.mcap, name_1.mcap...).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from hcs_bag.bag_reader import Bag


@dataclass
class TopicInfo:
    name: str
    type: str
    count: int = 0
    serialization_format: str = ''


@dataclass
class BagInfo:
    files: list[str]
    size_bytes: int
    storage_id: str = 'mcap'
    ros_distro: str = ''
    start_ns: int = 0
    end_ns: int = 0
    messages: int = 0
    topics: dict[str, TopicInfo] = field(default_factory=dict)

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns) if self.messages else 0


def bag_files(path: str) -> list[Path]:
    """The .mcap files of `path` (a file, or a folder's *.mcap in name order);
    FileNotFoundError/ValueError naming the path otherwise."""
    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob('*.mcap'))
        if not files:
            raise ValueError(f'{path}: folder holds no .mcap file')
        return files
    if not p.exists():
        raise FileNotFoundError(f'{path}: no such file')
    return [p]


def read_info(path: str) -> BagInfo:
    """BagInfo of every file of `path`. BagError (hcs_bag) names a file that is not MCAP."""
    files = bag_files(path)
    info = BagInfo([f.name for f in files], sum(f.stat().st_size for f in files))
    first = None
    for f in files:
        bag = Bag(str(f))
        for m in bag.messages():
            t = info.topics.get(m.topic)
            if t is None:
                ch = bag.channels[m.channel_id]
                t = info.topics[m.topic] = TopicInfo(m.topic, m.type, 0, ch.message_encoding)
            t.count += 1
            info.messages += 1
            first = m.log_time_ns if first is None else min(first, m.log_time_ns)
            info.end_ns = max(info.end_ns, m.log_time_ns)
        for ch in bag.channels.values():   # topics declared without a message
            if ch.topic not in info.topics:
                sch = bag.schemas.get(ch.schema_id)
                info.topics[ch.topic] = TopicInfo(ch.topic, sch.name if sch else '', 0,
                                                  ch.message_encoding)
        meta = bag.metadata.get('rosbag2', {}).get('serialized_metadata')
        if meta and not info.ros_distro:
            try:
                doc = yaml.safe_load(meta) or {}
                info.ros_distro = str(doc.get('rosbag2_bagfile_information', {}).get('ros_distro', ''))
            except yaml.YAMLError:
                pass
    info.start_ns = first or 0
    return info


def _size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024
    return f'{n} B'


def _stamp(ns: int) -> str:
    s, frac = divmod(ns, 1_000_000_000)
    return f"{time.strftime('%b %e %Y %H:%M:%S', time.localtime(s))}.{frac:09d} ({s}.{frac:09d})"


def info_text(info: BagInfo) -> str:
    """The `ros2 bag info` layout: 19-column labels, one line per topic."""
    pad = ' ' * 19
    lines = [f"{'Files:':<19}{info.files[0]}"] + [pad + f for f in info.files[1:]]
    d_s, d_frac = divmod(info.duration_ns, 1_000_000_000)
    lines += [f"{'Bag size:':<19}{_size(info.size_bytes)}",
              f"{'Storage id:':<19}{info.storage_id}"]
    if info.ros_distro:
        lines.append(f"{'ROS Distro:':<19}{info.ros_distro}")
    lines += [f"{'Duration:':<19}{d_s}.{d_frac:09d}s",
              f"{'Start:':<19}{_stamp(info.start_ns)}",
              f"{'End:':<19}{_stamp(info.end_ns)}",
              f"{'Messages:':<19}{info.messages}"]
    topics = sorted(info.topics.values(), key=lambda t: t.name)
    label = 'Topic information: '
    if not topics:
        lines.append(label)
    for i, t in enumerate(topics):
        lines.append((label if i == 0 else pad) + f'Topic: {t.name} | Type: {t.type} | '
                     f'Count: {t.count} | Serialization Format: {t.serialization_format}')
    lines += [f"{'Service:':<19}0", 'Service information: ']   # hcs records no services
    return '\n'.join(lines)
