"""The typestore a bag is decoded with: the bag's own definitions first, ours as the fallback."""

from __future__ import annotations

from rosbags.interfaces import MessageDefinitionFormat, Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from heli_record.types import heli_typestore

__all__ = ['bag_typestore']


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
