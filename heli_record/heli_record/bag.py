"""Writing rosbag2 folders with rosbags and flushing them regularly (pure: no rclpy).

:class:`BagSink` wraps ``rosbags.rosbag2.Writer`` (format version 9, the one Jazzy writes)
with what a long recording needs: :meth:`BagSink.flush` makes everything written so far durable
against the death of the process. For MCAP it closes the pending chunk (the message records
plus their message-index records reach the file) and flushes the file; for sqlite3 it commits
the open transaction (rosbags' sqlite3 writer otherwise commits only at close, so a killed
writer would lose everything). A bag whose writer died anyway is repaired by
:func:`heli_record.reindex.reindex`.

The MCAP writer internals used (``McapWriter.close_chunk``, ``.chunk``, ``.bio``) are those of
rosbags 0.11 (pinned in requirements.txt).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter

__all__ = ['STORAGES', 'BagSink']

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


class BagSink:
    """A rosbag2 folder being written, one connection per topic.

    Args:
        path: bag folder; must not exist yet (rosbags refuses to overwrite).
        storage: ``'mcap'`` (default, as Jazzy's ``ros2 bag record``) or ``'sqlite3'``.
        typestore: typestore knowing every type recorded
            (see :func:`heli_record.types.heli_typestore`); the writer embeds each type's full
            definition and RIHS01 hash from it.

    Raises:
        ValueError: unknown storage.
        rosbags.rosbag2.WriterError: the folder exists already.
    """

    def __init__(self, path: str | Path, storage: str = 'mcap', typestore=None) -> None:
        if storage not in STORAGES:
            msg = f'storage must be one of {", ".join(STORAGES)}, got {storage!r}'
            raise ValueError(msg)
        self.path = Path(path)
        self.storage = storage
        self.typestore = typestore
        self.writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        self.writer.open()
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> object:
        """Add the connection of ``topic`` (type ``pkg/msg/Name``) with its offered
        QoS profiles."""
        conn = self.writer.add_connection(
            topic, msgtype, typestore=self.typestore, offered_qos_profiles=list(qos)
        )
        self.connections[topic] = conn
        self.counts[topic] = 0
        return conn

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR-serialised message of ``topic`` with bag timestamp ``timestamp_ns``."""
        self.writer.write(self.connections[topic], int(timestamp_ns), data)
        self.counts[topic] += 1

    def flush(self) -> None:
        """Make everything written so far survive a crash of this process (see module doc)."""
        st = self.writer.storage
        if st is None:
            return
        if isinstance(st, McapWriter):
            if st.chunk.bio.tell():
                st.close_chunk()
            st.bio.flush()
        else:
            st.conn.commit()

    def close(self) -> dict[str, int]:
        """Close the storage and write ``metadata.yaml``; returns messages per topic."""
        if not self.closed:
            self.closed = True
            self.writer.close()
        return dict(self.counts)
