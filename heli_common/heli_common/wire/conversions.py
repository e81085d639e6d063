"""Message <-> NumPy conversion shared by the nodes (no rclpy).

The readers take any object with a message's fields (a rosidl message, or the decoded tuples of
:mod:`heli_common.wire.cdr`), so the pure cores use them too; only :func:`joint_state`, which
builds a ``sensor_msgs/JointState``, imports the message package.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from heli_common.contract.errors import MalformedMessage
from heli_common.contract.graph import JOINT_NAMES

if TYPE_CHECKING:
    from sensor_msgs.msg import JointState

__all__ = ['stamp_to_ns', 'ns_to_stamp', 'joint_state', 'joint_state_arrays', 'finite']


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int, stamp) -> None:
    """Write integer nanoseconds into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def joint_state(ns: int, position, velocity=None, frame_id: str = '') -> JointState:
    """A JointState named ``[pitch, yaw]`` stamped ``ns`` (positions rad, velocities rad/s)."""
    from sensor_msgs.msg import JointState

    msg = JointState()
    ns_to_stamp(ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.name = list(JOINT_NAMES)
    msg.position = [float(position[0]), float(position[1])]
    if velocity is not None:
        msg.velocity = [float(velocity[0]), float(velocity[1])]
    return msg


def joint_state_arrays(msg: JointState, need_velocity: bool = False):
    """Positions (and velocities) of a ``[pitch, yaw]`` JointState as arrays in that order.

    Joints may come in any order; names must be exactly pitch and yaw.

    Raises:
        MalformedMessage: missing joints, short arrays, or non-finite values.
    """
    names = list(msg.name)
    if sorted(names) != sorted(JOINT_NAMES):
        raise MalformedMessage(f'joint names must be {list(JOINT_NAMES)}, got {names}')
    if len(msg.position) != len(names):
        raise MalformedMessage(f'{len(names)} names but {len(msg.position)} positions')
    # plain floats and math.isfinite: this runs twice per lockstep step, NumPy calls cost more
    i, j = (0, 1) if names[0] == JOINT_NAMES[0] else (1, 0)
    p0, p1 = float(msg.position[i]), float(msg.position[j])
    if not (math.isfinite(p0) and math.isfinite(p1)):
        raise MalformedMessage(f'non-finite position {[p0, p1]}')
    vel = None
    if need_velocity:
        if len(msg.velocity) != len(names):
            raise MalformedMessage(f'{len(names)} names but {len(msg.velocity)} velocities')
        v0, v1 = float(msg.velocity[i]), float(msg.velocity[j])
        if not (math.isfinite(v0) and math.isfinite(v1)):
            raise MalformedMessage(f'non-finite velocity {[v0, v1]}')
        vel = np.array((v0, v1))
    return np.array((p0, p1)), vel


def finite(*values: float) -> bool:
    """True if every value is a finite float."""
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)
