"""QoS profiles of the loop topics, shared by the nodes (SPEC section 2).

* :data:`FRESHEST`: what a node of the loop reads its input with (the controller its
  measurements, the injector both relays, the sim its commands). Keep-last 1: a sample that a
  newer one overtook before the node got to it is replaced in the reader, so the node answers
  the newest input only, never a queue of old ones (realtime), and loses nothing in lockstep,
  where one sample is in flight at a time.
* :data:`DATA`: what the loop's writers offer. Reliable keep-last 200 (1 s at 200 Hz): a reader
  that falls behind for a moment (heli_record on a busy machine) still gets every sample.
* :data:`LATCHED`: state and counters, reliable transient-local depth 1 (late joiners get the
  latest).
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['FRESHEST', 'DATA', 'LATCHED']

FRESHEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE)
DATA = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                  reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
