"""rclpy QoS profiles of the graph's QoS data (:mod:`heli_common.contract.graph`, SPEC section 2).

:func:`profile` turns a :class:`~heli_common.contract.graph.QosSpec` into a ``QoSProfile``;
:data:`FRESHEST`, :data:`DATA`, :data:`LATCHED`, :data:`LOGGED` and :data:`EVENTS` are those of
the graph's named specs (what each is for: :mod:`heli_common.contract.graph`).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from heli_common.contract import graph

__all__ = ['profile', 'FRESHEST', 'DATA', 'LATCHED', 'LOGGED', 'EVENTS']

_RELIABILITY = {
    'reliable': ReliabilityPolicy.RELIABLE,
    'best_effort': ReliabilityPolicy.BEST_EFFORT,
}
_DURABILITY = {
    'volatile': DurabilityPolicy.VOLATILE,
    'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
}


def profile(spec: graph.QosSpec) -> QoSProfile:
    """The keep-last rclpy profile of ``spec``."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=_RELIABILITY[spec.reliability],
        durability=_DURABILITY[spec.durability],
    )


FRESHEST = profile(graph.FRESHEST)
DATA = profile(graph.DATA)
LATCHED = profile(graph.LATCHED)
LOGGED = profile(graph.LOGGED)
EVENTS = profile(graph.EVENTS)
