"""The 2-DOF helicopter rig as solid parts, posed by its angles (pure, no rclpy, no NumPy).

Frames: ``world`` has z up, the yaw axis on z through the origin. The body frame is the world
frame turned by yaw ψ about z, then by pitch θ about the turned y axis so that a positive θ
lifts the front (the pitch rotor at +x): ``R = Rz(ψ) · Ry(−θ)``, and the front rotor of a rig at
``θ = 0, ψ = 0`` sits on +x. Sizes are those of the Quanser rig, roughly (m).

:func:`rig_parts` gives the base, the two arm halves, the body at the pivot and the two rotors,
each as a :class:`Part` (shape, position, orientation quaternion, scale, colour), for
``visualization_msgs/Marker`` (``heli_dashboard.dashboard_node``) or any other drawing.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ['Part', 'PIVOT_HEIGHT', 'ARM_HALF', 'rig_parts', 'quat_mul', 'rotate']

#: height of the pitch pivot above the floor, m
PIVOT_HEIGHT = 0.36
#: distance from the pivot to each rotor, m
ARM_HALF = 0.24
_ROTOR_R = 0.1
_BASE_R = 0.09


class Part(NamedTuple):
    """One solid: ``shape`` ``cylinder`` (axis on its z) or ``cube``; quaternion (x, y, z, w)."""

    name: str
    shape: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    color: tuple[float, float, float, float]


def quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product ``a ⊗ b`` of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _axis(ax: float, ay: float, az: float, angle: float) -> tuple[float, float, float, float]:
    s = math.sin(angle / 2)
    return (ax * s, ay * s, az * s, math.cos(angle / 2))


def rotate(q, v) -> tuple[float, float, float]:
    """Vector ``v`` turned by the unit quaternion ``q``."""
    x, y, z, w = quat_mul(quat_mul(q, (v[0], v[1], v[2], 0.0)), (-q[0], -q[1], -q[2], q[3]))
    return (x, y, z)


def body_orientation(pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """``Rz(ψ) · Ry(−θ)`` as a quaternion (x, y, z, w)."""
    return quat_mul(_axis(0.0, 0.0, 1.0, yaw), _axis(0.0, 1.0, 0.0, -pitch))


def rig_parts(
    pitch: float, yaw: float, *, ghost: bool = False, with_base: bool = True
) -> list[Part]:
    """The rig posed at ``pitch`` θ and ``yaw`` ψ (rad).

    Args:
        pitch: θ, rad (positive: front up).
        yaw: ψ, rad (positive: counter-clockwise seen from above).
        ghost: the translucent grey look of the reference pose.
        with_base: include the fixed base (the ghost leaves it out).

    Returns:
        ``[base], arm_front, arm_back, body, rotor_pitch, rotor_yaw``.
    """
    q = body_orientation(pitch, yaw)
    pivot = (0.0, 0.0, PIVOT_HEIGHT)

    def at(v):
        r = rotate(q, v)
        return (pivot[0] + r[0], pivot[1] + r[1], pivot[2] + r[2])

    along_x = quat_mul(q, _axis(0.0, 1.0, 0.0, math.pi / 2))  # a cylinder's z on body x
    along_y = quat_mul(q, _axis(1.0, 0.0, 0.0, math.pi / 2))  # a cylinder's z on body y
    if ghost:
        arm = rotor_p = rotor_y = body = (0.6, 0.6, 0.6, 0.35)
    else:
        arm, body = (0.75, 0.75, 0.78, 1.0), (0.2, 0.2, 0.25, 1.0)
        rotor_p, rotor_y = (0.85, 0.25, 0.2, 0.9), (0.2, 0.45, 0.85, 0.9)
    parts = []
    if with_base:
        parts.append(
            Part(
                'base',
                'cylinder',
                (0.0, 0.0, PIVOT_HEIGHT / 2),
                (0.0, 0.0, 0.0, 1.0),
                (2 * _BASE_R * 0.4, 2 * _BASE_R * 0.4, PIVOT_HEIGHT),
                (0.35, 0.35, 0.38, 1.0),
            )
        )
    parts += [
        Part(
            'arm_front', 'cylinder', at((ARM_HALF / 2, 0, 0)), along_x, (0.02, 0.02, ARM_HALF), arm
        ),
        Part(
            'arm_back', 'cylinder', at((-ARM_HALF / 2, 0, 0)), along_x, (0.02, 0.02, ARM_HALF), arm
        ),
        Part('body', 'cube', pivot, q, (0.08, 0.06, 0.06), body),
        Part(
            'rotor_pitch',
            'cylinder',
            at((ARM_HALF, 0, 0.03)),
            q,
            (2 * _ROTOR_R, 2 * _ROTOR_R, 0.01),
            rotor_p,
        ),
        Part(
            'rotor_yaw',
            'cylinder',
            at((-ARM_HALF, 0.03, 0)),
            along_y,
            (2 * _ROTOR_R * 0.8, 2 * _ROTOR_R * 0.8, 0.01),
            rotor_y,
        ),
    ]
    return parts
