"""Repairing a rosbag2 folder after its writer died (pure: no rclpy).

:func:`reindex` rebuilds a bag whose writer died (``kill -9``, power cut of the process): for
MCAP it drops the incomplete tail, re-creates the message index of the last complete chunk if
it was cut, appends the summary section and footer (records: :mod:`heli_bag.mcap`, summary:
:func:`heli_bag.mcap_write.write_summary`); for sqlite3 it lets SQLite roll back the
uncommitted transaction. In both cases it writes ``metadata.yaml`` afresh from the storage
file, so ``rosbags`` readers and ``ros2 bag info`` open the bag again. Everything flushed before
the crash (:meth:`heli_bag.writer.BagWriter.flush`, by default up to the last second) is
recovered.

Only uncompressed chunks are recovered (the ones :class:`heli_bag.writer.BagWriter` writes):
a compressed chunk ends the usable part of a damaged file.
"""

from __future__ import annotations

import sqlite3
from binascii import crc32
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from heli_bag import mcap
from heli_bag.errors import BagRepairError
from heli_bag.mcap import Channel, ChunkIndex, Op, Schema
from heli_bag.mcap_write import write_summary
from heli_bag.metadata import VERSION, bag_info, dump_yaml, parse_qos, write_metadata

__all__ = ['reindex']

_MAX_TS = 2**63 - 1
_RECOVERED = {'recovered_by': 'heli_record --reindex'}


@dataclass
class _Chunk:
    start: int  # file offset of the chunk record
    end: int  # file offset just after it
    t0: int
    t1: int
    unc_size: int
    compression: str
    comp_size: int
    msgs: dict[int, list[tuple[int, int]]] = field(default_factory=lambda: defaultdict(list))
    index: dict[int, int] = field(default_factory=dict)  # channel -> message index record offset
    index_end: int = 0


def _scan_inner(data: bytes, chunk: _Chunk, schemas: dict, channels: dict) -> None:
    for op, body, pos in mcap.records(data):
        if mcap.keep_definition(op, body, schemas, channels):
            continue
        if op == Op.MESSAGE:
            cid, log_time = mcap.message_head(body)
            chunk.msgs[cid].append((log_time, pos))


def _type_hashes(defs: dict[str, tuple[str, str]]) -> dict[str, str]:
    """RIHS01 hash of each type from its embedded definition ('' where that fails)."""
    out = {}
    for name, (enc, text) in defs.items():
        try:
            store = get_typestore(Stores.EMPTY)
            if enc != 'ros2msg':
                raise ValueError(enc)
            store.register(get_types_from_msg(text, name))
            out[name] = store.hash_rihs01(name)
        except Exception:  # noqa: BLE001 - a missing hash only loses a consistency check
            out[name] = ''
    return out


def _mcap_complete(f, size: int) -> bool:
    if size < len(mcap.MAGIC) + mcap.FOOTER_TAIL:
        return False
    f.seek(size - mcap.FOOTER_TAIL)
    tail = f.read(mcap.FOOTER_TAIL)
    return tail[-len(mcap.MAGIC) :] == mcap.MAGIC and tail[0] == Op.FOOTER


def _reindex_mcap(path: Path) -> dict:
    with path.open('r+b') as f:
        size = f.seek(0, 2)
        f.seek(0)
        head = f.read(len(mcap.MAGIC))
        if head != mcap.MAGIC:
            msg = f'{path}: not an MCAP file (bad magic)'
            raise BagRepairError(msg)
        complete = _mcap_complete(f, size)
        f.seek(len(mcap.MAGIC))
        hdr = f.read(mcap.RECORD_HEAD)
        if len(hdr) < mcap.RECORD_HEAD or hdr[0] != Op.HEADER:
            msg = f'{path}: MCAP header record missing'
            raise BagRepairError(msg)
        pos = len(mcap.MAGIC) + mcap.RECORD_HEAD + mcap.record_head(hdr)[1]
        good = pos
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        chunks: list[_Chunk] = []
        while pos + mcap.RECORD_HEAD <= size:
            f.seek(pos)
            op, ln = mcap.record_head(f.read(mcap.RECORD_HEAD))
            end = pos + mcap.RECORD_HEAD + ln
            if end > size or op in Op.SUMMARY:
                break  # cut record, or the summary section a dying close() began
            body = f.read(ln)
            if op == Op.CHUNK:
                head = mcap.chunk_head(body)
                o, csize, unc = head.records_at, head.compressed_size, head.uncompressed_size
                if head.compression or csize != unc or o + csize > ln:
                    break  # compressed or damaged: the usable part ends here
                data = bytes(body[o : o + csize])
                if head.crc and crc32(data) != head.crc:
                    break
                ch = _Chunk(pos, end, head.start_time, head.end_time, unc, head.compression, csize)
                _scan_inner(data, ch, schemas, channels)
                chunks.append(ch)
            elif op == Op.MESSAGE_INDEX:
                if chunks:
                    chunks[-1].index[mcap.message_index_channel(body)] = pos
                    chunks[-1].index_end = end
            else:
                mcap.keep_definition(op, body, schemas, channels)
            pos = end
            good = end
        tail_from = None if complete else good
        if tail_from is not None and chunks and set(chunks[-1].index) != set(chunks[-1].msgs):
            tail_from = chunks[-1].end  # the last chunk's message index was cut: rebuild it
            chunks[-1].index.clear()
        counts_by_cid: dict[int, int] = defaultdict(int)
        for ch in chunks:
            for cid, lst in ch.msgs.items():
                counts_by_cid[cid] += len(lst)
        t_lo = min((ch.t0 for ch in chunks if ch.msgs), default=0)
        t_hi = max((ch.t1 for ch in chunks if ch.msgs), default=0)
        defs = {s.name: (s.encoding, s.data) for s in schemas.values()}
        hashes = _type_hashes(defs)
        topics = [
            {
                'name': c.topic,
                'type': c.schema,
                'qos': parse_qos(mcap.map_value(c.metadata, 'offered_qos_profiles') or '[]'),
                'hash': hashes.get(c.schema, ''),
            }
            for c in sorted(channels.values())
        ]
        counts = {c.topic: counts_by_cid.get(c.id, 0) for c in channels.values()}
        meta = bag_info('mcap', path.name, topics, counts, t_lo, t_hi, _RECOVERED)
        if tail_from is not None:
            f.truncate(tail_from)
            f.seek(tail_from)
            last = chunks[-1] if chunks else None
            if last is not None and not last.index and last.msgs:
                for cid, lst in last.msgs.items():
                    last.index[cid] = f.tell()
                    f.write(mcap.message_index_record(cid, lst))
                last.index_end = f.tell()
            write_summary(
                f,
                [schemas[k] for k in sorted(schemas)],
                [channels[k] for k in sorted(channels)],
                [_chunk_index(ch) for ch in chunks],
                {cid: counts_by_cid.get(cid, 0) for cid in sorted(channels)},
                *((t_lo, t_hi) if counts_by_cid else (_MAX_TS, 0)),
                dump_yaml(meta).strip(),
            )
        repaired = tail_from is not None
    return {'meta': meta, 'counts': counts, 'repaired': repaired}


def _chunk_index(ch: _Chunk) -> ChunkIndex:
    return ChunkIndex(
        ch.t0,
        ch.t1,
        ch.start,
        ch.end - ch.start,
        dict(ch.index),
        (ch.index_end - ch.end) if ch.index else 0,
        ch.compression,
        ch.comp_size,
        ch.unc_size,
    )


def _reindex_sqlite(path: Path) -> dict:
    try:
        conn = sqlite3.connect(f'file:{path}', uri=True)  # rolls back an uncommitted transaction
        rows = conn.execute(
            'SELECT id, name, type, offered_qos_profiles, type_description_hash '
            'FROM topics ORDER BY id'
        ).fetchall()
        stats = conn.execute(
            'SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) '
            'FROM messages GROUP BY topic_id'
        ).fetchall()
        has_meta = conn.execute('SELECT COUNT(*) FROM metadata').fetchone()[0]
    except sqlite3.DatabaseError as err:
        msg = f'{path}: not a readable rosbag2 sqlite3 file: {err}'
        raise BagRepairError(msg) from err
    by_id = {r[0]: r for r in stats}
    topics = [
        {'name': r[1], 'type': r[2], 'qos': parse_qos(r[3] or '[]'), 'hash': r[4]} for r in rows
    ]
    counts = {r[1]: (by_id[r[0]][1] if r[0] in by_id else 0) for r in rows}
    t_lo = min((s[2] for s in stats), default=0)
    t_hi = max((s[3] for s in stats), default=0)
    meta = bag_info('sqlite3', path.name, topics, counts, t_lo, t_hi, _RECOVERED)
    if not has_meta:
        conn.execute(
            'INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
            (VERSION, dump_yaml(meta).strip()),
        )
        conn.commit()
    conn.close()
    return {'meta': meta, 'counts': counts, 'repaired': not has_meta}


def reindex(path: str | Path) -> dict[str, int]:
    """Repair the bag folder ``path`` after its writer died and (re)write its ``metadata.yaml``.

    Works on complete bags too (then only ``metadata.yaml`` is rewritten from the storage file).

    Returns:
        Messages recovered per topic.

    Raises:
        BagRepairError: no single ``.mcap`` or ``.db3`` file in the folder, or it is not one.
    """
    path = Path(path)
    files = sorted(path.glob('*.mcap')) + sorted(path.glob('*.db3'))
    if len(files) != 1:
        msg = f'{path}: expected one .mcap or .db3 file, found {len(files)}'
        raise BagRepairError(msg)
    storage_file = files[0]
    result = (
        _reindex_mcap(storage_file)
        if storage_file.suffix == '.mcap'
        else _reindex_sqlite(storage_file)
    )
    write_metadata(path, result['meta'])
    return result['counts']
