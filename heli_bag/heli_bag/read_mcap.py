"""Read the wanted messages of an indexed MCAP file, many chunks at a time, vectorised (pure).

The file's summary section (:func:`mcap_index`: schemas, channels, chunk indexes, read from the
footer on) says where every chunk and message index lies. Runs of uncompressed chunks are read
16 MiB at a time into one buffer and the records of a topic are gathered from it by their
message-index offsets with one NumPy gather per byte length (record layout:
:mod:`heli_bag.mcap`). Memory: the topics' arrays plus one block (``benchmarks/results.md``).

The messages go to a *row sink* per topic, an object with:

* ``raw`` (bool): hand the messages one at a time (:meth:`add_raw`) rather than as rows;
* ``next_index(n)``: the (n,) int64 indices of the next ``n`` messages;
* ``add_rows(rows, idx)``: messages of one byte length as an ``(n, length)`` uint8 array;
* ``add_raw(data)``: one message's bytes.

(``heli_score.accumulate.TopicColumns`` is one.)
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import NamedTuple
from zlib import crc32

import numpy as np

from heli_bag import mcap
from heli_bag.errors import BagCorruptError, BagReadError, McapError
from heli_bag.mcap import Channel, ChunkIndex, Op, Schema

__all__ = ['McapIndex', 'mcap_index', 'gather_rows', 'read_mcap']

_BLOCK = 16 << 20  # bytes of consecutive uncompressed MCAP chunks read at once


class McapIndex(NamedTuple):
    """The summary section of an MCAP file."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    chunks: list[ChunkIndex]

    @property
    def plain(self) -> bool:
        """Every chunk uncompressed (what :func:`read_mcap` reads)."""
        return not any(ch.compression for ch in self.chunks)


def mcap_index(path: str | Path) -> McapIndex | None:
    """The summary of the MCAP file ``path``; None if it has none (then read it generically).

    Raises:
        BagCorruptError: not an MCAP file, or its footer or summary is cut or contradictory.
    """
    path = Path(path)
    with path.open('rb') as f:
        size = f.seek(0, 2)
        f.seek(0)
        if f.read(len(mcap.MAGIC)) != mcap.MAGIC:
            raise BagCorruptError(f'{path}: not an MCAP file (bad magic)')
        if size < 2 * len(mcap.MAGIC) + mcap.FOOTER_TAIL:
            raise BagCorruptError(f'{path}: MCAP file cut short ({size} bytes)')
        f.seek(size - mcap.FOOTER_TAIL)
        tail = f.read(mcap.FOOTER_TAIL)
        if tail[-len(mcap.MAGIC) :] != mcap.MAGIC or tail[0] != Op.FOOTER:
            raise BagCorruptError(f'{path}: MCAP file cut short (no footer)')
        start, _ = mcap.footer(tail[mcap.RECORD_HEAD :])
        end = size - mcap.FOOTER_TAIL
        if not start:
            return None
        if not len(mcap.MAGIC) <= start <= end:
            raise McapError(f'{path}: MCAP summary offset {start} outside the file')
        f.seek(start)
        data = f.read(end - start)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunks: list[ChunkIndex] = []
    n = 0
    try:
        for op, body, at in mcap.records(data):
            n = at + mcap.RECORD_HEAD + len(body)
            if mcap.keep_definition(op, body, schemas, channels):
                continue
            if op == Op.CHUNK_INDEX:
                chunks.append(mcap.chunk_index(body))
    except (struct.error, IndexError, UnicodeDecodeError) as err:
        raise McapError(f'{path}: bad MCAP summary record: {err}') from err
    if n != len(data):
        raise McapError(f'{path}: MCAP summary section cut')
    return McapIndex(schemas, channels, chunks)


def gather_rows(src: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """``(n, length)`` uint8 copy of ``src[s:s + length]`` for each s of ``starts``
    (one gather)."""
    if not starts.size:
        return np.zeros((0, length), dtype=np.uint8)
    items = np.ndarray(
        (src.size - length + 1,), dtype=np.dtype((np.void, length)), buffer=src, strides=(1,)
    )
    return items[starts].view(np.uint8).reshape(-1, length)


def _chunk_end(ch: ChunkIndex) -> int:
    return ch.chunk_start_offset + ch.chunk_length + ch.message_index_length


def read_mcap(
    path: str | Path, index: McapIndex, channels: dict[int, str], sinks: dict, counts: dict
) -> None:
    """Hand the messages of ``channels`` (channel id -> topic) of the MCAP file ``path`` (whose
    summary is ``index``, with uncompressed chunks only) to ``sinks`` (topic -> row sink).

    Consecutive chunks are read together, about ``_BLOCK`` bytes at a time into one reused
    buffer. The message index of each chunk gives the offsets of a channel's records; the
    records of one topic in the block are gathered by length into (n, length) arrays at once.
    ``counts``: topic -> messages, updated.

    Raises:
        BagCorruptError: the file ends inside a chunk, or a chunk contradicts its index
            (:class:`~heli_bag.errors.McapError`: a message index or record runs past its
            chunk).
    """
    path = Path(path)
    chunks = [
        ch
        for ch in sorted(index.chunks, key=lambda c: c.chunk_start_offset)
        if any(cid in channels for cid in ch.message_index_offsets)
    ]
    if any(ch.compression for ch in chunks):
        raise BagReadError(f'{path}: compressed MCAP chunks are not read here (read generically)')
    buf = bytearray()
    i = 0
    try:
        with path.open('rb') as bio:
            while i < len(chunks):
                j = i + 1
                begin = chunks[i].chunk_start_offset
                while j < len(chunks) and _chunk_end(chunks[j]) - begin <= _BLOCK:
                    j += 1
                size = _chunk_end(chunks[j - 1]) - begin
                if len(buf) < size:
                    buf = bytearray(size)
                block = memoryview(buf)[:size]
                bio.seek(begin)
                if bio.readinto(block) != size:
                    raise BagCorruptError('MCAP file ends inside a chunk')
                _read_block(block, begin, chunks[i:j], channels, sinks, counts)
                i = j
    except BagCorruptError as err:
        text = str(err)
        raise type(err)(text if text.startswith(str(path)) else f'{path}: {text}') from err
    except (struct.error, IndexError) as err:
        raise McapError(f'{path}: bad MCAP chunk: {err}') from err


def _read_block(
    block: memoryview, base: int, chunks, topic_of: dict, sinks: dict, counts: dict
) -> None:
    """The wanted messages of ``chunks``, read as ``block`` (file bytes from offset ``base``).

    Nothing handed on refers to ``block`` (the caller reuses it).
    """
    src = np.frombuffer(block, dtype=np.uint8)
    found: dict[str, tuple] = {}  # topic -> index offsets, records start and size, counts
    for ch in chunks:
        at = ch.chunk_start_offset - base
        if block[at] != Op.CHUNK:
            raise McapError(f'no MCAP chunk at offset {ch.chunk_start_offset}')
        head = mcap.chunk_head(block, at + mcap.RECORD_HEAD)
        rec = head.records_at
        size = ch.uncompressed_size
        if ch.compressed_size != size or head.uncompressed_size != size:
            raise BagCorruptError(
                f'Chunk size mismatch: expected {size} bytes, got {ch.compressed_size}.'
            )
        if rec + size > at + ch.chunk_length:
            raise BagCorruptError('MCAP chunk records exceed the chunk')
        if head.crc and crc32(block[rec : rec + size]) != head.crc:
            raise BagCorruptError('Chunk checksum mismatch.')
        idx_lo = at + ch.chunk_length
        idx_hi = idx_lo + ch.message_index_length
        for cid, off in ch.message_index_offsets.items():
            topic = topic_of.get(cid)
            if topic is None:
                continue
            offs = mcap.message_index_offsets(block, off - base, idx_lo, idx_hi, base)
            if not offs.size:
                continue
            if sinks[topic].raw:  # few messages: one chunk at a time, as they come
                _raw_records(src, offs, rec, size, sinks[topic], counts, topic)
                continue
            got = found.setdefault(topic, ([], [], [], []))
            got[0].append(offs)
            got[1].append(rec)
            got[2].append(size)
            got[3].append(offs.size)
    for topic, (offs, recs, sizes, cnt) in found.items():
        if len(offs) > 1:
            offs = np.concatenate(offs)
            recs, sizes = np.repeat(recs, cnt), np.repeat(sizes, cnt)
        else:
            offs, recs, sizes = offs[0], recs[0], sizes[0]
        start, dlen = mcap.message_data(src, offs, recs, sizes)
        acc = sinks[topic]
        counts[topic] = counts.get(topic, 0) + int(start.size)
        idx = acc.next_index(start.size)
        lo, hi = int(dlen.min()), int(dlen.max())
        if lo == hi:
            acc.add_rows(gather_rows(src, start, lo), idx)
            continue
        for length in np.unique(dlen):
            sel = dlen == length
            acc.add_rows(gather_rows(src, start[sel], int(length)), idx[sel])


def _raw_records(
    src: np.ndarray, offs: np.ndarray, rec: int, size: int, acc, counts: dict, topic: str
) -> None:
    """The records of one chunk of a FaultState/FdiState topic, as bytes, by length."""
    start, dlen = mcap.message_data(src, offs, rec, size)
    counts[topic] = counts.get(topic, 0) + int(start.size)
    for length in np.unique(dlen):
        for s0 in start[dlen == length]:
            acc.add_raw(src[s0 : s0 + length].tobytes())
