"""The MCAP record layout (https://mcap.dev/spec), read by the recorder's reindex and the scorer.

Pure module (no rclpy). Every record is an opcode (u8), a body length (u64) and the body; all
integers little-endian, strings a u32 length and the bytes. What is parsed here:

* the chunk record's head (times, sizes, CRC, compression) and where its records begin;
* message-index records (one per channel and chunk: ``(log_time, offset)`` pairs);
* message records: channel id and log time (:func:`message_head`), or, many at once, where
  their data lies in a chunk (:func:`message_data`, vectorised with NumPy);
* schema and channel records, as rosbags' ``Schema`` and ``Channel``.

:func:`heli_record.reindex.reindex` walks a damaged file with these; ``heli_score`` gathers the
messages of an indexed file by the offsets of its message indexes.
"""

from __future__ import annotations

import struct
from typing import Iterator, NamedTuple

import numpy as np
from rosbags.rosbag2.storage_mcap import Channel, Schema

__all__ = [
    'MAGIC',
    'RECORD_HEAD',
    'MESSAGE_HEAD',
    'FOOTER_TAIL',
    'Op',
    'McapError',
    'ChunkHead',
    'u16',
    'u32',
    'u64',
    'string',
    'record_head',
    'records',
    'chunk_head',
    'message_head',
    'message_index_channel',
    'message_index_offsets',
    'message_data',
    'parse_schema',
    'parse_channel',
    'map_value',
]

MAGIC = b'\x89MCAP0\r\n'
#: bytes before a record's body: opcode u8, body length u64
RECORD_HEAD = 9
#: bytes of a message record's body before its data: channel u16, sequence u32, log and publish
#: time u64
MESSAGE_HEAD = 22
#: footer record (head and 20-byte body) and the closing magic
FOOTER_TAIL = RECORD_HEAD + 20 + len(MAGIC)
#: a message index record's head before its entries: record head, channel u16, entries length u32
_INDEX_HEAD = RECORD_HEAD + 2 + 4


class Op:
    """Record opcodes."""

    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    MESSAGE_INDEX = 0x07
    CHUNK_INDEX = 0x08
    STATISTICS = 0x0B
    METADATA = 0x0C
    METADATA_INDEX = 0x0D
    SUMMARY_OFFSET = 0x0E
    DATA_END = 0x0F
    #: records that begin or belong to the summary section (after the last chunk)
    SUMMARY = frozenset(
        {FOOTER, CHUNK_INDEX, STATISTICS, METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END}
    )


class McapError(ValueError):
    """An MCAP file whose records contradict each other (an index past its chunk, ...)."""


def u16(buf, at: int) -> int:
    return struct.unpack_from('<H', buf, at)[0]


def u32(buf, at: int) -> int:
    return struct.unpack_from('<I', buf, at)[0]


def u64(buf, at: int) -> int:
    return struct.unpack_from('<Q', buf, at)[0]


def string(buf, at: int) -> tuple[bytes, int]:
    """The length-prefixed string at ``at`` and the offset after it."""
    n = u32(buf, at)
    return bytes(buf[at + 4 : at + 4 + n]), at + 4 + n


def record_head(buf, at: int = 0) -> tuple[int, int]:
    """``(opcode, body length)`` of the record at ``at``."""
    return buf[at], u64(buf, at + 1)


def records(data) -> Iterator[tuple[int, memoryview, int]]:
    """``(opcode, body, offset)`` of each complete record of ``data`` (a chunk's records)."""
    pos, n = 0, len(data)
    view = memoryview(data)
    while pos + RECORD_HEAD <= n:
        op, length = record_head(data, pos)
        yield op, view[pos + RECORD_HEAD : pos + RECORD_HEAD + length], pos
        pos += RECORD_HEAD + length


class ChunkHead(NamedTuple):
    """The fields of a chunk record before its records."""

    start_time: int
    end_time: int
    uncompressed_size: int
    crc: int  # CRC-32 of the uncompressed records, 0 if not computed
    compression: str  # '' (none), 'zstd' or 'lz4'
    compressed_size: int
    records_at: int  # offset (in the buffer given) of the first record


def chunk_head(buf, at: int = 0) -> ChunkHead:
    """:class:`ChunkHead` of the chunk record body that begins at ``at`` of ``buf``."""
    t0, t1, size, crc = struct.unpack_from('<QQQI', buf, at)
    comp, o = string(buf, at + 28)
    return ChunkHead(t0, t1, size, crc, comp.decode(), u64(buf, o), o + 8)


def message_head(body) -> tuple[int, int]:
    """``(channel id, log time in ns)`` of a message record body."""
    return u16(body, 0), u64(body, 6)


def message_index_channel(body) -> int:
    """The channel id of a message index record body."""
    return u16(body, 0)


def message_index_offsets(buf, at: int, begin: int, end: int, base: int = 0) -> np.ndarray:
    """Offsets (uint64, within the chunk's records) of the messages a message index lists.

    ``at``: the offset of the message index record in ``buf``; ``begin``, ``end``: where the
    chunk's message indexes lie in ``buf``; ``base``: the file offset of ``buf[0]`` (for the
    error message).

    Raises:
        McapError: no message index record there, or it runs past ``end``.
    """
    if not begin <= at <= end - _INDEX_HEAD or buf[at] != Op.MESSAGE_INDEX:
        raise McapError(f'bad MCAP message index at offset {at + base}')
    n_bytes = u32(buf, at + RECORD_HEAD + 2)
    if at + _INDEX_HEAD + n_bytes > end:
        raise McapError(f'bad MCAP message index at offset {at + base}')
    return np.frombuffer(buf, dtype='<u8', count=n_bytes // 8, offset=at + _INDEX_HEAD)[1::2]


def message_data(
    src: np.ndarray, offs: np.ndarray, records_at, size
) -> tuple[np.ndarray, np.ndarray]:
    """``(start, length)`` in ``src`` of the data of message records.

    ``offs``: their offsets (message index, uint64) in chunks whose records begin at
    ``records_at`` of ``src`` and are ``size`` bytes long (numbers, or arrays with one value
    per record).

    Raises:
        McapError: an offset or a record runs past its chunk.
    """
    offs = offs.astype(np.int64)
    head = RECORD_HEAD + MESSAGE_HEAD
    if np.any(offs < 0) or np.any(offs + head > size):
        raise McapError('MCAP message index points past its chunk')
    pos = offs + records_at
    length = _u64_at(src, pos + 1).astype(np.int64) - MESSAGE_HEAD
    start = pos + head
    if np.any(length < 0) or np.any(start + length > records_at + size):
        raise McapError('MCAP message record exceeds its chunk')
    return start, length


def _u64_at(src: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Little-endian uint64 at each byte offset ``pos`` of ``src``."""
    return np.ndarray((src.size - 7,), dtype='<u8', buffer=src, strides=(1,))[pos]


def map_value(entries: bytes, key: str) -> str:
    """The value of ``key`` in the entries of a map<string, string> ('' if absent)."""
    at = 0
    while at < len(entries):
        k, at = string(entries, at)
        v, at = string(entries, at)
        k, v = k.decode(), v.decode()
        if k == key:
            return v
    return ''


def parse_schema(body) -> Schema:
    sid = u16(body, 0)
    name, o = string(body, 2)
    enc, o = string(body, o)
    data, _ = string(body, o)
    return Schema(sid, name.decode(), enc.decode(), data.decode())


def parse_channel(body, schemas: dict[int, Schema]) -> Channel:
    cid = u16(body, 0)
    sid = u16(body, 2)
    topic, o = string(body, 4)
    enc, o = string(body, o)
    meta, _ = string(body, o)
    schema = schemas.get(sid)
    return Channel(cid, schema.name if schema else '', topic.decode(), enc.decode(), meta)
