"""Read the wanted messages of a rosbag2 sqlite3 file, a batch of rows at a time (pure).

The file is opened read-only with Python's ``sqlite3`` (the rosbag2 schema: ``topics`` and
``messages`` tables); messages go to the row sinks of :mod:`heli_bag.read_mcap`, a topic's in
the order they were written.
"""

from __future__ import annotations

import itertools
import sqlite3
from pathlib import Path

import numpy as np

from heli_bag.errors import BagCorruptError

__all__ = ['BATCH', 'sqlite_topics', 'read_sqlite']

#: rows fetched at a time (heli_score decodes as many at once)
BATCH = 100_000


def _connect(path: Path) -> sqlite3.Connection:
    return sqlite3.connect(f'file:{path}?mode=ro', uri=True)


def sqlite_topics(path: str | Path) -> dict[int, tuple[str, str]]:
    """``{topic id: (topic, type)}`` of the ``.db3`` file ``path``.

    Raises:
        BagCorruptError: not a readable rosbag2 sqlite3 file.
    """
    path = Path(path)
    try:
        conn = _connect(path)
        try:
            rows = conn.execute('SELECT id, name, type FROM topics ORDER BY id').fetchall()
        finally:
            conn.close()
    except sqlite3.Error as err:
        raise BagCorruptError(f'{path}: not a readable rosbag2 sqlite3 file: {err}') from err
    return {int(i): (name, typ) for i, name, typ in rows}


def read_sqlite(path: str | Path, topics: dict[int, str], sinks: dict, counts: dict) -> None:
    """Hand the messages of ``topics`` (topic id -> topic) of the ``.db3`` file ``path`` to
    ``sinks`` (topic -> row sink). ``counts``: topic -> messages, updated.

    Raises:
        BagCorruptError: the file cannot be read.
    """
    path = Path(path)
    try:
        conn = _connect(path)
        try:
            for tid, topic in topics.items():
                _read_topic(conn, tid, sinks[topic], counts, topic)
        finally:
            conn.close()
    except sqlite3.Error as err:
        raise BagCorruptError(f'{path}: not a readable rosbag2 sqlite3 file: {err}') from err


def _read_topic(conn, tid: int, acc, counts: dict, topic: str) -> None:
    cur = conn.execute('SELECT data FROM messages WHERE topic_id = ?', (tid,))
    while True:
        batch = [bytes(r[0]) for r in itertools.islice(cur, BATCH)]
        if not batch:
            break
        counts[topic] = counts.get(topic, 0) + len(batch)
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
