"""The few, variable-length messages of a bag as documents: faults and FDI states."""

from __future__ import annotations

from heli_common.contract import graph

__all__ = ['fault_rows', 'fdi_messages']


def _stamp_ns(m) -> int:
    return int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)


def fault_rows(raws: list[bytes], store) -> list[dict]:
    """Faults in order of first appearance, with the stamp of the first FaultState listing each."""
    seen: dict[int, dict] = {}
    msgs = [store.deserialize_cdr(raw, graph.FAULT_STATE) for raw in raws]
    msgs.sort(key=lambda m: (int(m.header.stamp.sec), int(m.header.stamp.nanosec)))
    for m in msgs:
        stamp = _stamp_ns(m)
        for f in m.faults:
            d = f.description
            entry = seen.setdefault(
                int(f.id),
                {
                    'id': int(f.id),
                    'target': d.target,
                    'model': d.model,
                    'magnitude': [float(x) for x in d.magnitude],
                    'start': float(d.start),
                    'duration': float(d.duration),
                    'seed': int(d.seed),
                    'listed_ns': stamp,
                    'active_ns': None,
                },
            )
            if f.active and entry['active_ns'] is None:
                entry['active_ns'] = stamp
    return list(seen.values())


def fdi_messages(raws: list[bytes], store) -> list:
    """The decoded ``/heli/fdi_state`` messages (FdiState) in stamp order (stable)."""
    msgs = [store.deserialize_cdr(raw, graph.FDI_STATE) for raw in raws]
    msgs.sort(key=lambda m: m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
    return msgs
