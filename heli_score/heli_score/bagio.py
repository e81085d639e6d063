"""Read a heli-ftc bag (rosbag2, MCAP or sqlite3) into NumPy arrays.

Pure module (no rclpy, no heli_interfaces import): messages are decoded from their CDR bytes.
JointState, MotorVoltages and ControllerState take a fast path: messages of one byte length are
stacked into a ``(n, length)`` uint8 array, the field offsets are parsed once from the first
row, every row is checked to have the same layout (string lengths, array counts, joint names)
and the float64 fields are read as column views. Rows that differ (and big-endian CDR) go
through the rosbags typestore. Types are decoded from the bag's embedded definitions, with
heli_interfaces' own ``.msg`` text and ROS 2 Jazzy's standard types as the fallback, so bags
written by a real ``ros2 bag record`` read the same way.

Indexed MCAP is read without rosbags' per-message loop: runs of uncompressed chunks are read
16 MiB at a time into one buffer and the records of a topic are gathered from it by their
message-index offsets with one NumPy gather per byte length. Decoded values are written into
arrays allocated once for the topic's message count, at each message's place in bag order, so
reading an hour (4.3 M wanted messages) takes the returned arrays plus about 40 MB, whatever
the bag's length (``benchmarks/bench_score_hour.py``).

Arrays are ``[pitch, yaw]`` on the last axis; stamps are integer nanoseconds (header stamps),
sorted (messages with equal stamps stay in bag order).
"""
from __future__ import annotations

import itertools
import struct
from dataclasses import dataclass, field
from pathlib import Path
from zlib import crc32

import numpy as np
from numpy.lib.stride_tricks import as_strided
from rosbags.interfaces import MessageDefinitionFormat, Nodetype
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.storage_mcap import McapReader, decompress
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ['BagError', 'Series', 'RunData', 'TOPICS', 'read_run', 'decode_stamped']

JS = 'sensor_msgs/msg/JointState'
MV = 'heli_interfaces/msg/MotorVoltages'
CS = 'heli_interfaces/msg/ControllerState'
FS = 'heli_interfaces/msg/FaultState'
FDI = 'heli_interfaces/msg/FdiState'
#: message types kept as raw bytes and decoded one by one (variable length, few or text)
_RAW_TYPES = (FS, FDI)

#: topic -> (role, expected type)
TOPICS = {
    '/heli/ground_truth': ('truth', JS),
    '/heli/measured_joint_states': ('measured', JS),
    '/heli/joint_states': ('encoder', JS),
    '/heli/controller_state': ('controller', CS),
    '/heli/voltage_cmd': ('voltage_cmd', MV),
    '/heli/motor_voltages': ('motor_voltages', MV),
    '/heli/fault_state': ('fault_state', FS),
    '/heli/fdi_state': ('fdi_state', FDI),   # controller fdi.mode monitor/active, heli_fdi_node
}
_BATCH = 100_000         # rows of one topic decoded at a time
_BLOCK = 16 << 20        # bytes of consecutive uncompressed MCAP chunks read at once
_DIRECT = 2048           # rows of one length decoded as they come, without waiting for a batch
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
    fdi: list = field(default_factory=list)   # /heli/fdi_state FdiState messages, by stamp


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


def _rows(src: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """``(n, length)`` uint8 copy of ``src[s:s + length]`` for each s of ``starts`` (one gather)."""
    if not starts.size:
        return np.zeros((0, length), dtype=np.uint8)
    items = np.ndarray((src.size - length + 1,), dtype=np.dtype((np.void, length)), buffer=src,
                       strides=(1,))
    return items[starts].view(np.uint8).reshape(-1, length)


def _u64_at(src: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Little-endian uint64 at each byte offset ``pos`` of ``src``."""
    return np.ndarray((src.size - 7,), dtype='<u8', buffer=src, strides=(1,))[pos]


def _same(buf: np.ndarray, a: int, nb: int) -> np.ndarray:
    """(n,) bool: bytes ``a:a + nb`` of each row equal those of row 0 (compared as integers)."""
    ok = np.ones(buf.shape[0], dtype=bool)
    while nb:
        w = 8 if nb >= 8 else 4 if nb >= 4 else 2 if nb >= 2 else 1
        col = buf[:, a:a + w].view(f'<u{w}')[:, 0]
        ok &= col == col[0]
        a += w
        nb -= w
    return ok


def _fast(msgtype: str, buf: np.ndarray):
    """Decode rows of equal length (``buf``: (n, length) uint8, CDR with encapsulation header).

    Returns ``(done, t, fields, law)``: ``done`` (n,) bool marks the rows handled here (the others
    go through the typestore); ``t`` (int64 stamps) and ``fields`` (float64 views of ``buf``) are
    those of the ``done`` rows, or ``t`` is None when they are dropped (joint names other than
    pitch/yaw). ``law`` is that of row 0 (the layout row).
    """
    done = np.zeros(buf.shape[0], dtype=bool)
    if not buf.shape[0]:
        return done, None, {}, ''
    row0 = buf[0].tobytes()
    if row0[1] != 1:   # not little-endian CDR
        return done, None, {}, ''
    try:
        fields, keys, extra = _layout(msgtype, row0)
    except (struct.error, UnicodeDecodeError, IndexError):
        return done, None, {}, ''
    done = buf[:, 1] == 1
    for off, nb in keys:
        done &= _same(buf, 4 + off, nb)
    if not done.all():
        buf = buf[done]

    def f64(off: int, count: int) -> np.ndarray:   # (n, count) view, rows ``length`` bytes apart
        return buf[:, 4 + off:4 + off + 8 * count].view('<f8')

    sec = buf[:, 4:8].view('<i4')[:, 0].astype(np.int64)
    nsec = buf[:, 8:12].view('<u4')[:, 0].astype(np.int64)
    t = sec * 1_000_000_000 + nsec
    out: dict[str, np.ndarray] = {}
    law = ''
    if msgtype == MV:
        (op, _), (oy, _) = fields['pitch'], fields['yaw']
        out['voltage'] = f64(op, 2) if oy == op + 8 else np.hstack([f64(op, 1), f64(oy, 1)])
    elif msgtype == JS:
        order = _joint_order(extra)
        if order is None:
            return done, None, {}, ''
        for name, (off, c) in fields.items():
            if c == len(extra):
                out[name] = f64(off, c) if order == [0, 1] and c == 2 else f64(off, c)[:, order]
        if 'position' not in out:
            return done, None, {}, ''
    else:
        law = extra
        for name, (off, c) in fields.items():
            out[name] = f64(off, c)
    return done, t, out, law


def _slow(msgtype: str, raws: list[bytes], store):
    """Typestore path for rows the fast path refused (one message at a time).

    Returns ``(kept, t, fields, law, law_row)``: ``kept`` the indices of ``raws`` decoded (rows
    with other joint names are dropped), their stamps and (n, 2) fields (a field is kept only if
    every message has it with two values), the first non-empty law and its index in ``raws``.
    """
    kept, ts, rows, law, law_row = [], [], [], '', None
    for i, raw in enumerate(raws):
        m = store.deserialize_cdr(raw, msgtype)
        if msgtype == MV:
            vals = {'voltage': [m.pitch, m.yaw]}
        elif msgtype == JS:
            order = _joint_order(m.name)
            if order is None:
                continue
            vals = {k: [getattr(m, k)[i] for i in order] for k in ('position', 'velocity', 'effort')
                    if len(getattr(m, k)) == len(m.name)}
        else:
            if not law and m.law:
                law, law_row = m.law, i
            vals = {k: list(getattr(m, k)) for k in _CS_FIELDS if hasattr(m, k)}
        kept.append(i)
        ts.append(int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec))
        rows.append(vals)
    names = set.intersection(*(set(v) for v in rows)) if rows else set()
    fields = {k: np.asarray([v[k] for v in rows], dtype=float) for k in sorted(names)
              if all(len(v[k]) == 2 for v in rows)}
    return np.array(kept, dtype=np.int64), np.array(ts, dtype=np.int64), fields, law, law_row


class _Accum:
    """The messages of one topic, decoded in batches into arrays allocated once.

    Raw rows wait grouped by byte length, each with its arrival index (its place among the
    topic's messages in bag order). Every ``_BATCH`` rows they are decoded (:func:`_fast`, the
    rest through the typestore) and written at their arrival index into arrays of ``capacity``
    rows (the bag's message count; grown if it was too small), so that memory stays the returned
    arrays plus one batch. :meth:`series` drops rows that were not kept and sorts by stamp
    (stable, so equal stamps stay in bag order; skipped when the stamps already increase).
    Fields are those every decoded row has. FaultState and FdiState rows are only collected
    (:meth:`messages`).
    """

    def __init__(self, msgtype: str, store, capacity: int = 0) -> None:
        self.msgtype, self.store = msgtype, store
        self.raw = msgtype in _RAW_TYPES
        self.capacity = max(0, int(capacity))
        self.rows: dict[int, list] = {}   # length -> [(arrival index or indices, bytes or rows)]
        self.pending = 0
        self.n = 0                        # messages so far (the next arrival index)
        self.t: np.ndarray | None = None
        self.kept: np.ndarray | None = None
        self.fields: dict[str, np.ndarray] = {}
        self.law, self._law_at = '', None

    def next_index(self, n: int) -> np.ndarray:
        """Arrival indices for the next ``n`` messages (to pass to :meth:`add_rows`)."""
        idx = np.arange(self.n, self.n + n, dtype=np.int64)
        self.n += n
        return idx

    def add_raw(self, raw: bytes) -> None:
        self.rows.setdefault(len(raw), []).append((self.n, raw))
        self.n += 1
        self.pending += 1
        if self.pending >= _BATCH and not self.raw:
            self.drain()

    def add_rows(self, buf: np.ndarray, idx: np.ndarray) -> None:
        """Rows ``buf`` (n, length) of the messages with arrival indices ``idx`` (increasing)."""
        if buf.shape[0] >= _DIRECT and not self.raw:   # enough rows: decoded at once, not copied
            self._decode(idx, buf)
            return
        self.rows.setdefault(buf.shape[1], []).append((idx, buf))
        self.pending += buf.shape[0]
        if self.pending >= _BATCH and not self.raw:
            self.drain()

    def messages(self) -> list[bytes]:
        """The collected raw messages (FaultState, FdiState), by length, in bag order within one."""
        return [r for items in self.rows.values() for _, r in items]

    def drain(self) -> None:
        for length, items in self.rows.items():
            parts = [(i, x) for i, x in items if isinstance(x, np.ndarray)]
            raws = [(i, x) for i, x in items if not isinstance(x, np.ndarray)]
            if raws:
                parts.append((np.array([i for i, _ in raws], dtype=np.int64),
                              np.frombuffer(b''.join(x for _, x in raws), dtype=np.uint8)
                              .reshape(len(raws), length)))
            if len(parts) == 1:
                idx, buf = parts[0]
            else:
                idx = np.concatenate([i for i, _ in parts])
                buf = np.concatenate([x for _, x in parts])
            self._decode(idx, buf)
        self.rows.clear()
        self.pending = 0

    def _decode(self, idx: np.ndarray, buf: np.ndarray) -> None:
        done, t, f, law = _fast(self.msgtype, buf)
        if t is not None and len(t):
            self._put(idx[done] if not done.all() else idx, t, f, law)
        if not done.all():
            left = np.flatnonzero(~done)
            kept, t, f, law, law_row = _slow(self.msgtype, [buf[i].tobytes() for i in left],
                                             self.store)
            if kept.size:
                at = idx[left]
                self._put(at[kept], t, f, law, int(at[law_row]) if law_row is not None else None)

    def _put(self, idx: np.ndarray, t: np.ndarray, fields: dict, law: str,
             law_at: int | None = None) -> None:
        need = int(idx.max()) + 1
        if self.t is None:
            cap = max(self.capacity, self.n, need)
            self.t = np.empty(cap, dtype=np.int64)
            self.kept = np.zeros(cap, dtype=bool)
            self.fields = {k: np.empty((cap,) + v.shape[1:], dtype=np.float64)
                           for k, v in fields.items()}
        elif need > self.t.shape[0]:
            self._grow(max(need, self.n, self.t.shape[0] * 3 // 2))
        lo = int(idx[0])
        run = int(idx[-1]) - lo + 1 == idx.size and bool(np.all(idx[1:] > idx[:-1]))
        at = slice(lo, lo + idx.size) if run else idx
        self.t[at] = t
        self.kept[at] = True
        for k in list(self.fields):
            dst, src = self.fields[k], fields.get(k)
            if src is None or src.shape[1:] != dst.shape[1:]:
                del self.fields[k]
            elif dst.ndim == 2 and src.dtype == dst.dtype and src.strides[-1] == 8:
                # rows as one opaque item each: a plain strided copy, several times faster than
                # numpy's per-row inner loop over two floats (same bytes)
                item = np.dtype((np.void, 8 * dst.shape[1]))
                dst.view(item)[at, 0] = src.view(item)[:, 0]
            else:
                dst[at] = src
        law_at = lo if law_at is None else law_at
        if law and (self._law_at is None or law_at < self._law_at):
            self.law, self._law_at = law, law_at

    def _grow(self, cap: int) -> None:
        old = self.t.shape[0]

        def grown(a: np.ndarray) -> np.ndarray:
            b = np.zeros((cap,) + a.shape[1:], a.dtype)
            b[:old] = a
            return b
        self.t = grown(self.t)
        self.kept = grown(self.kept)
        self.fields = {k: grown(v) for k, v in self.fields.items()}

    def series(self) -> Series:
        self.drain()
        if self.t is None:
            return Series(np.zeros(0, dtype=np.int64), {}, self.law)
        n = self.n
        t, kept, fields = self.t, self.kept[:n], self.fields
        self.t, self.kept, self.fields = None, None, {}
        if not kept.all():
            sel = np.flatnonzero(kept)
        elif t.shape[0] != n:
            sel = slice(0, n)
        else:
            sel = None
        if sel is not None:   # one array at a time, so that only one copy is alive beyond them
            t = t[sel].copy() if isinstance(sel, slice) else t[sel]
            for k in list(fields):
                fields[k] = fields[k][sel].copy() if isinstance(sel, slice) else fields[k][sel]
        if t.size > 1 and bool(np.any(t[1:] < t[:-1])):
            order = np.argsort(t, kind='stable')
            t = t[order]
            for k in list(fields):
                fields[k] = fields[k][order]
        return Series(t, {k: fields[k] for k in sorted(fields)}, self.law)


def decode_stamped(msgtype: str, raws: list[bytes], store) -> Series:
    """Decode CDR messages of one type into a :class:`Series` (sorted by stamp)."""
    acc = _Accum(msgtype, store, len(raws))
    for r in raws:
        acc.add_raw(r)
    return acc.series()


# ----------------------------------------------------------------------------- reading

def _type_refs(fielddef) -> list[str]:
    """Names of the message types used by the fields of a rosbags ``(consts, fields)`` definition."""
    out = []
    for _, desc in fielddef[1]:
        while desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            desc = desc[1][0]
        if desc[0] == Nodetype.NAME:
            out.append(desc[1])
    return out


def _fallback_store():
    try:
        from heli_record.types import heli_typestore
        return heli_typestore()
    except Exception:  # noqa: BLE001 - heli_interfaces .msg not found: standard types only
        return get_typestore(Stores.ROS2_JAZZY)


def _typestore(connections, needed):
    """A typestore of the types ``needed`` and of those they use, nothing else.

    Definitions embedded in the bag (of ``connections``) come first; what they lack comes from
    heli_interfaces' own ``.msg`` text and ROS 2 Jazzy's standard types (built only then).
    """
    typs: dict = {}
    for c in connections:
        if c.msgdef.format == MessageDefinitionFormat.MSG and c.msgdef.data:
            try:
                typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            except Exception:  # noqa: BLE001 - fall back to our own definitions below
                pass
    fallback = None
    out: dict = {}
    todo = list(needed)
    while todo:
        name = todo.pop()
        if name in out:
            continue
        fdef = typs.get(name)
        if fdef is None:
            fallback = fallback or _fallback_store()
            fdef = fallback.fielddefs.get(name)
            if fdef is None:
                continue
        out[name] = fdef
        todo.extend(_type_refs(fdef))
    store = get_typestore(Stores.EMPTY)
    store.register(out)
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


def _fdi_rows(raws: list[bytes], store) -> list:
    """The decoded ``/heli/fdi_state`` messages (FdiState) in stamp order (stable)."""
    msgs = [store.deserialize_cdr(raw, FDI) for raw in raws]
    msgs.sort(key=lambda m: m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
    return msgs


def _chunk_end(ch) -> int:
    return ch.chunk_start_offset + ch.chunk_length + ch.message_index_length


def _mcap_fast(storage, conns, accs: dict, counts: dict) -> None:
    """Read wanted messages of an indexed MCAP file, many chunks at a time, vectorised.

    Consecutive uncompressed chunks are read together, about ``_BLOCK`` bytes at a time into one
    reused buffer (a compressed chunk alone, then decompressed). The message index of each chunk
    gives the offsets of a channel's records; the records of one topic in the block are gathered
    by length into (n, length) arrays at once and handed to the topic's :class:`_Accum`.
    """
    topic_of = {c.id: c.topic for c in conns}
    chunks = [ch for ch in sorted(storage.chunks, key=lambda c: c.chunk_start_offset)
              if any(cid in topic_of for cid in ch.message_index_offsets)]
    bio = storage.bio
    buf = bytearray()
    i = 0
    while i < len(chunks):
        j = i + 1
        begin = chunks[i].chunk_start_offset
        if not chunks[i].compression:
            while (j < len(chunks) and not chunks[j].compression
                   and _chunk_end(chunks[j]) - begin <= _BLOCK):
                j += 1
        size = _chunk_end(chunks[j - 1]) - begin
        if len(buf) < size:
            buf = bytearray(size)
        block = memoryview(buf)[:size]
        bio.seek(begin)
        if bio.readinto(block) != size:
            raise BagError('MCAP file ends inside a chunk')
        _mcap_block(block, begin, chunks[i:j], topic_of, accs, counts)
        i = j


def _mcap_block(block: memoryview, base: int, chunks, topic_of: dict, accs: dict,
                counts: dict) -> None:
    """The wanted messages of ``chunks``, read as ``block`` (file bytes from offset ``base``).

    Nothing returned refers to ``block`` (the caller reuses it).
    """
    src = np.frombuffer(block, dtype=np.uint8)
    found: dict[str, tuple] = {}   # topic -> index offsets, records start and size, counts
    for ch in chunks:
        head = ch.chunk_start_offset - base
        crc = struct.unpack_from('<I', block, head + 9 + 24)[0]
        rec = head + 9 + 40 + len(ch.compression)
        size = ch.uncompressed_size
        if ch.compression:   # alone in its block
            data = decompress(bytes(block[rec:rec + ch.compressed_size]), ch.compression, size,
                              crc)
            src, rec = np.frombuffer(data, dtype=np.uint8), 0
        elif ch.compressed_size != size:
            raise BagError(f'Chunk size mismatch: expected {size} bytes, got {ch.compressed_size}.')
        elif rec + size > head + ch.chunk_length:
            raise BagError('MCAP chunk records exceed the chunk')
        elif crc and crc32(block[rec:rec + size]) != crc:
            raise BagError('Chunk checksum mismatch.')
        idx_lo = head + ch.chunk_length
        idx_hi = idx_lo + ch.message_index_length
        for cid, off in ch.message_index_offsets.items():
            topic = topic_of.get(cid)
            if topic is None:
                continue
            o = off - base
            if not idx_lo <= o <= idx_hi - 15 or block[o] != 0x07:
                raise BagError(f'bad MCAP message index at offset {off}')
            n_bytes = struct.unpack_from('<I', block, o + 11)[0]
            if o + 15 + n_bytes > idx_hi:
                raise BagError(f'bad MCAP message index at offset {off}')
            offs = np.frombuffer(block, dtype='<u8', count=n_bytes // 8, offset=o + 15)[1::2]
            if not offs.size:
                continue
            if accs[topic].raw:   # few messages: one chunk at a time, as they come
                _raw_records(src, offs, rec, size, accs[topic], counts, topic)
                continue
            got = found.setdefault(topic, ([], [], [], []))
            got[0].append(offs)
            got[1].append(rec)
            got[2].append(size)
            got[3].append(offs.size)
    for topic, (offs, recs, sizes, cnt) in found.items():
        if len(offs) > 1:
            offs = np.concatenate(offs)
            recs, sizes = np.repeat(recs, cnt), np.repeat(sizes, cnt)
        else:
            offs, recs, sizes = offs[0], recs[0], sizes[0]
        start, dlen = _records(src, offs, recs, sizes)
        acc = accs[topic]
        counts[topic] = counts.get(topic, 0) + int(start.size)
        idx = acc.next_index(start.size)
        lo, hi = int(dlen.min()), int(dlen.max())
        if lo == hi:
            acc.add_rows(_rows(src, start, lo), idx)
            continue
        for length in np.unique(dlen):
            sel = dlen == length
            acc.add_rows(_rows(src, start[sel], int(length)), idx[sel])


def _records(src: np.ndarray, offs: np.ndarray, rec, size):
    """``(start, length)`` in ``src`` of the data of MCAP message records.

    ``offs``: their offsets (message index, uint64) in chunks whose records begin at ``rec`` of
    ``src`` and are ``size`` bytes long (numbers, or arrays with one value per record).
    """
    offs = offs.astype(np.int64)
    if np.any(offs < 0) or np.any(offs + 31 > size):
        raise BagError('MCAP message index points past its chunk')
    pos = offs + rec
    dlen = _u64_at(src, pos + 1).astype(np.int64) - 22
    start = pos + 31
    if np.any(dlen < 0) or np.any(start + dlen > rec + size):
        raise BagError('MCAP message record exceeds its chunk')
    return start, dlen


def _raw_records(src: np.ndarray, offs: np.ndarray, rec: int, size: int, acc, counts: dict,
                 topic: str) -> None:
    """The records of one chunk of a FaultState/FdiState topic, as bytes, by length."""
    start, dlen = _records(src, offs, rec, size)
    counts[topic] = counts.get(topic, 0) + int(start.size)
    for length in np.unique(dlen):
        for s0 in start[dlen == length]:
            acc.add_raw(src[s0:s0 + length].tobytes())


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
            if acc.raw:
                for raw in batch:
                    acc.add_raw(raw)
                continue
            idx = acc.next_index(len(batch))
            lens = np.fromiter(map(len, batch), dtype=np.int64, count=len(batch))
            for length in np.unique(lens):
                if lens[0] == lens[-1] == length and np.all(lens == length):
                    sel, rows = idx, batch
                else:
                    pick = np.flatnonzero(lens == length)
                    sel, rows = idx[pick], [batch[i] for i in pick]
                acc.add_rows(np.frombuffer(b''.join(rows), dtype=np.uint8)
                             .reshape(len(rows), int(length)), sel)


def read_run(path: str | Path) -> RunData:
    """Read the topics of :data:`TOPICS` from the bag folder ``path``.

    Indexed MCAP files and sqlite3 files are read directly (see :func:`_mcap_fast`); anything
    else (unindexed MCAP, per-message compression) through rosbags' generic reader. Memory: the
    returned arrays (allocated once, for the message counts of ``metadata.yaml``) plus a batch.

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
        mine = [c for c in reader.connections
                if c.topic in TOPICS and c.msgtype == TOPICS[c.topic][1]]
        wanted = {c.topic for c in mine}
        store = _typestore(mine, sorted({c.msgtype for c in mine}))
        # arrays are sized from the recorded counts, at most one message per 31 bytes of storage
        limit = sum(f.stat().st_size for f in path.iterdir() if f.is_file()) // 31 + 1
        hint = {t: min(limit, sum(c.msgcount for c in reader.connections if c.topic == t))
                for t in wanted}
        accs = {t: _Accum(TOPICS[t][1], store, hint[t]) for t in wanted}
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
                faults = _fault_rows(acc.messages(), store)
                continue
            if acc.msgtype == FDI:
                run.fdi = _fdi_rows(acc.messages(), store)
                continue
            s = acc.series()
            accs[topic] = None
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
