"""Read the wanted messages of a rosbag2 sqlite3 file, a batch of rows at a time."""

from __future__ import annotations

import itertools

import numpy as np

from heli_score.accumulate import BATCH

__all__ = ['read_sqlite']


def read_sqlite(storage, conns, accs: dict, counts: dict) -> None:
    """Hand the messages of ``conns`` in ``storage`` (a rosbags Sqlite3Reader) to ``accs``.

    ``accs``: topic -> :class:`~heli_score.accumulate.TopicColumns`; ``counts``: topic ->
    messages, updated.
    """
    for conn in conns:
        acc = accs[conn.topic]
        cur = storage.dbconn.execute('SELECT data FROM messages WHERE topic_id = ?', (conn.id,))
        while True:
            batch = [bytes(r[0]) for r in itertools.islice(cur, BATCH)]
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
                acc.add_rows(
                    np.frombuffer(b''.join(rows), dtype=np.uint8).reshape(len(rows), int(length)),
                    sel,
                )
