"""heli_bag's writer and repair: BagWriter round trips, flush + crash + reindex, purity."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from heli_bag.errors import BagRepairError, BagWriteError
from heli_bag.reindex import reindex
from heli_bag.typestore import heli_typestore
from heli_bag.writer import BagWriter
from heli_common.contract.graph import MOTOR_VOLTAGES


def _mv(store, i: int) -> bytes:
    t = store.types
    msg = t[MOTOR_VOLTAGES](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=i, nanosec=0), frame_id=''
        ),
        pitch=float(i),
        yaw=-1.0,
    )
    return store.serialize_cdr(msg, MOTOR_VOLTAGES)


def _read(path: Path) -> list[float]:
    with AnyReader([path]) as r:
        return [r.deserialize(d, c.msgtype).pitch for c, _, d in r.messages()]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_roundtrip_embeds_definitions(tmp_path, storage):
    store = heli_typestore()
    sink = BagWriter(tmp_path / 'bag', storage, store)
    sink.add_topic('/heli/voltage_cmd', MOTOR_VOLTAGES)
    for i in range(50):
        sink.write('/heli/voltage_cmd', 1000 + i, _mv(store, i))
    assert sink.close() == {'/heli/voltage_cmd': 50}
    assert _read(tmp_path / 'bag') == [float(i) for i in range(50)]
    with AnyReader([tmp_path / 'bag']) as r:
        conn = r.connections[0]
        assert conn.digest == store.hash_rihs01(MOTOR_VOLTAGES)
        assert 'float64 pitch' in conn.msgdef.data


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_interleaved_topics_over_many_chunks(tmp_path, storage, monkeypatch):
    """Topics interleaved at random, one added late, stamps going back, flushes, many chunks:
    every message comes back in order with its stamp, and the counts, the time range of the
    metadata and each chunk's time range (MCAP) are those of the messages written."""
    import random

    import heli_bag.mcap_write as mcap_write

    monkeypatch.setattr(mcap_write, 'CHUNK_SIZE', 2000)
    store = heli_typestore()
    rng = random.Random(7)
    sink = BagWriter(tmp_path / 'bag', storage, store)
    topics = ['/heli/a', '/heli/b', '/heli/c']
    for topic in topics[:2]:
        sink.add_topic(topic, MOTOR_VOLTAGES)
    written, t = [], 10_000
    for i in range(1500):
        if i == 200:
            sink.add_topic(topics[2], MOTOR_VOLTAGES)
        topic = rng.choice(topics if i >= 200 else topics[:2])
        t += rng.randint(-3, 10)
        write = sink.write if i % 2 else sink.topic_writer(topic)
        if i % 2:
            write(topic, t, _mv(store, i))
        else:
            write(t, _mv(store, i))
        written.append((topic, t, float(i)))
        if rng.random() < 0.01:
            sink.flush()
    counts = sink.close()
    assert counts == {tp: sum(1 for w in written if w[0] == tp) for tp in topics}
    with AnyReader([tmp_path / 'bag']) as r:
        got = [(c.topic, ts, r.deserialize(d, c.msgtype).pitch) for c, ts, d in r.messages()]
        stamps = [w[1] for w in written]
        assert r.start_time == min(stamps) and r.end_time == max(stamps) + 1
        assert {c.topic: c.msgcount for c in r.connections} == counts
    # rosbags sorts by stamp; the file order is the write order
    assert sorted(got, key=lambda g: (g[1], g[2])) == sorted(written, key=lambda w: (w[1], w[2]))
    if storage == 'mcap':
        _check_chunks(tmp_path / 'bag' / 'bag.mcap', written)
    with pytest.raises(BagWriteError, match='closed'):
        sink.topic_writer(topics[0])


def _check_chunks(path: Path, written: list) -> None:
    """Each chunk's time range (chunk record and chunk index) is that of its messages, and the
    chunks hold the messages in the order written."""
    import struct

    from heli_bag import mcap
    from heli_bag.read_mcap import mcap_index

    data = path.read_bytes()
    index = mcap_index(path)
    assert len(index.chunks) > 20
    order = []
    for ix in sorted(index.chunks, key=lambda c: c.chunk_start_offset):
        at = ix.chunk_start_offset + mcap.RECORD_HEAD
        head = mcap.chunk_head(data, at)
        body = data[head.records_at : head.records_at + head.uncompressed_size]
        times = []
        for op, rec, _ in mcap.records(body):
            if op == mcap.Op.MESSAGE:
                cid, _seq, log_time, _pub = struct.unpack_from('<HIQQ', rec, 0)
                times.append(log_time)
                order.append((index.channels[cid].topic, log_time))
        if times:
            assert (ix.start_time, ix.end_time) == (min(times), max(times))
            assert (head.start_time, head.end_time) == (min(times), max(times))
    assert order == [(w[0], w[1]) for w in written]


_CRASH = """
import os, sys
from heli_bag.writer import BagWriter
from heli_bag.typestore import heli_typestore
sys.path.insert(0, {here!r})
from test_bag import _mv
store = heli_typestore()
sink = BagWriter({path!r}, {storage!r}, store)
sink.add_topic('/heli/voltage_cmd', {mv!r})
for i in range(3000):
    sink.write('/heli/voltage_cmd', 1000 + i, _mv(store, i))
    if i in (999, 1999):
        sink.flush()
os._exit(9)   # dies like kill -9: no close, no metadata.yaml
"""


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_crash_then_reindex_recovers_flushed_prefix(tmp_path, storage):
    bag = tmp_path / 'bag'
    code = _CRASH.format(
        here=str(Path(__file__).parent), path=str(bag), storage=storage, mv=MOTOR_VOLTAGES
    )
    subprocess.run([sys.executable, '-c', code], check=False, timeout=60)
    assert not (bag / 'metadata.yaml').exists()
    counts = reindex(bag)
    assert counts == {'/heli/voltage_cmd': 2000}
    assert _read(bag) == [float(i) for i in range(2000)]
    # idempotent on a repaired (complete) bag
    assert reindex(bag) == counts
    assert _read(bag) == [float(i) for i in range(2000)]


def test_reindex_truncated_anywhere(tmp_path):
    """Cut a flushed MCAP file at many offsets: reindex always yields a readable prefix."""
    store = heli_typestore()
    src = tmp_path / 'src'
    sink = BagWriter(src, 'mcap', store)
    sink.add_topic('/heli/voltage_cmd', MOTOR_VOLTAGES)
    for i in range(400):
        sink.write('/heli/voltage_cmd', 1000 + i, _mv(store, i))
        if i % 50 == 49:
            sink.flush()
    sink.close()
    data = (src / 'src.mcap').read_bytes()
    previous = -1
    for k, cut in enumerate(range(40, len(data), max(1, len(data) // 37))):
        bag = tmp_path / f'cut{k}'
        bag.mkdir()
        (bag / f'cut{k}.mcap').write_bytes(data[:cut])
        n = reindex(bag).get('/heli/voltage_cmd', 0)
        got = _read(bag)
        assert got == [float(i) for i in range(n)]
        assert n % 50 == 0 and n >= previous
        previous = n
    assert previous >= 350


def test_reindex_errors(tmp_path):
    with pytest.raises(BagRepairError, match='expected one'):
        reindex(tmp_path)
    bag = tmp_path / 'bad'
    bag.mkdir()
    (bag / 'bad.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(BagRepairError, match='not an MCAP'):
        reindex(bag)


def test_core_is_pure():
    code = (
        'import sys, heli_bag.writer, heli_bag.typestore, heli_bag.reindex, heli_bag.read; '
        'assert "rclpy" not in sys.modules, "rclpy imported"'
    )
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60, env=dict(os.environ))
