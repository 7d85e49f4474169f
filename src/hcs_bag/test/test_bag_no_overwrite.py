"""BagWriter never overwrites a file: a taken name is an error by default; with
if_exists='rename' (the recorder) it gets the next free NAME.<n>.mcap, the old file stays
byte-identical, the new one reads back with rosbags."""
import hashlib

from rclpy.serialization import serialize_message
from std_msgs.msg import String

from hcs_bag.bag_reader import Bag
from hcs_bag.bag_writer import BagWriter
from hcs_bag.qos import Qos, qos_yaml
from hcs_bag.schema import TopicInfo


def _write(path, n=20, **kw):
    t = [0]

    def clock():
        t[0] += 10_000_000
        return t[0]
    w = BagWriter(str(path), clock=clock, if_exists='rename', **kw)
    w.add_topic(TopicInfo.from_installed('/chat', 'std_msgs/msg/String', qos_yaml([Qos()])))
    for k in range(n):
        w.write('/chat', serialize_message(String(data=str(k))), 1_000 + k)
    w.close()
    return w


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_an_existing_recording_is_kept_and_the_new_one_takes_the_next_name(tmp_path):
    first = _write(tmp_path / 'run.mcap')
    assert first.renamed == [] and first.files[0].path == str(tmp_path / 'run.mcap')
    old = _digest(tmp_path / 'run.mcap')
    (tmp_path / 'crashed.mcap').write_bytes(b'\x89MCAP0\r\n truncated')   # not even valid MCAP
    crashed = _digest(tmp_path / 'crashed.mcap')
    for n in (1, 2):
        w = _write(tmp_path / 'run.mcap', n=5)
        assert w.renamed == [(str(tmp_path / 'run.mcap'), str(tmp_path / f'run.{n}.mcap'))]
    w = _write(tmp_path / 'crashed.mcap', n=5)
    assert w.files[0].path == str(tmp_path / 'crashed.1.mcap')
    assert _digest(tmp_path / 'run.mcap') == old and _digest(tmp_path / 'crashed.mcap') == crashed
    assert len(list(Bag(str(tmp_path / 'run.mcap')).messages())) == 20
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([tmp_path / 'run.2.mcap'], default_typestore=get_typestore(Stores.EMPTY)) as r:
        assert [r.deserialize(raw, c.msgtype).data for c, _, raw in r.messages()] == \
            [str(k) for k in range(5)]


def test_by_default_a_taken_name_is_an_error_naming_it(tmp_path):
    import pytest
    from hcs_bag.bag_writer import BagWriteError
    (tmp_path / 'run.mcap').write_bytes(b'old')
    with pytest.raises(BagWriteError, match='run.mcap exists: not overwritten'):
        BagWriter(str(tmp_path / 'run.mcap'))
    assert (tmp_path / 'run.mcap').read_bytes() == b'old'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['run.mcap']


def test_splits_never_overwrite_either(tmp_path):
    (tmp_path / 'run.mcap').write_bytes(b'old run')
    (tmp_path / 'run.1_1.mcap').write_bytes(b'old split')
    w = _write(tmp_path / 'run.mcap', n=60, max_file_size_bytes=1, chunk_size=1024)
    paths = [f.path for f in w.files]
    assert paths[0] == str(tmp_path / 'run.1.mcap')
    assert paths[1] == str(tmp_path / 'run.1_1.1.mcap')       # the split's own name was taken
    assert paths[2] == str(tmp_path / 'run.1_2.mcap')
    assert (tmp_path / 'run.mcap').read_bytes() == b'old run'
    assert (tmp_path / 'run.1_1.mcap').read_bytes() == b'old split'
    assert sum(len(list(Bag(p).messages())) for p in paths) == 60
