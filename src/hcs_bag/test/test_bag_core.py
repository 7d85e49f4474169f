"""Writer / reader / recover cores against the independent readers (rosbags, mcap_ros2)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message

from hcs_bag.bag_reader import Bag, BagError
from hcs_bag.bag_writer import BagWriter
from hcs_bag.qos import Qos, qos_yaml
from hcs_bag.recover import recover
from hcs_bag.schema import TopicInfo, header_stamp_ns, schema_text


class FakeClock:
    def __init__(self):
        self.t = 0

    def __call__(self):
        return self.t


def _messages(n):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from hcs_msgs.msg import PlantTruth
    from std_msgs.msg import String
    out = []
    for i in range(n):
        t = PlantTruth()
        t.header.stamp.sec, t.header.stamp.nanosec = 1000 + i, 5
        t.crane_tip_vz_mps = 0.01 * i
        s = String(data=f'msg {i}')
        d = DiagnosticArray()
        d.status = [DiagnosticStatus(name='x', values=[KeyValue(key='frames_decoded', value=str(i))])]
        out += [('/hcs/sim/truth', 'hcs_msgs/msg/PlantTruth', serialize_message(t)),
                ('/chatter', 'std_msgs/msg/String', serialize_message(s)),
                ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', serialize_message(d))]
    return out


def _write(path, n=50, clock=None, **kw):
    clock = clock or FakeClock()
    w = BagWriter(str(path), clock=clock, **kw)
    written = []
    for k, (topic, typ, data) in enumerate(_messages(n)):
        if topic not in w.topics:
            w.add_topic(TopicInfo.from_installed(topic, typ, qos_yaml([Qos()])))
        clock.t += 10_000_000  # 10 ms per message
        stamp = header_stamp_ns(data) if w.topics[topic].has_stamp else None
        w.write(topic, data, 1_000_000_000 + k * 10_000_000, stamp)
        written.append((topic, data))
    return w, written


def test_roundtrip_rosbags_and_mcap_ros2(tmp_path):
    path = tmp_path / 'a.mcap'
    w, written = _write(path)
    w.close()
    # rosbags, types only from the file's schemas
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        got = [(c.topic, bytes(raw)) for c, _, raw in reader.messages()]
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
        assert {c.topic: c.msgtype for c in reader.connections} == {
            '/hcs/sim/truth': 'hcs_msgs/msg/PlantTruth', '/chatter': 'std_msgs/msg/String',
            '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
    assert got == written
    assert decoded[0].header.stamp.sec == 1000 and decoded[1].data == 'msg 0'
    assert decoded[2].status[0].values[0].key == 'frames_decoded'
    # mcap_ros2 decoder
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        assert r.get_header().profile == 'ros2'
        summary = r.get_summary()
        for ch in summary.channels.values():
            assert ch.message_encoding == 'cdr'
            assert ch.metadata['offered_qos_profiles'].startswith('- history: 1')
            assert ch.metadata['topic_type_hash'].startswith('RIHS01_')
        for sch in summary.schemas.values():
            assert sch.encoding == 'ros2msg'
            assert sch.data.decode() == schema_text(sch.name)
        n = sum(1 for _ in r.iter_decoded_messages())
        assert n == len(written)
        assert 'rosbag2' in {m.name for m in r.iter_metadata()}
    # publish time = header stamp, log time = receive time
    msgs = list(Bag(str(path)).messages())
    truth = [m for m in msgs if m.topic == '/hcs/sim/truth']
    assert truth[0].publish_time_ns == 1000 * 10**9 + 5
    chatter = [m for m in msgs if m.topic == '/chatter']
    assert chatter[0].publish_time_ns == chatter[0].log_time_ns


def test_chunks_close_by_age_and_truncation_recovers(tmp_path):
    path = tmp_path / 'crash.mcap'
    w, written = _write(path, n=100, chunk_duration_s=0.5)   # 300 msgs, 10 ms apart
    # simulate SIGKILL: the OS file holds what was flushed; never call close()
    w._stream.flush()
    crashed = tmp_path / 'copy.mcap'
    shutil.copy(path, crashed)
    w.abandon()
    with pytest.raises(BagError) as exc:
        list(Bag(str(crashed)).messages())
    assert 'truncated' in str(exc.value) and str(crashed) in str(exc.value)
    fixed = tmp_path / 'fixed.mcap'
    res = recover(str(crashed), str(fixed))
    # everything but the open chunk (< 0.5 s = 50 messages) is back
    assert len(written) - 50 <= res.messages < len(written)
    back = [(m.topic, m.data) for m in Bag(str(fixed)).messages()]
    assert back == written[:res.messages]
    # cut in the middle of a chunk too
    data = crashed.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: len(data) * 2 // 3])
    res2 = recover(str(cut), str(tmp_path / 'fixed2.mcap'))
    assert 0 < res2.messages < res.messages
    assert 'truncated' in res2.scan.problem


def test_corrupt_chunk_skipped_and_bad_files_named(tmp_path):
    path = tmp_path / 'ok.mcap'
    w, written = _write(path, n=100, chunk_duration_s=0.5)
    w.close()
    data = bytearray(path.read_bytes())
    msgs_ok = list(Bag(str(path)).messages())
    # flip bytes in the middle of the second chunk's compressed data
    from mcap.reader import make_reader
    with open(path, 'rb') as f:
        idx = make_reader(f).get_summary().chunk_indexes[1]
    mid = idx.chunk_start_offset + idx.chunk_length // 2
    data[mid:mid + 8] = b'\xff' * 8
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(data))
    with pytest.raises(BagError) as exc:
        list(Bag(str(bad)).messages())
    assert str(bad) in str(exc.value) and 'offset' in str(exc.value)
    assert f'offset {idx.chunk_start_offset}' in str(exc.value)
    res = recover(str(bad), str(tmp_path / 'fixed.mcap'))
    assert [o for o, _ in res.scan.skipped_chunks] == [idx.chunk_start_offset]
    assert 0 < res.messages < len(msgs_ok)
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'hello world, not an mcap' * 10)
    with pytest.raises(BagError, match='not an MCAP file'):
        recover(str(garbage), str(tmp_path / 'g2.mcap'))
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    with pytest.raises(BagError, match='not an MCAP file'):
        list(Bag(str(empty)).messages())


def test_cli_errors_are_one_line_without_traceback(tmp_path):
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'\x89MCAP0\r\n' + b'\x01' + b'\xff' * 20)
    env = dict(os.environ)
    for mod, args in (('hcs_bag.recover_cli', [str(garbage), '-o', str(tmp_path / 'x.mcap')]),
                      ('hcs_bag.report_cli', [str(garbage), '--out', str(tmp_path / 'rep')])):
        p = subprocess.run([sys.executable, '-m', mod, *args], capture_output=True, text=True,
                           env=env, timeout=120)
        assert p.returncode != 0
        assert 'Traceback' not in p.stderr
        assert str(garbage) in p.stderr and 'offset' in p.stderr


def test_split_by_size(tmp_path):
    path = tmp_path / 'run.mcap'
    w, written = _write(path, n=200, chunk_size=4096, max_file_size_bytes=8192)
    files = w.close()
    assert len(files) > 2 and files[0] == str(path) and files[1] == str(tmp_path / 'run_1.mcap')
    back = []
    for f in files:
        back += [(m.topic, m.data) for m in Bag(f).messages()]
    assert back == written


def test_split_by_duration(tmp_path):
    path = tmp_path / 'run.mcap'
    # 600 messages 10 ms apart on the writer's clock = 6 s; split every 2.5 s
    w, written = _write(path, n=200, max_file_duration_s=2.5)
    files = w.close()
    assert len(files) == 3
    per_file = [sum(1 for _ in Bag(f).messages()) for f in files]
    assert sum(per_file) == len(written) and per_file[:2] == [249, 250]


def test_playback_plan_offset_filter_and_qos(tmp_path):
    from hcs_bag.playback import due_wall_ns, load_plan
    from hcs_bag.qos import RELIABILITY_BEST_EFFORT
    from hcs_bag.topic_filter import TopicFilter
    path = tmp_path / 'p.mcap'
    clock = FakeClock()
    w = BagWriter(str(path), clock=clock)
    w.add_topic(TopicInfo.from_installed('/a', 'std_msgs/msg/String', qos_yaml([Qos()])))
    w.add_topic(TopicInfo.from_installed('/b', 'std_msgs/msg/String',
                                         qos_yaml([Qos(reliability=RELIABILITY_BEST_EFFORT)])))
    t0 = 5 * 10**9
    for k in range(100):   # 1 s, 10 ms apart, written out of order in pairs
        w.write('/b' if k % 2 else '/a', b'\x00\x01\x00\x00' + bytes([k]), t0 + (k ^ 1) * 10**7)
    w.close()
    msgs, topics, first = load_plan(str(path), TopicFilter('.*', ''), start_offset_s=0.5)
    assert first == t0 + 5 * 10**8 and len(msgs) == 50
    assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
    assert topics['/a'].reliable and not topics['/b'].reliable
    msgs, topics, _ = load_plan(str(path), TopicFilter('.*', '/b'))
    assert {m.topic for m in msgs} == {'/a'} and set(topics) == {'/a'}
    assert due_wall_ns(t0 + 10**9, t0, 100, 2.0) == 100 + 5 * 10**8
    with pytest.raises(ValueError, match='parameter include'):
        TopicFilter('(', '')
