"""The messages of one topic, decoded in batches into arrays allocated once (pure: NumPy only)."""

from __future__ import annotations

import numpy as np

from heli_common.contract import graph
from heli_score.columns import decode_each, decode_rows
from heli_score.run import Series

__all__ = ['BATCH', 'RAW_TYPES', 'TopicColumns', 'decode_stamped']

#: message types kept as raw bytes and decoded one by one (variable length, few or text)
RAW_TYPES = (graph.FAULT_STATE, graph.FDI_STATE)
BATCH = 100_000  # rows of one topic decoded at a time
_DIRECT = 2048  # rows of one length decoded as they come, without waiting for a batch


class TopicColumns:
    """The messages of one topic, decoded in batches into arrays allocated once.

    Raw rows wait grouped by byte length, each with its arrival index (its place among the
    topic's messages in bag order). Every ``BATCH`` rows they are decoded
    (:func:`~heli_score.columns.decode_rows`, the rest through the typestore) and written at
    their arrival index into arrays of ``capacity`` rows (the bag's message count; grown if it
    was too small), so that memory stays the returned arrays plus one batch. :meth:`series`
    drops rows that were not kept and sorts by stamp (stable, so equal stamps stay in bag
    order; skipped when the stamps already increase). Fields are those every decoded row has.
    FaultState and FdiState rows are only collected (:meth:`messages`).
    """

    def __init__(self, msgtype: str, store, capacity: int = 0) -> None:
        self.msgtype, self.store = msgtype, store
        self.raw = msgtype in RAW_TYPES
        self.capacity = max(0, int(capacity))
        self.rows: dict[int, list] = {}  # length -> [(arrival index or indices, bytes or rows)]
        self.pending = 0
        self.n = 0  # messages so far (the next arrival index)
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
        if self.pending >= BATCH and not self.raw:
            self.drain()

    def add_rows(self, buf: np.ndarray, idx: np.ndarray) -> None:
        """Rows ``buf`` (n, length) of the messages with arrival indices ``idx`` (increasing)."""
        if buf.shape[0] >= _DIRECT and not self.raw:  # enough rows: decoded at once, not copied
            self._decode(idx, buf)
            return
        self.rows.setdefault(buf.shape[1], []).append((idx, buf))
        self.pending += buf.shape[0]
        if self.pending >= BATCH and not self.raw:
            self.drain()

    def messages(self) -> list[bytes]:
        """The collected raw messages (FaultState, FdiState),
        by length, in bag order within one."""
        return [r for items in self.rows.values() for _, r in items]

    def drain(self) -> None:
        for length, items in self.rows.items():
            parts = [(i, x) for i, x in items if isinstance(x, np.ndarray)]
            raws = [(i, x) for i, x in items if not isinstance(x, np.ndarray)]
            if raws:
                parts.append(
                    (
                        np.array([i for i, _ in raws], dtype=np.int64),
                        np.frombuffer(b''.join(x for _, x in raws), dtype=np.uint8).reshape(
                            len(raws), length
                        ),
                    )
                )
            if len(parts) == 1:
                idx, buf = parts[0]
            else:
                idx = np.concatenate([i for i, _ in parts])
                buf = np.concatenate([x for _, x in parts])
            self._decode(idx, buf)
        self.rows.clear()
        self.pending = 0

    def _decode(self, idx: np.ndarray, buf: np.ndarray) -> None:
        done, t, f, law = decode_rows(self.msgtype, buf)
        if t is not None and len(t):
            self._put(idx[done] if not done.all() else idx, t, f, law)
        if not done.all():
            left = np.flatnonzero(~done)
            kept, t, f, law, law_row = decode_each(
                self.msgtype, [buf[i].tobytes() for i in left], self.store
            )
            if kept.size:
                at = idx[left]
                self._put(at[kept], t, f, law, int(at[law_row]) if law_row is not None else None)

    def _put(
        self, idx: np.ndarray, t: np.ndarray, fields: dict, law: str, law_at: int | None = None
    ) -> None:
        need = int(idx.max()) + 1
        if self.t is None:
            cap = max(self.capacity, self.n, need)
            self.t = np.empty(cap, dtype=np.int64)
            self.kept = np.zeros(cap, dtype=bool)
            self.fields = {
                k: np.empty((cap,) + v.shape[1:], dtype=np.float64) for k, v in fields.items()
            }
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
        if sel is not None:  # one array at a time, so that only one copy is alive beyond them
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
    acc = TopicColumns(msgtype, store, len(raws))
    for r in raws:
        acc.add_raw(r)
    return acc.series()
