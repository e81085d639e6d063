"""sensor_msgs/Imu <-> :class:`heli_model.imu.ImuSample` (needs the message package, not rclpy).

The sim node fills one ``sensor_msgs/Imu`` per sample with :func:`sample_to_message` (on
``/heli/imu_raw``; the injector relays it to ``/heli/imu`` with the IMU faults); the FDI (node or
controller) reads it back with :func:`imu_arrays`. No orientation estimate is given
(``orientation_covariance[0] = -1``, the sensor_msgs convention): the IMU has no heading reference
(see :mod:`heli_model.imu`).
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import Imu

from heli_common.contract.errors import MalformedMessage
from heli_common.wire.cdr import encode_imu
from heli_common.wire.conversions import ns_to_stamp
from heli_model.imu import ImuModel, ImuSample

__all__ = ['IMU_FRAME', 'imu_message', 'imu_arrays', 'sample_to_message', 'sample_to_cdr']

#: frame_id of the IMU messages (body frame FRD, see :mod:`heli_model.imu`).
IMU_FRAME = 'heli_body_frd'


def imu_message(
    stamp_ns: int, sample: ImuSample, model: ImuModel | None = None, frame_id: str = IMU_FRAME
) -> Imu:
    """A sensor_msgs/Imu stamped ``stamp_ns`` holding ``sample`` (gyro rad/s, accel m/s²).

    Args:
        stamp_ns: stamp, integer ns (the sample's plant time ``t_k``).
        sample: the reading.
        model: if given, the covariances are its noise variances (diagonal).
        frame_id: header frame.
    """
    msg = Imu()
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.orientation_covariance[0] = -1.0
    g, a = (np.asarray(v, dtype=float).reshape(3) for v in sample)
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (float(v) for v in g)
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (
        float(v) for v in a
    )
    if model is not None:
        gv = model.params.gyro_noise**2
        av = model.params.accel_noise**2
        for i in range(3):
            msg.angular_velocity_covariance[4 * i] = float(gv[i])
            msg.linear_acceleration_covariance[4 * i] = float(av[i])
    return msg


def sample_to_message(model: ImuModel, stamp_ns: int, x, acc=None) -> Imu:
    """What the sim calls each sample: measure at state ``x`` and wrap it
    (see :func:`imu_message`)."""
    return imu_message(stamp_ns, model.measure(x, acc), model)


def _diagonal(variances) -> tuple[float, ...]:
    v = [float(x) for x in variances]
    return (v[0], 0.0, 0.0, 0.0, v[1], 0.0, 0.0, 0.0, v[2])


_NO_ORIENTATION = ((0.0, 0.0, 0.0, 1.0), (-1.0,) + (0.0,) * 8)


def _covariances(params) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The diagonal covariances of :func:`sample_to_cdr` (gyro, accel) for ``params``, formed
    once per parameter set (the last one is kept)."""
    global _COV
    if _COV[0] is not params:
        _COV = (params, (_diagonal(params.gyro_noise**2), _diagonal(params.accel_noise**2)))
    return _COV[1]


_COV: tuple = (None, None)


def sample_to_cdr(model: ImuModel, stamp_ns: int, x, acc=None, frame_id: str = IMU_FRAME) -> bytes:
    """:func:`sample_to_message` serialized directly (heli_common.wire.cdr): the same bytes,
    without building a rosidl message each sample (the sim's hot path). One state at the pivot
    is measured on floats (:meth:`ImuModel.measure_floats`, the same numbers)."""
    one = model.measure_floats(x)
    if one is None:
        g, a = (np.asarray(v, dtype=float).reshape(3).tolist() for v in model.measure(x, acc))
    else:
        g, a = one
    g_cov, a_cov = _covariances(model.params)
    return encode_imu(stamp_ns, frame_id, *_NO_ORIENTATION, g, g_cov, a, a_cov)


def imu_arrays(msg: Imu) -> ImuSample:
    """The gyro and accelerometer vectors of an Imu message, shape (3,) each.

    Raises:
        MalformedMessage: a non-finite value.
    """
    g = np.array([msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z])
    a = np.array([msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z])
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(a))):
        raise MalformedMessage(f'non-finite IMU reading gyro={g.tolist()} accel={a.tolist()}')
    return ImuSample(g, a)
