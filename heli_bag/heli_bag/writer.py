"""Writing rosbag2 folders (MCAP or sqlite3), flushed regularly; a context manager (pure).

:class:`BagWriter` writes a rosbag2 folder as Jazzy's ``ros2 bag record`` does: one storage file
(``<folder>/<folder>.mcap`` or ``.db3``) and ``metadata.yaml`` version 9, each topic's type
definition and RIHS01 hash embedded (from the typestore given,
:func:`heli_bag.typestore.heli_typestore`), so any rosbag2 reader decodes the bag without our
packages. What a long recording needs besides: :meth:`BagWriter.flush` makes everything written
so far durable against the death of the process (MCAP: the pending chunk and its message index
reach the file, :mod:`heli_bag.mcap_write`; sqlite3: the open transaction is committed). A bag
whose writer died anyway is repaired by :func:`heli_bag.reindex.reindex`.

The formats are written here (the MCAP records, the rosbag2 sqlite3 schema, metadata.yaml), not
through rosbags' writer, whose public API has no flush; rosbags is used for its public types
(``Qos``) and typestore only.

As a context manager, ``with BagWriter(path, storage, store) as w:`` closes the bag on leaving
the block, also when it is left by an exception: what was written is then a complete, readable
bag (and the exception goes on).
"""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Callable, Sequence

from rosbags.interfaces import Qos

from heli_bag.errors import BagWriteError
from heli_bag.mcap_write import McapFile
from heli_bag.metadata import VERSION, bag_info, dump_qos, dump_yaml, write_metadata

__all__ = ['STORAGES', 'BagWriter']

#: storage id -> file suffix
STORAGES = {'mcap': '.mcap', 'sqlite3': '.db3'}

#: rosbag2's sqlite3 schema (version 4, as Jazzy writes it)
SQLITE_SCHEMA = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(
  id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(
  id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
  serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
  type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(
  id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL,
  encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);
CREATE TABLE messages(
  id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
INSERT INTO schema(schema_version, ros_distro) VALUES (4, 'jazzy');
"""


class _Sqlite:
    """The ``.db3`` file: one transaction from flush to flush."""

    def __init__(self, path: Path) -> None:
        self.conn = sqlite3.connect(f'file:{path}?mode=rwc', uri=True)
        self.conn.executescript(SQLITE_SCHEMA)
        self.cur = self.conn.cursor()

    def add_type(self, msgtype: str, encoding: str, text: str, digest: str) -> None:
        self.cur.execute(
            'INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition,'
            ' type_description_hash) VALUES(?, ?, ?, ?)',
            (msgtype, encoding, text, digest),
        )

    def add_topic(self, cid: int, topic: str, msgtype: str, qos_text: str, digest: str) -> None:
        self.cur.execute(
            'INSERT INTO topics VALUES(?, ?, ?, ?, ?, ?)',
            (cid, topic, msgtype, 'cdr', qos_text, digest),
        )

    def write(self, cid: int, timestamp: int, data) -> None:
        self.cur.execute(
            'INSERT INTO messages (topic_id, timestamp, data) VALUES(?, ?, ?)',
            (cid, timestamp, data),
        )

    def flush(self) -> None:
        self.conn.commit()

    def close(self, metadata_text: str) -> None:
        self.cur.execute(
            'INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
            (VERSION, metadata_text),
        )
        self.conn.commit()
        self.conn.execute('PRAGMA optimize')
        self.conn.close()

    def abort(self) -> None:
        try:
            self.conn.rollback()
        finally:
            self.conn.close()


class _Mcap:
    def __init__(self, path: Path) -> None:
        self.file = McapFile(path)

    def add_type(self, msgtype: str, encoding: str, text: str, digest: str) -> None:
        self.file.add_schema(msgtype, encoding, text)

    def add_topic(self, cid: int, topic: str, msgtype: str, qos_text: str, digest: str) -> None:
        self.file.add_channel(cid, msgtype, topic, {'offered_qos_profiles': qos_text})

    def write(self, cid: int, timestamp: int, data) -> None:
        self.file.write(cid, timestamp, data)

    def flush(self) -> None:
        self.file.flush()

    def close(self, metadata_text: str) -> None:
        self.file.close(metadata_text)

    def abort(self) -> None:
        self.file.abort()


class BagWriter:
    """A rosbag2 folder being written, one connection per topic (see the module doc).

    Args:
        path: bag folder; must not exist yet.
        storage: ``'mcap'`` (default, as Jazzy's ``ros2 bag record``) or ``'sqlite3'``.
        typestore: typestore knowing every type recorded; the writer embeds each type's full
            definition and RIHS01 hash from it.

    Raises:
        ValueError: unknown storage.
        BagWriteError: the folder exists already (nothing is overwritten).
    """

    def __init__(self, path: str | Path, storage: str = 'mcap', typestore=None) -> None:
        if storage not in STORAGES:
            msg = f'storage must be one of {", ".join(STORAGES)}, got {storage!r}'
            raise ValueError(msg)
        self.path = Path(path)
        self.storage = storage
        self.typestore = typestore
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except FileExistsError:
            msg = f'{self.path}: exists already, not overwriting'
            raise BagWriteError(msg) from None
        self.file = self.path / f'{self.path.name}{STORAGES[storage]}'
        self._st = _Mcap(self.file) if storage == 'mcap' else _Sqlite(self.file)
        self._topics: list[dict] = []
        self._types: set[str] = set()
        self.connections: dict[str, int] = {}  # topic -> connection (channel / topic) id
        #: sqlite3: messages per topic and the time range (MCAP: its file's, see _stats)
        self.counts: dict[str, int] = {}
        self.t0, self.t1 = 2**63 - 1, 0
        self._writers: dict[str, Callable] = {}
        self.closed = False

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        self.close()
        return False

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> int:
        """Add the connection of ``topic`` (type ``pkg/msg/Name``) with its offered QoS
        profiles; returns its id.

        Raises:
            BagWriteError: the topic was added already, the bag is closed, or the typestore
                does not know ``msgtype``.
        """
        if self.closed:
            raise BagWriteError(f'{self.path}: bag closed, cannot add {topic}')
        if topic in self.connections:
            raise BagWriteError(f'{self.path}: topic {topic} added twice')
        try:
            text, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            digest = self.typestore.hash_rihs01(msgtype)
        except Exception as err:  # noqa: BLE001 - rosbags raises several kinds for unknown types
            msg = f'{self.path}: type {msgtype} of {topic} unknown to the typestore: {err}'
            raise BagWriteError(msg) from err
        if msgtype not in self._types:
            enc = 'ros2idl' if text.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
            self._st.add_type(msgtype, enc, text, digest)
            self._types.add(msgtype)
        cid = len(self._topics) + 1
        qos = list(qos)
        self._st.add_topic(cid, topic, msgtype, dump_yaml(dump_qos(qos)).strip(), digest)
        self._topics.append({'name': topic, 'type': msgtype, 'qos': qos, 'hash': digest})
        self.connections[topic] = cid
        self.counts[topic] = 0
        return cid

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR-serialised message of ``topic`` with bag timestamp ``timestamp_ns``.

        Raises:
            BagWriteError: unknown topic, or the bag is closed.
        """
        write = self._writers.get(topic)
        if write is None:
            write = self._writers[topic] = self.topic_writer(topic)
        write(int(timestamp_ns), data)

    def topic_writer(self, topic: str) -> Callable[[int, bytes | memoryview], None]:
        """``write(timestamp_ns, data)`` for ``topic`` (an int, ns): :meth:`write` with the
        topic looked up once (a recorder's per-message path).

        Raises:
            BagWriteError: unknown topic, or the bag is closed (from the function too).
        """
        cid = self.connections.get(topic)
        if cid is None or self.closed:
            why = 'bag closed' if self.closed else f'topic {topic} not added'
            raise BagWriteError(f'{self.path}: {why}')
        if isinstance(self._st, _Mcap):
            return self._st.file.channel_writer(cid)  # counts and times: McapFile.stats()
        st_write = self._st.write
        counts = self.counts

        def write(timestamp_ns: int, data: bytes | memoryview) -> None:
            if self.closed:
                raise BagWriteError(f'{self.path}: bag closed')
            st_write(cid, timestamp_ns, data)
            counts[topic] += 1
            if timestamp_ns < self.t0:
                self.t0 = timestamp_ns
            if timestamp_ns > self.t1:
                self.t1 = timestamp_ns

        return write

    def _stats(self) -> tuple[dict[str, int], int, int]:
        """Messages per topic, first and last bag timestamps, of what was written."""
        if isinstance(self._st, _Mcap):
            by_id, t0, t1 = self._st.file.stats()
            return {t: by_id[cid] for t, cid in self.connections.items()}, t0, t1
        return dict(self.counts), self.t0, self.t1

    def flush(self) -> None:
        """Make everything written so far survive a crash of this process (see module doc)."""
        if not self.closed:
            self._st.flush()

    def info(self) -> dict:
        """The ``rosbag2_bagfile_information`` of what has been written so far."""
        counts, t0, t1 = self._stats()
        return bag_info(self.storage, self.file.name, self._topics, counts, t0, t1)

    def close(self) -> dict[str, int]:
        """Close the storage and write ``metadata.yaml``; returns messages per topic.

        Idempotent. Should closing fail (disk full, ...), the storage file is closed as it is
        (:func:`heli_bag.reindex.reindex` repairs it) and the error goes on as a BagWriteError.
        """
        if not self.closed:
            self.closed = True
            info = self.info()
            try:
                self._st.close(dump_yaml(info).strip())
                write_metadata(self.path, info)
            except OSError as err:
                try:
                    self._st.abort()
                except Exception:  # noqa: BLE001 - closing what is left
                    pass
                msg = f'{self.path}: closing the bag failed: {err}'
                raise BagWriteError(msg) from err
        return self._stats()[0]
