"""Reading the messages of chosen topics of a rosbag2 folder into row sinks (pure).

:class:`BagReader` opens a bag with rosbags' public ``Reader`` (its connections: topic, type,
embedded definition, message count) and reads the chosen topics the fastest way the storage
allows: an indexed MCAP file with uncompressed chunks through its message indexes
(:mod:`heli_bag.read_mcap`), a sqlite3 file with SQL (:mod:`heli_bag.read_sqlite`), anything
else (unindexed or compressed MCAP, per-message compression) through ``Reader.messages``. The
messages of a topic reach its row sink (:mod:`heli_bag.read_mcap`) in the order they are stored.
"""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML

from heli_bag.errors import BagCorruptError, BagError, BagReadError, why
from heli_bag.read_mcap import mcap_index, read_mcap
from heli_bag.read_sqlite import read_sqlite, sqlite_topics

__all__ = ['BagReader', 'open_reader']


def open_reader(path: Path) -> Reader:
    """rosbags' public ``Reader`` on the bag folder ``path``, opened.

    Raises:
        BagReadError: no such folder, or not a bag rosbags can open.
    """
    if not path.exists():
        raise BagReadError(f'{path}: no such bag folder')
    try:
        reader = Reader(path)
        reader.open()
    except Exception as err:  # noqa: BLE001 - rosbags raises several kinds; all mean "unreadable"
        raise BagReadError(f'{path}: not a readable rosbag2 bag: {why(err)}') from err
    return reader


class BagReader:
    """An open bag folder, for reading some of its topics (a context manager).

    Attributes:
        path: the bag folder.
        connections: rosbags ``Connection`` of every topic (``topic``, ``msgtype``, ``msgdef``,
            ``msgcount``).

    Raises:
        BagReadError: missing, not a rosbag2 folder, or its metadata or storage unreadable.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.reader = open_reader(self.path)
        self.connections = list(self.reader.connections)

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:  # noqa: BLE001 - closing a half-open reader
            pass

    def count(self, topic: str) -> int:
        """Messages of ``topic`` in the bag (from its metadata)."""
        return sum(int(c.msgcount) for c in self.connections if c.topic == topic)

    def _files(self) -> list[Path] | None:
        """The storage files, if every one can be read directly (else None)."""
        if self.reader.compression_mode not in (None, '', 'none'):
            return None
        info = YAML(typ='safe').load((self.path / 'metadata.yaml').read_text())
        names = info['rosbag2_bagfile_information']['relative_file_paths']
        files = [self.path / Path(n).name for n in names]
        if not files or any(f.suffix not in ('.mcap', '.db3') for f in files):
            return None
        return files

    def read(self, wanted: dict[str, str], sinks: dict, counts: dict) -> None:
        """Hand the messages of the topics ``wanted`` (topic -> type; connections of another
        type are left out) to ``sinks`` (topic -> row sink); ``counts``: topic -> messages,
        updated.

        Raises:
            BagCorruptError: the bag turned out truncated or corrupt (a BagReadError).
        """
        try:
            files = self._files()
            plans = None if files is None else [self._plan(f, wanted) for f in files]
            if plans is None or any(p is None for p in plans):
                self._read_generic(wanted, sinks, counts)
                return
            for read, f, ids in plans:
                read(f, ids, sinks, counts)
        except BagError:
            raise
        except Exception as err:  # noqa: BLE001 - corrupt data surfaces as many exception types
            raise BagCorruptError(f'{self.path}: corrupt bag: {why(err)}') from err

    @staticmethod
    def _plan(f: Path, wanted: dict[str, str]):
        """``(reader function, file, {id: topic})`` for a file read directly, or None."""
        if f.suffix == '.db3':
            ids = {i: t for i, (t, typ) in sqlite_topics(f).items() if wanted.get(t) == typ}
            return read_sqlite, f, ids
        index = mcap_index(f)
        if index is None or not index.plain:
            return None
        ids = {c.id: c.topic for c in index.channels.values() if wanted.get(c.topic) == c.schema}

        def read(f, ids, sinks, counts, index=index):
            read_mcap(f, index, ids, sinks, counts)

        return read, f, ids

    def _read_generic(self, wanted: dict[str, str], sinks: dict, counts: dict) -> None:
        conns = [c for c in self.connections if wanted.get(c.topic) == c.msgtype]
        if not conns:
            return
        for conn, _, raw in self.reader.messages(connections=conns):
            sinks[conn.topic].add_raw(raw)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
