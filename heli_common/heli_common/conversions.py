"""Message <-> NumPy conversion shared by the nodes (needs the message packages, not rclpy)."""
from __future__ import annotations

import math

import numpy as np
from sensor_msgs.msg import JointState

__all__ = ['JOINT_NAMES', 'MalformedMessage', 'stamp_to_ns', 'ns_to_stamp', 'joint_state',
           'joint_state_arrays']

JOINT_NAMES = ('pitch', 'yaw')


class MalformedMessage(ValueError):
    """A message that cannot be used: wrong names, short arrays, non-finite values."""


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int, stamp) -> None:
    """Write integer nanoseconds into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def joint_state(ns: int, position, velocity=None, frame_id: str = '') -> JointState:
    """A JointState named ``[pitch, yaw]`` stamped ``ns`` (positions rad, velocities rad/s)."""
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
    order = [names.index(j) for j in JOINT_NAMES]
    pos = np.array([msg.position[i] for i in order], dtype=float)
    if not np.all(np.isfinite(pos)):
        raise MalformedMessage(f'non-finite position {pos.tolist()}')
    vel = None
    if need_velocity:
        if len(msg.velocity) != len(names):
            raise MalformedMessage(f'{len(names)} names but {len(msg.velocity)} velocities')
        vel = np.array([msg.velocity[i] for i in order], dtype=float)
        if not np.all(np.isfinite(vel)):
            raise MalformedMessage(f'non-finite velocity {vel.tolist()}')
    return pos, vel


def finite(*values: float) -> bool:
    """True if every value is a finite float."""
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)
