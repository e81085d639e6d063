"""The MCAP record layout (https://mcap.dev/spec): parsing and encoding records (pure: NumPy).

Every record is an opcode (u8), a body length (u64) and the body; all integers little-endian,
strings a u32 length and the bytes, maps a u32 byte length and their key/value strings. What is
parsed here:

* the chunk record's head (times, sizes, CRC, compression) and where its records begin;
* message-index records (one per channel and chunk: ``(log_time, offset)`` pairs);
* message records: channel id and log time (:func:`message_head`), or, many at once, where
  their data lies in a chunk (:func:`message_data`, vectorised with NumPy);
* schema and channel records (:class:`Schema`, :class:`Channel`);
* the footer and the summary section's chunk-index records (:class:`ChunkIndex`).

Encoded here (``*_record`` functions return a record's bytes, head included): header, schema,
channel, message, chunk, message index, chunk index, statistics, metadata, metadata index,
summary offset, data end, footer. :mod:`heli_bag.mcap_write` writes files with them,
:func:`heli_bag.reindex.reindex` walks a damaged file and :mod:`heli_bag.read_mcap` gathers
the messages of an indexed file by the offsets of its message indexes.
"""

from __future__ import annotations

import itertools
import struct
from typing import Iterator, NamedTuple

import numpy as np

from heli_bag.errors import McapError

__all__ = [
    'MAGIC',
    'RECORD_HEAD',
    'MESSAGE_HEAD',
    'FOOTER_TAIL',
    'Op',
    'keep_definition',
    'McapError',
    'ChunkHead',
    'ChunkIndex',
    'Schema',
    'Channel',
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
    'footer',
    'chunk_index',
    'p16',
    'p32',
    'p64',
    'pstring',
    'pmap',
    'record',
    'header_record',
    'schema_record',
    'channel_record',
    'message_record_head',
    'message_record',
    'message_index_record',
    'chunk_record_head',
    'chunk_record',
    'chunk_index_record',
    'metadata_record',
    'metadata_index_record',
    'statistics_record',
    'summary_offset_record',
    'data_end_record',
    'footer_record',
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


class Schema(NamedTuple):
    """A schema record: id, type name, encoding (``ros2msg``), definition text."""

    id: int
    name: str
    encoding: str
    data: str


class Channel(NamedTuple):
    """A channel record: id, type name of its schema, topic, message encoding, metadata
    (the map's encoded entries)."""

    id: int
    schema: str
    topic: str
    message_encoding: str
    metadata: bytes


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


class ChunkIndex(NamedTuple):
    """A chunk-index record of the summary section (where a chunk and its indexes lie)."""

    start_time: int
    end_time: int
    chunk_start_offset: int  # file offset of the chunk record
    chunk_length: int  # bytes of the chunk record, head included
    message_index_offsets: dict[int, int]  # channel id -> file offset of its message index
    message_index_length: int  # bytes of the message index records after the chunk
    compression: str
    compressed_size: int
    uncompressed_size: int


def footer(buf) -> tuple[int, int]:
    """``(summary start, summary offset start)`` of the footer record body ``buf`` (0: none)."""
    return u64(buf, 0), u64(buf, 8)


def chunk_index(body) -> ChunkIndex:
    """:class:`ChunkIndex` of a chunk-index record body."""
    t0, t1, start, length, n = struct.unpack_from('<QQQQI', body, 0)
    at = 36
    offsets = {}
    for _ in range(n // 10):
        offsets[u16(body, at)] = u64(body, at + 2)
        at += 10
    idx_len = u64(body, at)
    comp, at = string(body, at + 8)
    csize, usize = struct.unpack_from('<QQ', body, at)
    return ChunkIndex(t0, t1, start, length, offsets, idx_len, comp.decode(), csize, usize)


# --- encoding --------------------------------------------------------------------------------


def p16(v: int) -> bytes:
    return struct.pack('<H', v)


def p32(v: int) -> bytes:
    return struct.pack('<I', v)


def p64(v: int) -> bytes:
    return struct.pack('<Q', v)


def pstring(s: str | bytes) -> bytes:
    """A length-prefixed string (u32 length and the UTF-8 bytes)."""
    b = s.encode() if isinstance(s, str) else bytes(s)
    return p32(len(b)) + b


def pmap(entries: dict[str, str]) -> bytes:
    """A map<string, string>: u32 byte length and the key/value strings."""
    body = b''.join(pstring(k) + pstring(v) for k, v in entries.items())
    return p32(len(body)) + body


def record(op: int, body: bytes) -> bytes:
    """A whole record: opcode, body length, body."""
    return bytes((op,)) + p64(len(body)) + body


def header_record(profile: str, library: str) -> bytes:
    return record(Op.HEADER, pstring(profile) + pstring(library))


def schema_record(s: Schema) -> bytes:
    return record(Op.SCHEMA, p16(s.id) + pstring(s.name) + pstring(s.encoding) + pstring(s.data))


def channel_record(c: Channel, schema_id: int) -> bytes:
    body = p16(c.id) + p16(schema_id) + pstring(c.topic) + pstring(c.message_encoding)
    return record(Op.CHANNEL, body + pstring(c.metadata))


def message_record_head(channel_id: int, log_time: int, size: int) -> bytes:
    """The bytes of a message record before its ``size`` bytes of data (sequence 0, publish
    time = log time, as rosbag2 writes them)."""
    return struct.pack(
        '<BQHIQQ', Op.MESSAGE, MESSAGE_HEAD + size, channel_id, 0, log_time, log_time
    )


def message_record(channel_id: int, log_time: int, data) -> bytes:
    """A whole message record (:func:`message_record_head` and ``data``)."""
    return message_record_head(channel_id, log_time, len(data)) + bytes(data)


def message_index_record(channel_id: int, entries: list[tuple[int, int]]) -> bytes:
    """The message index of one channel in a chunk: ``(log_time, offset)`` pairs."""
    body = p16(channel_id) + p32(16 * len(entries))
    body += struct.pack(f'<{2 * len(entries)}Q', *itertools.chain.from_iterable(entries))
    return record(Op.MESSAGE_INDEX, body)


def chunk_record_head(start_time: int, end_time: int, size: int) -> bytes:
    """The bytes of an uncompressed chunk record before its ``size`` bytes of records (CRC 0:
    not computed, as rosbags writes them)."""
    body = struct.pack('<QQQI', start_time, end_time, size, 0) + pstring('') + p64(size)
    return bytes((Op.CHUNK,)) + p64(len(body) + size) + body


def chunk_record(start_time: int, end_time: int, records: bytes) -> bytes:
    """A whole uncompressed chunk record of ``records``."""
    return chunk_record_head(start_time, end_time, len(records)) + bytes(records)


def chunk_index_record(ix: ChunkIndex) -> bytes:
    offs = sorted(ix.message_index_offsets.items(), key=lambda kv: kv[1])
    body = struct.pack(
        '<QQQQI',
        ix.start_time,
        ix.end_time,
        ix.chunk_start_offset,
        ix.chunk_length,
        10 * len(offs),
    )
    body += b''.join(p16(c) + p64(o) for c, o in offs)
    body += p64(ix.message_index_length) + pstring(ix.compression)
    return record(Op.CHUNK_INDEX, body + p64(ix.compressed_size) + p64(ix.uncompressed_size))


def metadata_record(name: str, entries: dict[str, str]) -> bytes:
    return record(Op.METADATA, pstring(name) + pmap(entries))


def metadata_index_record(offset: int, length: int, name: str) -> bytes:
    return record(Op.METADATA_INDEX, p64(offset) + p64(length) + pstring(name))


def statistics_record(
    counts: dict[int, int],
    n_schemas: int,
    n_channels: int,
    n_metadata: int,
    n_chunks: int,
    t0: int,
    t1: int,
) -> bytes:
    """Statistics: message count, schema/channel/attachment/metadata/chunk counts, times,
    messages per channel."""
    body = p64(sum(counts.values())) + p16(n_schemas) + p32(n_channels) + p32(0)
    body += p32(n_metadata) + p32(n_chunks) + p64(t0) + p64(t1) + p32(10 * len(counts))
    body += b''.join(p16(c) + p64(n) for c, n in sorted(counts.items()))
    return record(Op.STATISTICS, body)


def summary_offset_record(group_op: int, offset: int, length: int) -> bytes:
    return record(Op.SUMMARY_OFFSET, bytes((group_op,)) + p64(offset) + p64(length))


def data_end_record() -> bytes:
    return record(Op.DATA_END, p32(0))


def footer_record(summary_start: int, summary_offset_start: int) -> bytes:
    return record(Op.FOOTER, p64(summary_start) + p64(summary_offset_start) + p32(0))


def keep_definition(op: int, body, schemas: dict, channels: dict) -> bool:
    """Keep a schema or channel record (by id); False for other records."""
    if op == Op.SCHEMA:
        s = parse_schema(body)
        schemas[s.id] = s
    elif op == Op.CHANNEL:
        c = parse_channel(body, schemas)
        channels[c.id] = c
    else:
        return False
    return True
