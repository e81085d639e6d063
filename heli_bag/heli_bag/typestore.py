"""The one typestore of heli-ftc bags (pure: rosbags' typesys, no rclpy).

* :func:`heli_typestore`: ROS 2 Jazzy's standard types plus heli_interfaces, registered from
  their ``.msg`` text as installed in ``share/heli_interfaces/msg/*.msg`` (or, in a source
  checkout, from ``heli_interfaces/msg/``). The writer embeds each definition and its RIHS01
  type hash from it, so any rosbags reader (or ``ros2 bag``) decodes the bag without our
  packages.
* :func:`bag_typestore`: what a bag is decoded with: the bag's own embedded definitions first,
  :func:`heli_typestore` as the fallback (bags written without definitions).
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from rosbags.interfaces import MessageDefinitionFormat, Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = [
    'INTERFACES_PACKAGE',
    'interfaces_msg_dir',
    'interface_definitions',
    'heli_typestore',
    'bag_typestore',
]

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


def _type_refs(fielddef) -> list[str]:
    """Names of the message types used by the fields
    of a rosbags ``(consts, fields)`` definition."""
    out = []
    for _, desc in fielddef[1]:
        while desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            desc = desc[1][0]
        if desc[0] == Nodetype.NAME:
            out.append(desc[1])
    return out


def _fallback_store():
    try:
        return heli_typestore()
    except Exception:  # noqa: BLE001 - heli_interfaces .msg not found: standard types only
        return get_typestore(Stores.ROS2_JAZZY)


def bag_typestore(connections, needed):
    """A typestore of the types ``needed`` and of those they use, nothing else.

    Definitions embedded in the bag (of ``connections``) come first; what they lack comes from
    heli_interfaces' own ``.msg`` text and ROS 2 Jazzy's standard types (built only then), so
    bags written by a real ``ros2 bag record`` read the same way.
    """
    typs: dict = {}
    for c in connections:
        if c.msgdef.format == MessageDefinitionFormat.MSG and c.msgdef.data:
            try:
                typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            except Exception:  # noqa: BLE001 - fall back to our own definitions below
                pass
    fallback = None
    out: dict = {}
    todo = list(needed)
    while todo:
        name = todo.pop()
        if name in out:
            continue
        fdef = typs.get(name)
        if fdef is None:
            fallback = fallback or _fallback_store()
            fdef = fallback.fielddefs.get(name)
            if fdef is None:
                continue
        out[name] = fdef
        todo.extend(_type_refs(fdef))
    store = get_typestore(Stores.EMPTY)
    store.register(out)
    return store
