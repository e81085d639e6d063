"""Writing an MCAP file of a rosbag2 bag, chunk by chunk, flushable (pure: stdlib only).

The layout of ``ros2 bag record``'s MCAP storage (and of rosbags' writer): magic, header
(profile ``ros2``), then uncompressed chunks, each followed by one message-index record per
channel; schema and channel records go into the chunk being filled when they are added. A chunk
is closed when it passes 1 MiB and at every :meth:`McapFile.flush`, which also flushes the file
to the OS: everything written before a flush survives the death of the process, and
:func:`heli_bag.reindex.reindex` restores the summary. :meth:`McapFile.close` writes the summary
section (:func:`write_summary`: the ``rosbag2`` metadata record, schemas, channels, chunk
indexes, metadata index, statistics, summary offsets) and the footer.
"""

from __future__ import annotations

import operator
import struct
from collections import defaultdict
from pathlib import Path
from typing import Callable

from heli_bag import mcap
from heli_bag.errors import BagWriteError
from heli_bag.mcap import Channel, ChunkIndex, Op, Schema

__all__ = ['CHUNK_SIZE', 'McapFile', 'write_summary']

#: bytes of records after which a chunk is closed (rosbags' and rosbag2's default: 1 MiB)
CHUNK_SIZE = 1 << 20
_MAX_TS = 2**63 - 1
#: :func:`heli_bag.mcap.message_record_head`, packed without a call per message (the recorder
#: writes ~7 messages per lockstep step)
_MESSAGE_HEAD = struct.Struct('<BQHIQQ').pack
_MESSAGE_OP = int(Op.MESSAGE)
_FIRST = operator.itemgetter(0)


def write_summary(
    f,
    schemas: list[Schema],
    channels: list[Channel],
    chunks: list[ChunkIndex],
    counts: dict[int, int],
    t0: int,
    t1: int,
    metadata_text: str,
) -> None:
    """Write the data end, the summary section and the footer at the position of ``f``.

    ``counts``: messages per channel id (every channel, zeros included); ``t0``, ``t1``: the
    first and last log times (``2**63 - 1``, 0 without messages); ``metadata_text``: the
    ``rosbag2`` metadata record's ``serialized_metadata`` (metadata.yaml without its top key).
    """
    metadata_start = f.tell()
    f.write(mcap.metadata_record('rosbag2', {'serialized_metadata': metadata_text}))
    metadata_end = f.tell()
    f.write(mcap.data_end_record())
    schema_start = f.tell()
    ids = {s.name: s.id for s in schemas}
    for s in schemas:
        f.write(mcap.schema_record(s))
    channel_start = f.tell()
    for c in channels:
        f.write(mcap.channel_record(c, ids.get(c.schema, 0)))
    chunk_start = f.tell()
    for ix in chunks:
        f.write(mcap.chunk_index_record(ix))
    metadata_index_start = f.tell()
    f.write(mcap.metadata_index_record(metadata_start, metadata_end - metadata_start, 'rosbag2'))
    statistics_start = f.tell()
    f.write(mcap.statistics_record(counts, len(schemas), len(channels), 1, len(chunks), t0, t1))
    offsets_start = f.tell()
    groups = (
        (Op.SCHEMA, schema_start, channel_start),
        (Op.CHANNEL, channel_start, chunk_start),
        (Op.CHUNK_INDEX, chunk_start, metadata_index_start),
    )
    for op, lo, hi in groups:
        if hi != lo:
            f.write(mcap.summary_offset_record(op, lo, hi - lo))
    f.write(
        mcap.summary_offset_record(
            Op.METADATA_INDEX, metadata_index_start, statistics_start - metadata_index_start
        )
    )
    f.write(
        mcap.summary_offset_record(
            Op.STATISTICS, statistics_start, offsets_start - statistics_start
        )
    )
    f.write(mcap.footer_record(schema_start, offsets_start))
    f.write(mcap.MAGIC)


class McapFile:
    """An MCAP file being written (see the module doc).

    Args:
        path: the ``.mcap`` file; must not exist.

    Raises:
        FileExistsError: ``path`` exists.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.f = self.path.open('xb')
        self.f.write(mcap.MAGIC + mcap.header_record('ros2', 'heli_bag'))
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunks: list[ChunkIndex] = []
        self.counts: dict[int, int] = {}
        self.t0, self.t1 = _MAX_TS, 0  # of the closed chunks (stats(): with the pending one)
        #: the pending chunk's records: one bytearray, cleared when the chunk is written
        self._buf = bytearray()
        #: channel id -> the pending chunk's (log time, offset) pairs; lists kept from chunk to
        #: chunk (cleared), so :meth:`channel_writer`'s functions hold theirs
        self._index: dict[int, list[tuple[int, int]]] = defaultdict(list)

    def _chunk_range(self) -> tuple[int, int]:
        """First and last log times of the pending chunk (``2**63 - 1, 0`` without messages)."""
        lists = [e for e in self._index.values() if e]
        if not lists:
            return _MAX_TS, 0
        return (
            min(min(map(_FIRST, e)) for e in lists),
            max(max(map(_FIRST, e)) for e in lists),
        )

    def stats(self) -> tuple[dict[int, int], int, int]:
        """Messages per channel id, first and last log times, of everything written so far."""
        counts = {cid: n + len(self._index.get(cid, ())) for cid, n in self.counts.items()}
        c0, c1 = self._chunk_range()
        return counts, min(self.t0, c0), max(self.t1, c1)

    def add_schema(self, name: str, encoding: str, data: str) -> Schema:
        """Add the schema of type ``name`` (``encoding`` ``ros2msg`` or ``ros2idl``)."""
        s = Schema(len(self.schemas) + 1, name, encoding, data)
        self.schemas.append(s)
        self._buf += mcap.schema_record(s)
        return s

    def add_channel(self, cid: int, msgtype: str, topic: str, metadata: dict[str, str]) -> None:
        """Add channel ``cid`` of ``topic`` (CDR messages of type ``msgtype``, whose schema
        must have been added)."""
        sid = next(s.id for s in self.schemas if s.name == msgtype)
        entries = mcap.pmap(metadata)[4:]
        c = Channel(cid, msgtype, topic, 'cdr', entries)
        self.channels.append(c)
        self.counts[cid] = 0
        self._buf += mcap.channel_record(c, sid)

    def channel_writer(self, cid: int) -> Callable[[int, bytes | memoryview], None]:
        """``write(timestamp, data)``: append a message of channel ``cid`` logged at
        ``timestamp`` (ns). The chunk's time range and the counts are taken from its message
        index when it is closed, so a message costs an index entry, one ``struct`` pack and two
        appends (a recorder writes ~7 per lockstep step).

        Raises:
            KeyError: ``cid`` was not added; from the function: BagWriteError once closed.
        """
        if cid not in self.counts:
            raise KeyError(f'channel {cid} not added')
        entries = self._index[cid]
        buf = self._buf  # the same bytearray for every chunk (cleared when one is closed)
        extend = buf.extend
        head = _MESSAGE_HEAD
        op, fixed = _MESSAGE_OP, mcap.MESSAGE_HEAD
        f = self.f

        def write(timestamp: int, data) -> None:
            if f.closed:
                raise BagWriteError(f'{self.path}: closed')
            entries.append((timestamp, len(buf)))
            n = data.nbytes if isinstance(data, memoryview) else len(data)
            extend(head(op, fixed + n, cid, 0, timestamp, timestamp))
            extend(data)
            if len(buf) > CHUNK_SIZE:
                self.close_chunk()

        return write

    def write(self, cid: int, timestamp: int, data) -> None:
        """Append a message of channel ``cid`` logged at ``timestamp`` (ns); a stream of them
        takes :meth:`channel_writer` once instead."""
        self.channel_writer(cid)(timestamp, data)

    def close_chunk(self) -> None:
        """Write the pending chunk (if any record is pending) and its message indexes."""
        if not self._buf:
            return
        f = self.f
        c0, c1 = self._chunk_range()
        start = f.tell()
        f.write(mcap.chunk_record_head(c0, c1, len(self._buf)))
        f.write(self._buf)
        end = f.tell()
        offsets = {}
        # in the order the channels first appear in the chunk (as one index per first write)
        for cid, entries in sorted(
            ((c, e) for c, e in self._index.items() if e), key=lambda ce: ce[1][0][1]
        ):
            offsets[cid] = f.tell()
            f.write(mcap.message_index_record(cid, entries))
            self.counts[cid] += len(entries)
            entries.clear()
        size = len(self._buf)
        self.chunks.append(
            ChunkIndex(c0, c1, start, end - start, offsets, f.tell() - end, '', size, size)
        )
        if c0 < self.t0:
            self.t0 = c0
        if c1 > self.t1:
            self.t1 = c1
        self._buf.clear()

    def flush(self) -> None:
        """Close the pending chunk and hand the file's buffer to the OS (see the module doc)."""
        self.close_chunk()
        self.f.flush()

    def close(self, metadata_text: str) -> None:
        """Close the pending chunk, write the summary and the footer, close the file."""
        self.close_chunk()
        write_summary(
            self.f,
            self.schemas,
            self.channels,
            self.chunks,
            self.counts,
            self.t0,
            self.t1,
            metadata_text,
        )
        self.f.close()

    def abort(self) -> None:
        """Close the file as it is (no summary: :func:`heli_bag.reindex.reindex` repairs it)."""
        self.f.close()
