"""The one error root of heli_bag (pure: no imports).

Every error about a bag (writing, reading, playing, scoring, repairing) is a :class:`BagError`,
and its message names the bag folder or file first, so ``except BagError`` is enough for a
caller that reports "this bag is unusable" and carries on. The subclasses say what went wrong:

* :class:`BagWriteError`: a bag cannot be written (folder exists, unknown topic, closed);
* :class:`BagReadError`: a bag cannot be read or played (missing, not rosbag2, unreadable);
* :class:`BagCorruptError`: a :class:`BagReadError` whose storage file is truncated or corrupt;
* :class:`McapError`: a :class:`BagCorruptError` whose MCAP records contradict each other;
* :class:`BagRepairError`: a bag folder that :func:`heli_bag.reindex.reindex` cannot repair;
* :class:`BagContentError`: a readable bag without what the caller needs (a topic, aligned
  stamps); also a ``ValueError``.
"""

from __future__ import annotations

__all__ = [
    'why',
    'BagError',
    'BagWriteError',
    'BagReadError',
    'BagCorruptError',
    'McapError',
    'BagRepairError',
    'BagContentError',
]


class BagError(Exception):
    """A bag that cannot be written, read, played, scored or repaired (the root)."""


class BagWriteError(BagError):
    """A bag that cannot be written: the folder exists, a topic unknown or added twice, closed."""


class BagReadError(BagError):
    """A bag that cannot be read or played: missing, not a rosbag2 folder, unreadable."""


class BagCorruptError(BagReadError):
    """A bag whose storage file is truncated or corrupt (found while reading it)."""


class McapError(BagCorruptError):
    """An MCAP file whose records contradict each other (an index past its chunk, ...)."""


class BagRepairError(BagError):
    """A bag folder that cannot be reindexed (no storage file, not MCAP/sqlite3, bad header)."""


class BagContentError(BagError, ValueError):
    """A readable bag without what the caller needs: a topic, messages, aligned stamps."""


def why(err: BaseException) -> str:
    """The first line of an exception's message (its type's name if it has none)."""
    return (str(err).strip() or type(err).__name__).splitlines()[0]
