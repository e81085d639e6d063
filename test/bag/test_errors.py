"""heli_bag's error root, the writer as a context manager, and damaged bags (pure, no DDS).

Every failure of writing, reading, playing, scoring or repairing a bag is a ``BagError`` whose
message names the bag; a bag cut or corrupted anywhere gives one, never another exception.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from heli_bag import errors
from heli_bag.errors import (
    BagContentError,
    BagCorruptError,
    BagError,
    BagReadError,
    BagRepairError,
    BagWriteError,
    McapError,
)
from heli_bag.read import BagReader
from heli_bag.read_mcap import mcap_index
from heli_bag.reindex import reindex
from heli_bag.source import BagSource
from heli_bag.typestore import heli_typestore
from heli_bag.writer import BagWriter
from heli_common.contract.graph import MOTOR_VOLTAGES

STORE = heli_typestore()
TOPIC = '/heli/voltage_cmd'


def _mv(i: int) -> bytes:
    t = STORE.types
    msg = t[MOTOR_VOLTAGES](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=i, nanosec=0), frame_id=''
        ),
        pitch=float(i),
        yaw=-1.0,
    )
    return bytes(STORE.serialize_cdr(msg, MOTOR_VOLTAGES))


def _pitches(path) -> list[float]:
    with AnyReader([path]) as r:
        return [r.deserialize(d, c.msgtype).pitch for c, _, d in r.messages()]


class _Rows:
    """A row sink that keeps every message's bytes."""

    raw = False

    def __init__(self):
        self.rows: dict[int, bytes] = {}
        self.n = 0

    def next_index(self, n):
        idx = np.arange(self.n, self.n + n)
        self.n += n
        return idx

    def add_rows(self, rows, idx):
        for i, r in zip(idx, rows):
            self.rows[int(i)] = r.tobytes()

    def add_raw(self, data):
        self.rows[self.n] = bytes(data)
        self.n += 1


def _read_all(path) -> list[bytes]:
    sink, counts = _Rows(), {}
    with BagReader(path) as bag:
        bag.read({TOPIC: MOTOR_VOLTAGES}, {TOPIC: sink}, counts)
    return [sink.rows[i] for i in range(sink.n)]


def _bag(path, storage='mcap', n=300, flush_every=50):
    with BagWriter(path, storage, STORE) as w:
        w.add_topic(TOPIC, MOTOR_VOLTAGES)
        for i in range(n):
            w.write(TOPIC, 1000 + i, _mv(i))
            if flush_every and i % flush_every == flush_every - 1:
                w.flush()
    return path


def test_every_error_class_has_the_one_root():
    classes = [
        getattr(errors, name) for name in errors.__all__ if isinstance(getattr(errors, name), type)
    ]
    assert len(classes) == 7
    assert all(issubclass(c, BagError) for c in classes)
    assert issubclass(BagError, Exception) and not issubclass(BagError, ValueError)
    assert issubclass(McapError, BagCorruptError) and issubclass(BagCorruptError, BagReadError)
    assert issubclass(BagContentError, ValueError)  # heli_play's "not in the bag": exit 2


def test_writer_errors_name_the_bag(tmp_path):
    path = _bag(tmp_path / 'b', n=3)
    with pytest.raises(BagWriteError, match=f'{path}: exists already'):
        BagWriter(path, 'mcap', STORE)
    with BagWriter(tmp_path / 'c', 'sqlite3', STORE) as w:
        w.add_topic(TOPIC, MOTOR_VOLTAGES)
        with pytest.raises(BagWriteError, match=f'{tmp_path / "c"}: topic {TOPIC} added twice'):
            w.add_topic(TOPIC, MOTOR_VOLTAGES)
        with pytest.raises(BagWriteError, match='/nope not added'):
            w.write('/nope', 1, b'')
        with pytest.raises(BagWriteError, match='unknown to the typestore'):
            w.add_topic('/x', 'nope_msgs/msg/Nope')
    with pytest.raises(BagWriteError, match='bag closed'):
        w.write(TOPIC, 1, _mv(0))
    with pytest.raises(ValueError, match='storage must be one of'):
        BagWriter(tmp_path / 'd', 'rosbag1', STORE)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_an_exception_in_the_with_block_leaves_a_readable_bag(tmp_path, storage):
    path = tmp_path / 'bag'
    with pytest.raises(RuntimeError, match='boom'):
        with BagWriter(path, storage, STORE) as w:
            w.add_topic(TOPIC, MOTOR_VOLTAGES)
            for i in range(120):
                w.write(TOPIC, 1000 + i, _mv(i))
                if i == 49:
                    w.flush()
            raise RuntimeError('boom')
    assert w.closed and (path / 'metadata.yaml').is_file()
    assert _pitches(path) == [float(i) for i in range(120)]
    assert [m[-16:-8] for m in _read_all(path)] == [np.float64(i).tobytes() for i in range(120)]
    assert w.close() == {TOPIC: 120}  # idempotent


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_written_bags_follow_rosbag2_conventions(tmp_path, storage):
    path = _bag(tmp_path / 'bag', storage)
    from ruamel.yaml import YAML

    info = YAML(typ='safe').load((path / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == storage
    assert info['relative_file_paths'] == [f'bag.{"mcap" if storage == "mcap" else "db3"}']
    assert (
        info['message_count'] == 300 and info['starting_time']['nanoseconds_since_epoch'] == 1000
    )
    assert info['duration']['nanoseconds'] == 299
    (topic,) = info['topics_with_message_count']
    assert topic['topic_metadata']['type_description_hash'] == STORE.hash_rihs01(MOTOR_VOLTAGES)
    with AnyReader([path]) as r:
        assert r.message_count == 300 and r.duration == 300  # end exclusive
    if storage == 'mcap':
        index = mcap_index(path / 'bag.mcap')
        assert len(index.chunks) == 6 and index.plain  # one chunk per flush
        assert [c.topic for c in index.channels.values()] == [TOPIC]


def test_reading_errors_name_the_bag(tmp_path):
    with pytest.raises(BagReadError, match=f'{tmp_path / "absent"}: no such bag folder'):
        BagReader(tmp_path / 'absent')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagReadError, match='not a readable rosbag2 bag'):
        BagReader(tmp_path / 'empty')
    with pytest.raises(BagRepairError, match=f'{tmp_path / "empty"}: expected one'):
        reindex(tmp_path / 'empty')
    path = _bag(tmp_path / 'b', n=5)
    with pytest.raises(BagContentError, match=f'{path}: not in the bag: /nope'):
        BagSource(path, ['/nope'])


def _corrupt_index(path) -> None:
    """Point the first message index entry of the MCAP file far past its chunk."""
    f = path / f'{path.name}.mcap'
    data = bytearray(f.read_bytes())
    ix = mcap_index(f)
    off = ix.chunks[0].message_index_offsets[1]
    at = off + 9 + 2 + 4 + 8  # record head, channel, entries length, first log time
    data[at : at + 8] = (1 << 40).to_bytes(8, 'little')
    f.write_bytes(bytes(data))


def test_a_corrupt_message_index_is_a_clear_mcap_error(tmp_path):
    path = _bag(tmp_path / 'bag')
    _corrupt_index(path)
    with pytest.raises(McapError, match=f'{path / "bag.mcap"}: MCAP message index points past'):
        _read_all(path)


def _damaged(tmp_path, how: str):
    storage = 'sqlite3' if how == 'sqlite_garbage' else 'mcap'
    path = _bag(tmp_path / how, storage)
    f = next(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3'))
    data = f.read_bytes()
    if how == 'cut_half':
        f.write_bytes(data[: len(data) // 2])
    elif how == 'cut_footer':
        f.write_bytes(data[:-5])
    elif how == 'index':
        _corrupt_index(path)
    elif how == 'summary':
        f.write_bytes(data[:-60] + b'\xff' * 31 + data[-29:])
    else:
        f.write_bytes(b'garbage' * 100)
    return path


HOW = ['cut_half', 'cut_footer', 'index', 'summary', 'sqlite_garbage']


@pytest.mark.parametrize('how', HOW)
def test_damaged_bags_give_a_bag_error_when_read_played_and_scored(tmp_path, how):
    from heli_score.score import score_bag

    path = _damaged(tmp_path, how)
    with pytest.raises(BagReadError) as read:
        _read_all(path)
    assert str(path) in str(read.value)
    if how == 'index':  # playback reads the chunks, not the message index: all there
        assert len(list(BagSource(path).messages())) == 300
    else:
        with pytest.raises(BagReadError) as played:
            list(BagSource(path).messages())
        assert str(path) in str(played.value)
    with pytest.raises(BagError) as scored:
        score_bag(path)
    assert str(path) in str(scored.value)


def test_heli_score_cli_one_line_per_damaged_bag(tmp_path):
    bags = [str(_damaged(tmp_path, how)) for how in HOW]
    res = subprocess.run(
        ['heli_score', *bags, '--json'],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ),
    )
    assert res.returncode == 1 and 'Traceback' not in res.stderr, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == len(HOW), res.stderr
    for bag, line in zip(bags, lines):
        assert line.startswith(f'heli_score: {bag}') and f'{bag}: {bag}' not in line, line


def test_the_package_is_pure():
    code = (
        'import sys, heli_bag.writer, heli_bag.read, heli_bag.reindex, heli_bag.source, '
        'heli_bag.typestore; '
        'bad = [m for m in ("rclpy", "heli_common", "heli_score", "heli_record") '
        'if m in sys.modules]; assert not bad, bad'
    )
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)
