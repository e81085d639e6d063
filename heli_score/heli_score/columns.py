"""Decode many serialized messages of one type into NumPy columns (pure: NumPy only).

JointState, MotorVoltages and ControllerState messages of one byte length are stacked into a
``(n, length)`` uint8 array; the field offsets are parsed once from the first row
(:mod:`heli_common.wire.cdr` layouts), every row is checked to have the same layout (string
lengths, array counts, joint names) and the float64 fields are read as column views. Rows that
differ (and big-endian CDR) are decoded one at a time through a rosbags typestore.
"""

from __future__ import annotations

import numpy as np

from heli_common.contract import graph
from heli_common.contract.errors import MalformedMessage
from heli_common.wire import cdr

__all__ = ['decode_rows', 'decode_each', 'joint_order']

_LAYOUTS = {
    graph.JOINT_STATE: cdr.joint_state_layout,
    graph.MOTOR_VOLTAGES: cdr.motor_voltages_layout,
    graph.CONTROLLER_STATE: cdr.controller_state_layout,
}


def joint_order(names) -> list[int] | None:
    """Indices of pitch and yaw in ``names``, or None if one is missing."""
    try:
        return [list(names).index(j) for j in graph.JOINT_NAMES]
    except ValueError:
        return None


def _same_bytes(buf: np.ndarray, at: int, nbytes: int) -> np.ndarray:
    """(n,) bool: bytes ``at:at + nbytes`` of each row equal those of row 0 (as integers)."""
    ok = np.ones(buf.shape[0], dtype=bool)
    while nbytes:
        width = 8 if nbytes >= 8 else 4 if nbytes >= 4 else 2 if nbytes >= 2 else 1
        col = buf[:, at : at + width].view(f'<u{width}')[:, 0]
        ok &= col == col[0]
        at += width
        nbytes -= width
    return ok


def decode_rows(msgtype: str, buf: np.ndarray):
    """Decode rows of equal length (``buf``: (n, length) uint8, CDR with encapsulation header).

    Returns ``(done, t, fields, law)``: ``done`` (n,) bool marks the rows handled here (the others
    go through :func:`decode_each`); ``t`` (int64 stamps) and ``fields`` (float64 views of
    ``buf``) are those of the ``done`` rows, or ``t`` is None when they are dropped (joint names
    other than pitch/yaw). ``law`` is that of row 0 (the layout row).
    """
    done = np.zeros(buf.shape[0], dtype=bool)
    if not buf.shape[0]:
        return done, None, {}, ''
    row0 = buf[0].tobytes()
    if row0[1] != 1:  # not little-endian CDR
        return done, None, {}, ''
    try:
        layout = _LAYOUTS[msgtype](row0)
    except MalformedMessage:
        return done, None, {}, ''
    done = buf[:, 1] == 1
    for off, nbytes in layout.keys:
        done &= _same_bytes(buf, 4 + off, nbytes)
    if not done.all():
        buf = buf[done]

    def f64(off: int, count: int) -> np.ndarray:  # (n, count) view, rows ``length`` bytes apart
        return buf[:, 4 + off : 4 + off + 8 * count].view('<f8')

    sec = buf[:, 4:8].view('<i4')[:, 0].astype(np.int64)
    nsec = buf[:, 8:12].view('<u4')[:, 0].astype(np.int64)
    t = sec * 1_000_000_000 + nsec
    out: dict[str, np.ndarray] = {}
    fields = layout.fields
    if msgtype == graph.MOTOR_VOLTAGES:
        (op, _), (oy, _) = fields['pitch'], fields['yaw']
        out['voltage'] = f64(op, 2) if oy == op + 8 else np.hstack([f64(op, 1), f64(oy, 1)])
    elif msgtype == graph.JOINT_STATE:
        order = joint_order(layout.names)
        if order is None:
            return done, None, {}, ''
        for name, (off, c) in fields.items():
            if c == len(layout.names):
                out[name] = f64(off, c) if order == [0, 1] and c == 2 else f64(off, c)[:, order]
        if 'position' not in out:
            return done, None, {}, ''
    else:
        for name, (off, c) in fields.items():
            out[name] = f64(off, c)
    return done, t, out, layout.law


def decode_each(msgtype: str, raws: list[bytes], store):
    """Typestore path for rows :func:`decode_rows` refused (one message at a time).

    Returns ``(kept, t, fields, law, law_row)``: ``kept`` the indices of ``raws`` decoded (rows
    with other joint names are dropped), their stamps and (n, 2) fields (a field is kept only if
    every message has it with two values), the first non-empty law and its index in ``raws``.
    """
    kept, ts, rows, law, law_row = [], [], [], '', None
    for i, raw in enumerate(raws):
        m = store.deserialize_cdr(raw, msgtype)
        if msgtype == graph.MOTOR_VOLTAGES:
            vals = {'voltage': [m.pitch, m.yaw]}
        elif msgtype == graph.JOINT_STATE:
            order = joint_order(m.name)
            if order is None:
                continue
            vals = {
                k: [getattr(m, k)[i] for i in order]
                for k in ('position', 'velocity', 'effort')
                if len(getattr(m, k)) == len(m.name)
            }
        else:
            if not law and m.law:
                law, law_row = m.law, i
            vals = {k: list(getattr(m, k)) for k in graph.CONTROLLER_STATE_PAIRS if hasattr(m, k)}
        kept.append(i)
        ts.append(int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec))
        rows.append(vals)
    names = set.intersection(*(set(v) for v in rows)) if rows else set()
    fields = {
        k: np.asarray([v[k] for v in rows], dtype=float)
        for k in sorted(names)
        if all(len(v[k]) == 2 for v in rows)
    }
    return np.array(kept, dtype=np.int64), np.array(ts, dtype=np.int64), fields, law, law_row
