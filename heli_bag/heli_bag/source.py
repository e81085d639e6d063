"""The topics and messages of a rosbag2 bag, for playback (pure: rosbags' public Reader, no rclpy).

A bag folder (MCAP or sqlite3, any rosbag2 version rosbags reads) is opened with
``rosbags.rosbag2.Reader``; :class:`BagSource` lists its topics (:class:`Track`: name, type,
the QoS profiles its publishers offered, message count) and yields the stored CDR bytes of the
selected topics in bag-timestamp order, as rosbags merges them across chunks and files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Sequence

from rosbags.interfaces import Qos

from heli_bag.errors import BagContentError, BagCorruptError, BagReadError, why
from heli_bag.read import open_reader

__all__ = ['BagSource', 'Track', 'wall_offset']


@dataclass(frozen=True)
class Track:
    """One recorded topic.

    Attributes:
        topic: topic name.
        msgtype: ROS type name, ``pkg/msg/Name``.
        qos: the QoS profiles the recorded publishers offered (may be empty).
        count: messages in the bag.
    """

    topic: str
    msgtype: str
    qos: tuple[Qos, ...]
    count: int


class BagSource:
    """An open bag, restricted to some topics.

    Args:
        path: the bag folder (the one holding ``metadata.yaml``).
        topics: topics to play (default: all); each must be in the bag.
        exclude: topics to leave out (e.g. the bag's ``/clock`` when the player makes its own).

    Raises:
        BagReadError: the bag cannot be opened.
        BagContentError: a topic of ``topics`` is not in the bag (the message lists those that
            are; also a ValueError).
    """

    def __init__(
        self, path: str | Path, topics: Sequence[str] | None = None, exclude: Sequence[str] = ()
    ) -> None:
        self.path = Path(path)
        self.reader = open_reader(self.path)
        conns = list(self.reader.connections)
        present = sorted({c.topic for c in conns})
        missing = [t for t in (topics or ()) if t not in present]
        if missing:
            self.close()
            msg = (
                f'{self.path}: not in the bag: {", ".join(missing)} '
                f'(it has {", ".join(present) or "no topics"})'
            )
            raise BagContentError(msg)
        keep = set(topics) if topics else set(present)
        self.connections = [c for c in conns if c.topic in keep and c.topic not in exclude]
        tracks: dict[str, Track] = {}
        for c in self.connections:
            qos = tuple(getattr(c.ext, 'offered_qos_profiles', None) or ())
            old = tracks.get(c.topic)
            if old is not None and old.msgtype != c.msgtype:
                self.close()
                msg = f'{self.path}: {c.topic} has two types ({old.msgtype}, {c.msgtype})'
                raise BagReadError(msg)
            tracks[c.topic] = Track(
                c.topic,
                c.msgtype,
                (old.qos if old else ()) + qos,
                (old.count if old else 0) + int(c.msgcount),
            )
        self.tracks = [tracks[t] for t in sorted(tracks)]

    @property
    def start_ns(self) -> int:
        """Bag timestamp of the bag's first message, ns (the origin of the relative timing)."""
        return int(self.reader.start_time)

    @property
    def duration_ns(self) -> int:
        """Bag time from the first to the last message, ns (rosbag2's end time is exclusive)."""
        return max(0, int(self.reader.end_time) - 1 - int(self.reader.start_time))

    def messages(self) -> Iterator[tuple[str, int, bytes]]:
        """``(topic, bag timestamp ns, CDR bytes)`` of the selected topics in timestamp order.

        Raises:
            BagCorruptError: the bag turned out truncated or corrupt while reading (a
                BagReadError).
        """
        if not self.connections:
            return
        try:
            for conn, stamp, raw in self.reader.messages(connections=self.connections):
                yield conn.topic, int(stamp), bytes(raw)
        except Exception as err:  # noqa: BLE001 - corrupt data surfaces as many exception types
            msg = f'{self.path}: corrupt bag: {why(err)}'
            raise BagCorruptError(msg) from err

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:  # noqa: BLE001 - closing a half-open reader
            pass


def wall_offset(stamp_ns: int, origin_ns: int, rate: float) -> float:
    """Seconds after the start of a pass at which the message stamped ``stamp_ns`` is due.

    Args:
        stamp_ns: the message's bag timestamp, ns.
        origin_ns: the bag's first timestamp, ns.
        rate: playback speed factor (2 = twice as fast), > 0.
    """
    return (stamp_ns - origin_ns) * 1e-9 / rate
