"""The injector's three relays, pure (no rclpy): a decoded message and the active faults in,
what to publish out (SPEC sections 2, 4).

The node (:mod:`.injector_node`) takes the loop's topics serialized and decodes them with
:mod:`heli_common.wire.cdr`; these functions return the serialized message to publish, or why
the input is dropped. Every fault is evaluated at the **stamp of the message** (never the wall
clock), so lockstep runs are deterministic; nothing is buffered here (the one hold, of voltage
commands during a damping change, is :meth:`heli_fault_injector.core.InjectorCore.hold`).

* :func:`joint_states`: ``/heli/joint_states`` -> ``/heli/measured_joint_states``, the sensor
  faults on the angles (velocity and effort, if any, passed on unchanged); a dropout fault
  loses the measurement, and may re-send the last motor voltages with its stamp instead;
* :func:`imu`: ``/heli/imu_raw`` -> ``/heli/imu``, the IMU faults on the gyro rates ``[q, r]``
  (``p``, orientation and accelerometer unchanged);
* :func:`voltages`: ``/heli/voltage_cmd`` -> ``/heli/motor_voltages``, the actuator faults
  (not saturated: the sim saturates what it applies).

Without a fault of the topic's target the input's own bytes are relayed (for the joint states,
when they are already in the sim's layout: ``[pitch, yaw]``, positions only). The fault models
and their composition order are in :mod:`heli_fault_injector.faults`.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

from heli_common.contract.graph import JOINT_NAMES
from heli_common.wire.cdr import (
    ImuData,
    JointStateData,
    MotorVoltagesData,
    encode_imu,
    encode_joint_state,
    encode_motor_voltages,
)
from heli_common.wire.conversions import finite
from heli_fault_injector.faults import FaultSet

__all__ = [
    'Measured',
    'joint_states',
    'imu_refusal',
    'imu',
    'voltage_refusal',
    'voltages',
]


class Measured(NamedTuple):
    """What one ``/heli/joint_states`` sample becomes."""

    #: to publish on ``/heli/measured_joint_states``; None: a dropout fault lost the sample
    data: bytes | None
    #: on a dropout, the last motor voltages with the sample's stamp and frame (zero-order
    #: hold, ``dropout_hold_last_command``) to relay as a voltage command; else None
    hold: MotorVoltagesData | None = None


def joint_states(
    data: bytes,
    msg: JointStateData,
    position: Sequence[float],
    velocity: Sequence[float] | None,
    faults: FaultSet,
    last_command: MotorVoltagesData | None = None,
) -> Measured:
    """The measurement relayed for one sample of ``/heli/joint_states``.

    Args:
        data: the sample as it came (serialized).
        msg: ``data`` decoded (:func:`heli_common.wire.cdr.decode_joint_state`).
        position: shape (2,), ``[theta, psi]`` of ``msg`` in that order, rad (checked finite).
        velocity: shape (2,) in the same order, rad/s, or None when ``msg`` has none.
        faults: the injector's faults (the sensor ones act, at ``msg``'s stamp).
        last_command: the last motor voltages relayed, to re-send on a dropout (None: nothing
            is re-sent; also when ``dropout_hold_last_command`` is off).

    Returns:
        ``data`` itself without a sensor fault if the sample is in the sim's layout; otherwise
        the sample re-encoded with the faulty angles (``[pitch, yaw]`` order, velocity and
        effort kept); on a dropout no data and the zero-order hold of ``last_command``.
    """
    if not faults.has_target('sensor'):
        if msg.name == JOINT_NAMES and not msg.velocity and not msg.effort:
            return Measured(data)  # the bytes it would be encoded to
        y = position
    else:
        y = faults.measure_floats(msg.stamp_ns / 1e9, float(position[0]), float(position[1]))
    if y is None:  # a dropout fault lost this measurement
        if last_command is None:
            return Measured(None)
        return Measured(None, last_command._replace(stamp_ns=msg.stamp_ns, frame_id=msg.frame_id))
    vel = () if velocity is None else (float(velocity[0]), float(velocity[1]))
    effort = ()
    if len(msg.effort) == len(msg.name):
        effort = tuple(float(msg.effort[msg.name.index(j)]) for j in JOINT_NAMES)
    return Measured(
        encode_joint_state(
            msg.stamp_ns, JOINT_NAMES, (float(y[0]), float(y[1])), vel, effort, msg.frame_id
        )
    )


def imu_refusal(msg: ImuData) -> str | None:
    """Why an IMU sample is not relayed (non-finite gyro rates), None if it is."""
    if finite(*msg.angular_velocity):
        return None
    return 'non-finite gyro rates'


def imu(data: bytes, msg: ImuData, faults: FaultSet) -> bytes:
    """The ``/heli/imu`` message for one ``/heli/imu_raw`` sample: ``data`` itself without an
    IMU fault, else ``msg`` with the IMU faults active at its stamp on ``[q, r]``."""
    if not faults.has_target('imu'):
        return data
    g = faults.measure_imu(msg.stamp_ns / 1e9, list(msg.angular_velocity))
    return encode_imu(
        msg.stamp_ns,
        msg.frame_id,
        msg.orientation,
        msg.orientation_covariance,
        (msg.angular_velocity[0], float(g[1]), float(g[2])),
        msg.angular_velocity_covariance,
        msg.linear_acceleration,
        msg.linear_acceleration_covariance,
    )


def voltage_refusal(msg: MotorVoltagesData) -> str | None:
    """Why a voltage command is not relayed (non-finite voltages), None if it is."""
    if finite(msg.pitch, msg.yaw):
        return None
    return f'non-finite voltages [{msg.pitch}, {msg.yaw}]'


def voltages(
    data: bytes, msg: MotorVoltagesData, faults: FaultSet
) -> tuple[MotorVoltagesData, bytes]:
    """The motor voltages for one ``/heli/voltage_cmd`` command, decoded and serialized: ``msg``
    and ``data`` as they came without an actuator fault, else the actuator faults active at its
    stamp applied (``u_f``, V)."""
    if not faults.has_target('actuator'):
        return msg, data
    u = faults.actuate_floats(msg.stamp_ns / 1e9, float(msg.pitch), float(msg.yaw))
    out = msg._replace(pitch=u[0], yaw=u[1])
    return out, encode_motor_voltages(out.stamp_ns, out.pitch, out.yaw, out.frame_id)
