"""The rosbags typestore of heli-ftc bags: ROS 2 Jazzy's standard types plus heli_interfaces.

Pure module (no rclpy). The heli_interfaces types are registered from their ``.msg`` text as
installed in ``share/heli_interfaces/msg/*.msg`` (or, in a source checkout, from
``heli_interfaces/msg/``), so the writer embeds each definition and its RIHS01 type hash and
any rosbags reader (or ``ros2 bag``) decodes the bag without our packages.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ['INTERFACES_PACKAGE', 'interfaces_msg_dir', 'interface_definitions', 'heli_typestore']

INTERFACES_PACKAGE = 'heli_interfaces'


def interfaces_msg_dir() -> Path:
    """Folder holding the heli_interfaces ``.msg`` files.

    Searched in order: every prefix of ``AMENT_PREFIX_PATH`` (``share/heli_interfaces/msg``),
    then the source tree next to this package.

    Raises:
        FileNotFoundError: no folder found (workspace neither built nor checked out).
    """
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidate = Path(prefix) / 'share' / INTERFACES_PACKAGE / 'msg'
            if candidate.is_dir():
                return candidate
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / INTERFACES_PACKAGE / 'msg'
        if candidate.is_dir() and any(candidate.glob('*.msg')):
            return candidate
    msg = (
        f'{INTERFACES_PACKAGE}/msg/*.msg not found on AMENT_PREFIX_PATH or in the source tree '
        '(run `make setup` and `source ./env.sh`)'
    )
    raise FileNotFoundError(msg)


def interface_definitions(msg_dir: str | os.PathLike | None = None) -> dict[str, str]:
    """``{'heli_interfaces/msg/Name': msg text}`` for every ``.msg`` file of heli_interfaces."""
    folder = Path(msg_dir) if msg_dir is not None else interfaces_msg_dir()
    return {
        f'{INTERFACES_PACKAGE}/msg/{p.stem}': p.read_text() for p in sorted(folder.glob('*.msg'))
    }


@lru_cache(maxsize=4)
def _cached(msg_dir: str | None):
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name, text in interface_definitions(msg_dir).items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def heli_typestore(msg_dir: str | os.PathLike | None = None):
    """A ``Stores.ROS2_JAZZY`` typestore with the heli_interfaces messages registered.

    Nested types (``Fault``, ``FaultDescription``) are registered too, so
    ``typestore.generate_msgdef`` yields complete definitions for the writer.
    The result is cached per folder; treat it as read-only.
    """
    return _cached(None if msg_dir is None else str(msg_dir))
