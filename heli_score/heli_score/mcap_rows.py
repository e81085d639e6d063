"""Read the wanted messages of an indexed MCAP file, many chunks at a time, vectorised.

Runs of uncompressed chunks are read 16 MiB at a time into one buffer and the records of a
topic are gathered from it by their message-index offsets with one NumPy gather per byte
length (record layout: :mod:`heli_record.mcap`). Memory: the topics' arrays plus one block
(``benchmarks/results.md``).
"""

from __future__ import annotations

from zlib import crc32

import numpy as np
from rosbags.rosbag2.storage_mcap import decompress

from heli_record import mcap
from heli_score.columns import gather_rows
from heli_score.run import BagError

__all__ = ['read_mcap']

_BLOCK = 16 << 20  # bytes of consecutive uncompressed MCAP chunks read at once


def _chunk_end(ch) -> int:
    return ch.chunk_start_offset + ch.chunk_length + ch.message_index_length


def read_mcap(storage, conns, accs: dict, counts: dict) -> None:
    """Hand the messages of ``conns`` in ``storage`` (a rosbags McapReader) to ``accs``.

    Consecutive uncompressed chunks are read together, about ``_BLOCK`` bytes at a time into one
    reused buffer (a compressed chunk alone, then decompressed). The message index of each chunk
    gives the offsets of a channel's records; the records of one topic in the block are gathered
    by length into (n, length) arrays at once and handed to the topic's
    :class:`~heli_score.accumulate.TopicColumns` (``accs``: topic -> it). ``counts``: topic ->
    messages, updated.

    Raises:
        BagError: the file ends inside a chunk, or a chunk contradicts its index.
        heli_record.mcap.McapError: a message index or record runs past its chunk.
    """
    topic_of = {c.id: c.topic for c in conns}
    chunks = [
        ch
        for ch in sorted(storage.chunks, key=lambda c: c.chunk_start_offset)
        if any(cid in topic_of for cid in ch.message_index_offsets)
    ]
    bio = storage.bio
    buf = bytearray()
    i = 0
    while i < len(chunks):
        j = i + 1
        begin = chunks[i].chunk_start_offset
        if not chunks[i].compression:
            while (
                j < len(chunks)
                and not chunks[j].compression
                and _chunk_end(chunks[j]) - begin <= _BLOCK
            ):
                j += 1
        size = _chunk_end(chunks[j - 1]) - begin
        if len(buf) < size:
            buf = bytearray(size)
        block = memoryview(buf)[:size]
        bio.seek(begin)
        if bio.readinto(block) != size:
            raise BagError('MCAP file ends inside a chunk')
        _read_block(block, begin, chunks[i:j], topic_of, accs, counts)
        i = j


def _read_block(
    block: memoryview, base: int, chunks, topic_of: dict, accs: dict, counts: dict
) -> None:
    """The wanted messages of ``chunks``, read as ``block`` (file bytes from offset ``base``).

    Nothing handed on refers to ``block`` (the caller reuses it).
    """
    src = np.frombuffer(block, dtype=np.uint8)
    found: dict[str, tuple] = {}  # topic -> index offsets, records start and size, counts
    for ch in chunks:
        at = ch.chunk_start_offset - base
        head = mcap.chunk_head(block, at + mcap.RECORD_HEAD)
        rec = head.records_at
        size = ch.uncompressed_size
        if ch.compression:  # alone in its block
            data = decompress(
                bytes(block[rec : rec + ch.compressed_size]), ch.compression, size, head.crc
            )
            src, rec = np.frombuffer(data, dtype=np.uint8), 0
        elif ch.compressed_size != size:
            raise BagError(
                f'Chunk size mismatch: expected {size} bytes, got {ch.compressed_size}.'
            )
        elif rec + size > at + ch.chunk_length:
            raise BagError('MCAP chunk records exceed the chunk')
        elif head.crc and crc32(block[rec : rec + size]) != head.crc:
            raise BagError('Chunk checksum mismatch.')
        idx_lo = at + ch.chunk_length
        idx_hi = idx_lo + ch.message_index_length
        for cid, off in ch.message_index_offsets.items():
            topic = topic_of.get(cid)
            if topic is None:
                continue
            offs = mcap.message_index_offsets(block, off - base, idx_lo, idx_hi, base)
            if not offs.size:
                continue
            if accs[topic].raw:  # few messages: one chunk at a time, as they come
                _raw_records(src, offs, rec, size, accs[topic], counts, topic)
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
        acc = accs[topic]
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
