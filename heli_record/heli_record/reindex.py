"""Repairing a rosbag2 folder after its writer died (pure: no rclpy).

:func:`reindex` rebuilds a bag whose writer died (``kill -9``, power cut of the process): for
MCAP it drops the incomplete tail, re-creates the message index of the last complete chunk if
it was cut, appends the summary section and footer (record layout: :mod:`heli_record.mcap`);
for sqlite3 it lets SQLite roll back the uncommitted transaction. In both cases it writes
``metadata.yaml`` afresh from the storage file, so ``rosbags`` readers and ``ros2 bag info``
open the bag again. Everything flushed before the crash (:meth:`heli_record.bag.BagSink.flush`,
by default up to the last second) is recovered.

The MCAP writer internals used (``McapWriter.close``, ``PendingChunk``) are those of rosbags
0.11 (pinned in requirements.txt).
"""

from __future__ import annotations

import sqlite3
from binascii import crc32
from collections import defaultdict
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.rosbag2.storage_mcap import (
    DECOMPRESSORS,
    Channel,
    McapWriter,
    PendingChunk,
    Schema,
    write_record,
    write_uint16,
    write_uint32,
    write_uint64,
)
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

from heli_record import mcap
from heli_record.mcap import Op

__all__ = ['BagRepairError', 'reindex']

_MAX_TS = 2**63 - 1


class BagRepairError(RuntimeError):
    """A bag folder that cannot be reindexed (no storage file, not MCAP/sqlite3, bad header)."""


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


def _definition(op: int, body, schemas: dict, channels: dict) -> bool:
    """Keep a schema or channel record (by id); False for other records."""
    if op == Op.SCHEMA:
        s = mcap.parse_schema(body)
        schemas[s.id] = s
    elif op == Op.CHANNEL:
        c = mcap.parse_channel(body, schemas)
        channels[c.id] = c
    else:
        return False
    return True


def _scan_inner(data: bytes, chunk: _Chunk, schemas: dict, channels: dict) -> None:
    for op, body, pos in mcap.records(data):
        if _definition(op, body, schemas, channels):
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


def _metadata(
    storage_id: str, file_name: str, topics: list[dict], counts: dict[str, int], t0: int, t1: int
) -> dict:
    total = sum(counts.values())
    start = t0 if total else 0
    duration = max(0, t1 - t0) if total else 0
    return {
        'rosbag2_bagfile_information': {
            'version': 9,
            'storage_identifier': storage_id,
            'relative_file_paths': [file_name],
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': t['name'],
                        'type': t['type'],
                        'serialization_format': 'cdr',
                        'offered_qos_profiles': dump_qos_v9(t['qos']),
                        'type_description_hash': t['hash'],
                    },
                    'message_count': counts.get(t['name'], 0),
                }
                for t in topics
            ],
            'compression_format': '',
            'compression_mode': '',
            'files': [
                {
                    'path': file_name,
                    'starting_time': {'nanoseconds_since_epoch': start},
                    'duration': {'nanoseconds': duration},
                    'message_count': total,
                }
            ],
            'custom_data': {'recovered_by': 'heli_record --reindex'},
            'ros_distro': 'rosbags',
        }
    }


def _dump_yaml(doc) -> str:
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    bio = BytesIO()
    yaml.dump(doc, bio)
    return bio.getvalue().decode()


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
                try:
                    data = DECOMPRESSORS[head.compression](bytes(body[o : o + csize]), unc)
                except Exception:  # noqa: BLE001 - a damaged chunk ends the usable part
                    break
                if len(data) != unc or (head.crc and crc32(data) != head.crc):
                    break
                ch = _Chunk(pos, end, head.start_time, head.end_time, unc, head.compression, csize)
                _scan_inner(data, ch, schemas, channels)
                chunks.append(ch)
            elif op == Op.MESSAGE_INDEX:
                if chunks:
                    chunks[-1].index[mcap.message_index_channel(body)] = pos
                    chunks[-1].index_end = end
            else:
                _definition(op, body, schemas, channels)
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
        meta = _metadata('mcap', path.name, topics, counts, t_lo, t_hi)
        if tail_from is not None:
            f.truncate(tail_from)
            f.seek(tail_from)
            last = chunks[-1] if chunks else None
            if last is not None and not last.index and last.msgs:
                for cid, lst in last.msgs.items():
                    last.index[cid] = f.tell()
                    rec = BytesIO()
                    write_uint16(rec, cid)
                    write_uint32(rec, len(lst) * 16)
                    for ts, off in lst:
                        write_uint64(rec, ts)
                        write_uint64(rec, off)
                    write_record(f, Op.MESSAGE_INDEX, rec)
                last.index_end = f.tell()
            w = McapWriter.__new__(McapWriter)
            w.path, w.bio = path, f
            w.schemas = [schemas[k] for k in sorted(schemas)]
            w.channels = [channels[k] for k in sorted(channels)]
            w.chunks = [_chunk_index(ch) for ch in chunks]
            w.chunk = PendingChunk(_MAX_TS, 0, BytesIO(), defaultdict(list))
            w.compression, w.compressor = '', (lambda x: x)
            w.message_start_time, w.message_end_time = (
                (t_lo, t_hi) if counts_by_cid else (_MAX_TS, 0)
            )
            w.channel_stats = {cid: counts_by_cid.get(cid, 0) for cid in sorted(channels)}
            text = _dump_yaml(meta['rosbag2_bagfile_information']).strip()
            McapWriter.close(w, 9, text)  # writes summary + footer and closes f
        repaired = tail_from is not None
    return {'meta': meta, 'counts': counts, 'repaired': repaired}


def _chunk_index(ch: _Chunk) -> BytesIO:
    rec = BytesIO()
    write_uint64(rec, ch.t0)
    write_uint64(rec, ch.t1)
    write_uint64(rec, ch.start)
    write_uint64(rec, ch.end - ch.start)
    offsets = sorted(ch.index.items(), key=lambda kv: kv[1])
    write_uint32(rec, len(offsets) * 10)
    for cid, off in offsets:
        write_uint16(rec, cid)
        write_uint64(rec, off)
    write_uint64(rec, (ch.index_end - ch.end) if ch.index else 0)
    comp = ch.compression.encode()
    write_uint32(rec, len(comp))
    rec.write(comp)
    write_uint64(rec, ch.comp_size)
    write_uint64(rec, ch.unc_size)
    return rec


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
    meta = _metadata('sqlite3', path.name, topics, counts, t_lo, t_hi)
    if not has_meta:
        conn.execute(
            'INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
            (9, _dump_yaml(meta['rosbag2_bagfile_information']).strip()),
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
    tmp = path / 'metadata.yaml.tmp'
    tmp.write_text(_dump_yaml(result['meta']))
    tmp.replace(path / 'metadata.yaml')
    return result['counts']
