"""Read a heli-ftc bag (rosbag2, MCAP or sqlite3) into NumPy arrays.

Pure module (no rclpy, no heli_interfaces import): messages are decoded from their CDR bytes.
JointState, MotorVoltages and ControllerState take a fast path: messages of one byte length are
stacked into a ``(n, length)`` uint8 array, the field offsets are parsed once from the first
row, every row is checked to have the same layout (string lengths, array counts, joint names)
and the float64 fields are read as column views. Rows that differ (and big-endian CDR) go
through the rosbags typestore. Types are decoded from the bag's embedded definitions, with
heli_interfaces' own ``.msg`` text and ROS 2 Jazzy's standard types as the fallback, so bags
written by a real ``ros2 bag record`` read the same way.

Arrays are ``[pitch, yaw]`` on the last axis; stamps are integer nanoseconds (header stamps).
"""
from __future__ import annotations

import itertools
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.storage_mcap import McapReader, decompress
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ['BagError', 'Series', 'RunData', 'TOPICS', 'read_run', 'decode_stamped']

JS = 'sensor_msgs/msg/JointState'
MV = 'heli_interfaces/msg/MotorVoltages'
CS = 'heli_interfaces/msg/ControllerState'
FS = 'heli_interfaces/msg/FaultState'
STR = 'std_msgs/msg/String'
#: message types kept as raw bytes and decoded one by one (variable length, few or text)
_RAW_TYPES = (FS, STR)

#: topic -> (role, expected type)
TOPICS = {
    '/heli/ground_truth': ('truth', JS),
    '/heli/measured_joint_states': ('measured', JS),
    '/heli/joint_states': ('encoder', JS),
    '/heli/controller_state': ('controller', CS),
    '/heli/voltage_cmd': ('voltage_cmd', MV),
    '/heli/motor_voltages': ('motor_voltages', MV),
    '/heli/fault_state': ('fault_state', FS),
    '/heli/fdi_state': ('fdi_state', STR),   # JSON of heli_fdi (controller fdi.mode monitor/active)
}
_BATCH = 100_000
_JOINTS = ('pitch', 'yaw')
_CS_FIELDS = ('reference', 'reference_rate', 'reference_accel', 'measured', 'rate_estimate',
              'error', 'error_rate', 'sliding', 'command_raw', 'command', 'setpoint')


class BagError(ValueError):
    """A bag that cannot be scored: unreadable, truncated, corrupt, or lacking topics."""


@dataclass
class Series:
    """One topic as arrays: ``t`` (n,) int64 header stamps in ns; ``fields`` name -> (n, 2)."""

    t: np.ndarray
    fields: dict[str, np.ndarray]
    law: str = ''

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass
class RunData:
    """The arrays of one bag. ``series`` role -> Series (roles of :data:`TOPICS`)."""

    path: Path
    series: dict[str, Series] = field(default_factory=dict)
    faults: list[dict] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    fdi: list[dict] = field(default_factory=list)   # /heli/fdi_state documents, by stamp


# ----------------------------------------------------------------------------- CDR layouts

def _al(o: int, n: int) -> int:
    return (o + n - 1) // n * n


def _u32(b, o: int) -> int:
    return struct.unpack_from('<I', b, o + 4)[0]


def _layout_header(b, keys) -> int:
    """Offsets (relative to the CDR body, after the 4-byte encapsulation) past std_msgs/Header."""
    keys.append((8, 4))
    return 12 + _u32(b, 8)


def _layout(msgtype: str, b: bytes):
    """(fields {name: (offset, count)}, keys [(offset, nbytes)] that must match, extra) of one row."""
    keys: list[tuple[int, int]] = []
    o = _layout_header(b, keys)
    fields: dict[str, tuple[int, int]] = {}
    extra = None
    if msgtype == MV:
        o = _al(o, 8)
        fields = {'pitch': (o, 1), 'yaw': (o + 8, 1)}
    elif msgtype == JS:
        o = _al(o, 4)
        keys.append((o, 4))
        names = []
        cnt = _u32(b, o)
        o += 4
        for _ in range(cnt):
            o = _al(o, 4)
            n = _u32(b, o)
            keys.append((o, 4 + n))
            names.append(bytes(b[o + 8:o + 8 + n - 1]).decode())
            o += 4 + n
        for name in ('position', 'velocity', 'effort'):
            o = _al(o, 4)
            keys.append((o, 4))
            c = _u32(b, o)
            o += 4
            if c:
                o = _al(o, 8)
            fields[name] = (o, c)
            o += 8 * c
        extra = names
    elif msgtype == CS:
        o = _al(o, 4)
        keys.append((o, 4))
        n = _u32(b, o)
        extra = bytes(b[o + 8:o + 8 + n - 1]).decode()
        o = _al(o + 4 + n, 8)
        for name in _CS_FIELDS:
            fields[name] = (o, 2)
            o += 16
        if len(b) - 4 < o + 1:  # another definition (e.g. without setpoint): typestore path
            raise IndexError('controller_state layout differs from heli_interfaces')
    else:
        raise KeyError(msgtype)
    return fields, keys, extra


def _joint_order(names) -> list[int] | None:
    try:
        return [list(names).index(j) for j in _JOINTS]
    except ValueError:
        return None


def _fast(msgtype: str, buf: np.ndarray):
    """Decode rows of equal length (``buf``: (n, length) uint8, CDR with encapsulation header).

    Returns (t, fields, law, leftover rows as bytes for the typestore path).
    """
    if not buf.shape[0]:
        return None, {}, '', []
    row0 = buf[0].tobytes()
    if row0[1] != 1:   # not little-endian CDR
        return None, {}, '', [r.tobytes() for r in buf]
    try:
        fields, keys, extra = _layout(msgtype, row0)
    except (struct.error, UnicodeDecodeError, IndexError):
        return None, {}, '', [r.tobytes() for r in buf]
    ok = buf[:, 1] == 1
    for off, nb in keys:
        ok &= np.all(buf[:, 4 + off:4 + off + nb] == buf[0, 4 + off:4 + off + nb], axis=1)
    left = [buf[i].tobytes() for i in np.flatnonzero(~ok)]
    if left:
        buf = buf[ok]

    def f64(off: int, count: int) -> np.ndarray:
        return np.ascontiguousarray(buf[:, 4 + off:4 + off + 8 * count]).view('<f8').reshape(-1, count)

    sec = np.ascontiguousarray(buf[:, 4:8]).view('<i4').reshape(-1).astype(np.int64)
    nsec = np.ascontiguousarray(buf[:, 8:12]).view('<u4').reshape(-1).astype(np.int64)
    t = sec * 1_000_000_000 + nsec
    out: dict[str, np.ndarray] = {}
    law = ''
    if msgtype == MV:
        out['voltage'] = np.hstack([f64(*fields['pitch']), f64(*fields['yaw'])])
    elif msgtype == JS:
        order = _joint_order(extra)
        if order is None:
            return None, {}, '', left   # rows with other joint names are dropped (not pitch/yaw)
        for name, (off, c) in fields.items():
            if c == len(extra):
                out[name] = f64(off, c)[:, order]
        if 'position' not in out:
            return None, {}, '', left
    else:
        law = extra
        for name, (off, c) in fields.items():
            out[name] = f64(off, c)
    return t, out, law, left


def _slow(msgtype: str, raws: list[bytes], store):
    """Typestore path for rows the fast path refused (one message at a time)."""
    ts, rows, law = [], {}, ''
    for raw in raws:
        m = store.deserialize_cdr(raw, msgtype)
        ts.append(int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec))
        if msgtype == MV:
            vals = {'voltage': [m.pitch, m.yaw]}
        elif msgtype == JS:
            order = _joint_order(m.name)
            if order is None:
                ts.pop()
                continue
            vals = {k: [getattr(m, k)[i] for i in order] for k in ('position', 'velocity', 'effort')
                    if len(getattr(m, k)) == len(m.name)}
        else:
            law = law or m.law
            vals = {k: list(getattr(m, k)) for k in _CS_FIELDS if hasattr(m, k)}
        for k, v in vals.items():
            rows.setdefault(k, []).append(v)
    return (np.array(ts, dtype=np.int64), {k: np.asarray(v, dtype=float).reshape(-1, 2)
                                           for k, v in rows.items()}, law)


class _Accum:
    """Messages of one topic awaiting decoding, grouped by byte length; decoded in batches."""

    def __init__(self, msgtype: str, store) -> None:
        self.msgtype, self.store = msgtype, store
        self.rows: dict[int, list] = {}
        self.pending = 0
        self.parts: list = []
        self.law = ''

    def add_raw(self, raw: bytes) -> None:
        self.rows.setdefault(len(raw), []).append(raw)
        self.pending += 1
        if self.pending >= _BATCH and self.msgtype not in _RAW_TYPES:
            self.drain()

    def add_rows(self, buf: np.ndarray) -> None:
        self.rows.setdefault(buf.shape[1], []).append(buf)
        self.pending += buf.shape[0]
        if self.pending >= _BATCH and self.msgtype not in _RAW_TYPES:
            self.drain()

    def drain(self) -> None:
        for length, items in self.rows.items():
            arrays = [x for x in items if isinstance(x, np.ndarray)]
            raws = [x for x in items if not isinstance(x, np.ndarray)]
            if raws:
                arrays.append(np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), length))
            buf = arrays[0] if len(arrays) == 1 else np.concatenate(arrays)
            t, f, lw, left = _fast(self.msgtype, buf)
            self.law = self.law or lw
            if t is not None and len(t):
                self.parts.append((t, f))
            if left:
                t, f, lw = _slow(self.msgtype, left, self.store)
                self.law = self.law or lw
                if len(t):
                    self.parts.append((t, f))
        self.rows.clear()
        self.pending = 0

    def series(self) -> Series:
        self.drain()
        return _concat(self.parts, self.law)


def decode_stamped(msgtype: str, raws: list[bytes], store) -> Series:
    """Decode CDR messages of one type into a :class:`Series` (sorted by stamp)."""
    acc = _Accum(msgtype, store)
    for r in raws:
        acc.add_raw(r)
    return acc.series()


def _concat(parts, law: str = '') -> Series:
    if not parts:
        return Series(np.zeros(0, dtype=np.int64), {}, law)
    names = set.intersection(*(set(f) for _, f in parts))
    t = np.concatenate([p[0] for p in parts])
    fields = {k: np.concatenate([p[1][k] for p in parts]) for k in sorted(names)}
    order = np.argsort(t, kind='stable')
    return Series(t[order], {k: v[order] for k, v in fields.items()}, law)


# ----------------------------------------------------------------------------- reading

def _typestore(connections):
    typs: dict = {}
    for c in connections:
        if c.msgdef.format == MessageDefinitionFormat.MSG and c.msgdef.data:
            try:
                typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            except Exception:  # noqa: BLE001 - fall back to our own definitions below
                pass
    try:
        from heli_record.types import heli_typestore
        fallback = heli_typestore()
    except Exception:  # noqa: BLE001 - heli_interfaces .msg not found: standard types only
        fallback = get_typestore(Stores.ROS2_JAZZY)
    for k, v in fallback.fielddefs.items():
        typs.setdefault(k, v)
    store = get_typestore(Stores.EMPTY)
    store.register(typs)
    return store


def _fault_rows(raws: list[bytes], store) -> list[dict]:
    """Faults in order of first appearance, with the stamp of the first FaultState listing each."""
    seen: dict[int, dict] = {}
    msgs = [store.deserialize_cdr(raw, FS) for raw in raws]
    msgs.sort(key=lambda m: (int(m.header.stamp.sec), int(m.header.stamp.nanosec)))
    for m in msgs:
        stamp = int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)
        for f in m.faults:
            d = f.description
            entry = seen.setdefault(int(f.id), {
                'id': int(f.id), 'target': d.target, 'model': d.model,
                'magnitude': [float(x) for x in d.magnitude], 'start': float(d.start),
                'duration': float(d.duration), 'seed': int(d.seed), 'listed_ns': stamp,
                'active_ns': None})
            if f.active and entry['active_ns'] is None:
                entry['active_ns'] = stamp
    return list(seen.values())


def _fdi_rows(raws: list[bytes], store) -> list[dict]:
    """The JSON documents of ``/heli/fdi_state`` in stamp order (``stamp_ns``); bad ones skipped."""
    import json
    docs = []
    for raw in raws:
        try:
            doc = json.loads(store.deserialize_cdr(raw, STR).data)
        except ValueError:
            continue
        if isinstance(doc, dict) and isinstance(doc.get('stamp_ns'), int):
            docs.append(doc)
    docs.sort(key=lambda d: d['stamp_ns'])
    return docs


def _mcap_fast(storage, conns, accs: dict, counts: dict) -> None:
    """Read wanted messages of an indexed MCAP file chunk by chunk, vectorised.

    The message index of each chunk gives the offsets of a channel's records in the
    decompressed chunk; records of one length are gathered into a (n, length) array at once.
    """
    by_id = {c.id: c for c in conns}
    bio = storage.bio
    for ch in sorted(storage.chunks, key=lambda c: c.chunk_start_offset):
        ids = [cid for cid in ch.message_index_offsets if cid in by_id]
        if not ids:
            continue
        bio.seek(ch.chunk_start_offset + 9 + 24)
        crc = struct.unpack('<I', bio.read(4))[0]
        bio.seek(ch.chunk_start_offset + 9 + 40 + len(ch.compression))
        data = decompress(bio.read(ch.compressed_size), ch.compression, ch.uncompressed_size, crc)
        chunk = np.frombuffer(data, dtype=np.uint8)
        idx_start = ch.chunk_start_offset + ch.chunk_length
        bio.seek(idx_start)
        index = bio.read(ch.message_index_length)
        for cid in ids:
            o = ch.message_index_offsets[cid] - idx_start
            if index[o] != 0x07:
                raise BagError(f'bad MCAP message index at offset {idx_start + o}')
            n_bytes = struct.unpack_from('<I', index, o + 11)[0]
            pairs = np.frombuffer(index, dtype='<u8', count=n_bytes // 8, offset=o + 15).reshape(-1, 2)
            offs = pairs[:, 1].astype(np.int64)
            if offs.size == 0:
                continue
            if offs.max() + 31 > chunk.size:
                raise BagError('MCAP message index points past its chunk')
            rec_len = chunk[offs[:, None] + np.arange(1, 9)].copy().view('<u8').reshape(-1).astype(np.int64)
            dlen = rec_len - 22
            start = offs + 31
            if np.any(dlen < 0) or np.any(start + dlen > chunk.size):
                raise BagError('MCAP message record exceeds its chunk')
            conn = by_id[cid]
            acc = accs[conn.topic]
            counts[conn.topic] = counts.get(conn.topic, 0) + int(offs.size)
            for length in np.unique(dlen):
                sel = start[dlen == length]
                if acc.msgtype in _RAW_TYPES:
                    for s0 in sel:
                        acc.add_raw(bytes(chunk[s0:s0 + length]))
                else:
                    acc.add_rows(chunk[sel[:, None] + np.arange(length)])


def _sqlite_fast(storage, conns, accs: dict, counts: dict) -> None:
    """Read wanted messages of a rosbag2 sqlite3 file, a batch of rows at a time."""
    for conn in conns:
        acc = accs[conn.topic]
        cur = storage.dbconn.execute('SELECT data FROM messages WHERE topic_id = ?', (conn.id,))
        while True:
            batch = [bytes(r[0]) for r in itertools.islice(cur, _BATCH)]
            if not batch:
                break
            counts[conn.topic] = counts.get(conn.topic, 0) + len(batch)
            if acc.msgtype in _RAW_TYPES:
                for raw in batch:
                    acc.add_raw(raw)
                continue
            lens = np.fromiter(map(len, batch), dtype=np.int64, count=len(batch))
            for length in np.unique(lens):
                sel = batch if lens[0] == lens[-1] == length and np.all(lens == length) else [
                    batch[i] for i in np.flatnonzero(lens == length)]
                acc.add_rows(np.frombuffer(b''.join(sel), dtype=np.uint8).reshape(len(sel), int(length)))


def read_run(path: str | Path) -> RunData:
    """Read the topics of :data:`TOPICS` from the bag folder ``path``.

    Indexed MCAP files and sqlite3 files are read directly (see :func:`_mcap_fast`); anything
    else (unindexed MCAP, per-message compression) through rosbags' generic reader.

    Raises:
        BagError: the bag cannot be opened or read (missing, truncated, corrupt).
    """
    path = Path(path)
    run = RunData(path)
    try:
        reader = Reader(path)
        reader.open()
    except Exception as err:  # noqa: BLE001 - rosbags raises several kinds; all mean "unreadable"
        raise BagError(_why(err)) from err
    try:
        store = _typestore(reader.connections)
        wanted = {c.topic for c in reader.connections
                  if c.topic in TOPICS and c.msgtype == TOPICS[c.topic][1]}
        accs = {t: _Accum(TOPICS[t][1], store) for t in wanted}
        faults: list = []
        storages = getattr(reader.storage, 'storages', None)
        generic = storages is None or reader.storage.metadata.compression_mode == 'message'
        if not generic:
            for st in storages:
                conns = [c for c in st.connections if c.topic in wanted and c.msgtype == TOPICS[c.topic][1]]
                if isinstance(st, McapReader) and st.chunks:
                    _mcap_fast(st, conns, accs, run.counts)
                elif isinstance(st, Sqlite3Reader):
                    _sqlite_fast(st, conns, accs, run.counts)
                else:
                    for conn, bag_ts, raw in st.messages(conns):
                        accs[conn.topic].add_raw(raw)
                        run.counts[conn.topic] = run.counts.get(conn.topic, 0) + 1
        else:
            conns = [c for c in reader.connections if c.topic in wanted]
            for conn, bag_ts, raw in reader.messages(connections=conns):
                accs[conn.topic].add_raw(raw)
                run.counts[conn.topic] = run.counts.get(conn.topic, 0) + 1
        for topic, acc in accs.items():
            if acc.msgtype == FS:
                faults = _fault_rows([r for rows in acc.rows.values() for r in rows], store)
                continue
            if acc.msgtype == STR:
                run.fdi = _fdi_rows([r for rows in acc.rows.values() for r in rows], store)
                continue
            s = acc.series()
            if len(s):
                run.series[TOPICS[topic][0]] = s
        run.faults = faults
    except BagError:
        raise
    except Exception as err:  # noqa: BLE001 - corrupt data surfaces as many exception types
        raise BagError(_why(err)) from err
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001
            pass
    return run


def _why(err: Exception) -> str:
    text = (str(err).strip() or type(err).__name__).splitlines()[0]
    return text
