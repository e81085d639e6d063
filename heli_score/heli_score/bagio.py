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

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ['BagError', 'Series', 'RunData', 'TOPICS', 'read_run', 'decode_stamped']

JS = 'sensor_msgs/msg/JointState'
MV = 'heli_interfaces/msg/MotorVoltages'
CS = 'heli_interfaces/msg/ControllerState'
FS = 'heli_interfaces/msg/FaultState'

#: topic -> (role, expected type)
TOPICS = {
    '/heli/ground_truth': ('truth', JS),
    '/heli/measured_joint_states': ('measured', JS),
    '/heli/joint_states': ('encoder', JS),
    '/heli/controller_state': ('controller', CS),
    '/heli/voltage_cmd': ('voltage_cmd', MV),
    '/heli/motor_voltages': ('motor_voltages', MV),
    '/heli/fault_state': ('fault_state', FS),
}
_BATCH = 100_000
_JOINTS = ('pitch', 'yaw')
_CS_FIELDS = ('reference', 'reference_rate', 'reference_accel', 'measured', 'rate_estimate',
              'error', 'error_rate', 'sliding', 'command_raw', 'command')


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
    else:
        raise KeyError(msgtype)
    return fields, keys, extra


def _joint_order(names) -> list[int] | None:
    try:
        return [list(names).index(j) for j in _JOINTS]
    except ValueError:
        return None


def _fast(msgtype: str, raws: list[bytes]):
    """Decode same-length messages; returns (t, fields, law, leftover raws)."""
    if not raws:
        return None, {}, '', []
    length = len(raws[0])
    buf = np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), length)
    row0 = raws[0]
    if row0[1] != 1:   # not little-endian CDR
        return None, {}, '', raws
    try:
        fields, keys, extra = _layout(msgtype, row0)
    except (struct.error, UnicodeDecodeError, IndexError):
        return None, {}, '', raws
    ok = buf[:, 1] == 1
    for off, nb in keys:
        ok &= np.all(buf[:, 4 + off:4 + off + nb] == buf[0, 4 + off:4 + off + nb], axis=1)
    left = [raws[i] for i in np.flatnonzero(~ok)]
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
            vals = {k: list(getattr(m, k)) for k in _CS_FIELDS}
        for k, v in vals.items():
            rows.setdefault(k, []).append(v)
    return (np.array(ts, dtype=np.int64), {k: np.asarray(v, dtype=float).reshape(-1, 2)
                                           for k, v in rows.items()}, law)


def decode_stamped(msgtype: str, raws: list[bytes], store) -> Series:
    """Decode CDR messages of one type into a :class:`Series` (sorted by stamp)."""
    by_len: dict[int, list[bytes]] = {}
    for r in raws:
        by_len.setdefault(len(r), []).append(r)
    parts = []
    law = ''
    for group in by_len.values():
        t, f, lw, left = _fast(msgtype, group)
        law = law or lw
        if t is not None and len(t):
            parts.append((t, f))
        if left:
            t, f, lw = _slow(msgtype, left, store)
            law = law or lw
            if len(t):
                parts.append((t, f))
    return _concat(parts, law)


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


def _fault_rows(raws_ts: list[tuple[int, bytes]], store) -> list[dict]:
    """Faults in order of first appearance, with the stamp of the first FaultState listing each."""
    seen: dict[int, dict] = {}
    for bag_ts, raw in raws_ts:
        m = store.deserialize_cdr(raw, FS)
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


def read_run(path: str | Path) -> RunData:
    """Read the topics of :data:`TOPICS` from the bag folder ``path``.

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
        conns = [c for c in reader.connections if c.topic in TOPICS and c.msgtype == TOPICS[c.topic][1]]
        raws: dict[str, list] = {c.topic: [] for c in conns}
        parts: dict[str, list] = {c.topic: [] for c in conns}
        laws: dict[str, str] = {}
        for conn, bag_ts, raw in reader.messages(connections=conns):
            box = raws[conn.topic]
            box.append((bag_ts, raw) if conn.msgtype == FS else raw)
            run.counts[conn.topic] = run.counts.get(conn.topic, 0) + 1
            if len(box) >= _BATCH and conn.msgtype != FS:
                s = decode_stamped(conn.msgtype, box, store)
                parts[conn.topic].append((s.t, s.fields))
                laws[conn.topic] = laws.get(conn.topic) or s.law
                box.clear()
        for topic, box in raws.items():
            msgtype = TOPICS[topic][1]
            if msgtype == FS:
                run.faults = _fault_rows(box, store)
                continue
            if box:
                s = decode_stamped(msgtype, box, store)
                parts[topic].append((s.t, s.fields))
                laws[topic] = laws.get(topic) or s.law
            if parts[topic]:
                run.series[TOPICS[topic][0]] = _concat(parts[topic], laws.get(topic, ''))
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
