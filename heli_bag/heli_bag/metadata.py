"""rosbag2's ``metadata.yaml`` (version 9, the one Jazzy writes) and its QoS lists (pure).

The layout is rosbag2's (``rosbag2_storage/yaml.hpp``): a ``rosbag2_bagfile_information``
mapping with the storage, the file list, times, counts and, per topic, its metadata (QoS
profiles as a list of mappings with lower-case policy names, the RIHS01 type hash). The same
text, without the top key, goes into the storage file (the MCAP ``rosbag2`` metadata record, the
sqlite3 ``metadata`` table), as ``ros2 bag`` does.
"""

from __future__ import annotations

from io import StringIO
from pathlib import Path
from typing import Sequence

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from ruamel.yaml import YAML

__all__ = ['VERSION', 'dump_qos', 'parse_qos', 'bag_info', 'dump_yaml', 'write_metadata']

#: the metadata version written (rosbag2 in Jazzy)
VERSION = 9


def dump_qos(profiles: Sequence[Qos]) -> list[dict]:
    """QoS profiles as version 9 writes them (policy names in lower case)."""
    return [
        {
            'history': q.history.name.lower(),
            'depth': q.depth,
            'reliability': q.reliability.name.lower(),
            'durability': q.durability.name.lower(),
            'deadline': {'sec': q.deadline.sec, 'nsec': q.deadline.nsec},
            'lifespan': {'sec': q.lifespan.sec, 'nsec': q.lifespan.nsec},
            'liveliness': q.liveliness.name.lower(),
            'liveliness_lease_duration': {
                'sec': q.liveliness_lease_duration.sec,
                'nsec': q.liveliness_lease_duration.nsec,
            },
            'avoid_ros_namespace_conventions': q.avoid_ros_namespace_conventions,
        }
        for q in profiles
    ]


def _policy(enum, value):
    try:
        return enum(value) if isinstance(value, int) else enum.__members__[str(value).upper()]
    except (KeyError, ValueError):
        return enum.UNKNOWN


def _time(d: dict) -> QosTime:
    return QosTime(int(d['sec']), int(d['nsec']))


def parse_qos(profiles: list[dict] | str) -> list[Qos]:
    """QoS profiles from their version 8 (YAML text) or version 9 (list) form."""
    if not profiles:
        return []
    items = YAML(typ='safe').load(profiles) if isinstance(profiles, str) else profiles
    return [
        Qos(
            _policy(QosHistory, d['history']),
            int(d['depth']),
            _policy(QosReliability, d['reliability']),
            _policy(QosDurability, d['durability']),
            _time(d['deadline']),
            _time(d['lifespan']),
            _policy(QosLiveliness, d['liveliness']),
            _time(d['liveliness_lease_duration']),
            bool(d['avoid_ros_namespace_conventions']),
        )
        for d in items or ()
    ]


def bag_info(
    storage_id: str,
    file_name: str,
    topics: list[dict],
    counts: dict[str, int],
    t0: int,
    t1: int,
    custom_data: dict[str, str] | None = None,
) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of a one-file bag.

    ``topics``: ``{'name', 'type', 'qos' (list of Qos), 'hash'}`` each, in connection order;
    ``counts``: messages per topic; ``t0``, ``t1``: first and last bag timestamps, ns.
    """
    total = sum(counts.values())
    start = t0 if total else 0
    duration = max(0, t1 - t0) if total else 0
    return {
        'version': VERSION,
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
                    'offered_qos_profiles': dump_qos(t['qos']),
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
        'custom_data': custom_data or None,
        'ros_distro': 'jazzy',
    }


def dump_yaml(doc) -> str:
    """Block-style YAML text of ``doc`` (as rosbag2 and rosbags write metadata)."""
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(doc, out)
    return out.getvalue()


def write_metadata(folder: Path, info: dict) -> None:
    """Write ``folder/metadata.yaml`` for ``info`` (a :func:`bag_info`) atomically."""
    tmp = folder / 'metadata.yaml.tmp'
    tmp.write_text(dump_yaml({'rosbag2_bagfile_information': info}))
    tmp.replace(folder / 'metadata.yaml')
