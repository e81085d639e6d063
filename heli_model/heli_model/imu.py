"""A simulated strap-down IMU on the helicopter body (pure NumPy, no rclpy).

Frames (aerospace convention, stated once and used by the sim and everywhere in :mod:`heli_fdi`):

* world: NED-like, ``z`` down, gravity ``g_w = [0, 0, g]``;
* body (FRD): ``x`` along the boom towards the pitch (front) rotor, ``y`` right, ``z`` down;
  ``R_wb = R_z(ψ) R_y(θ)`` (yaw about the vertical shaft, then pitch about the body ``y`` axis,
  no roll: the rig has none). ``θ > 0`` is nose up, as the paper's potential ``V = m g l sin θ``
  (eq 3) has it.

Gyro (body angular rate, the Euler-rate kinematics with zero roll)::

    ω_b = [p, q, r] = [−ψ̇ sin θ,  θ̇,  ψ̇ cos θ]

Accelerometer (specific force ``f = a − g`` in the body frame). With the IMU at the pivot the
body does not translate and ``f = [g sin θ, 0, −g cos θ]`` (at rest it reads gravity in the body
frame). At a lever arm ``ρ`` (body frame, m) from the pivot the tangential and centripetal
accelerations are added (optional)::

    f = −R_wbᵀ g_w + ω̇_b × ρ + ω_b × (ω_b × ρ),
    ω̇_b = [−ψ̈ sin θ − ψ̇ θ̇ cos θ,  θ̈,  ψ̈ cos θ − ψ̇ θ̇ sin θ]

(the angular accelerations θ̈, ψ̈ come from the plant, eqs 7–10).

Lives in heli_model (the sim publishes it, heli_fdi and its study use it: one definition, below
both). What this gives the fault detection (:mod:`heli_fdi.fdi`): the absolute pitch angle
``θ = atan2(f_x, −f_z)`` (gravity is a pitch reference), the pitch rate ``θ̇ = q`` and the yaw rate
``ψ̇ = r cos θ − p sin θ``. It does **not** give the yaw angle: gravity is parallel to the yaw axis,
so no accelerometer reading changes with ψ; without a heading reference (magnetometer, camera)
yaw is only available by integrating the gyro (dead reckoning), which drifts with the gyro bias and
random walk. A yaw encoder bias present from the start is therefore unobservable; a change of it
(a fault's onset, a drift faster than the gyro's) is observable.

References
----------
The paper (``shared/paper``): eqs 3 (potential), 7–10 (motion). Euler kinematics: e.g.
B. L. Stevens, F. L. Lewis, "Aircraft Control and Simulation", 2nd ed., Wiley 2003, §1.3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, NamedTuple

import numpy as np

__all__ = [
    'ImuSample',
    'ImuParams',
    'body_rates_scalar',
    'gravity_force_scalar',
    'ImuModel',
    'body_rates',
    'body_angular_acceleration',
    'specific_force',
    'pitch_from_accel',
    'euler_rates_from_gyro',
]


_F64 = np.dtype(np.float64)


class ImuSample(NamedTuple):
    """One IMU reading, body frame FRD.

    Attributes:
        gyro: shape (..., 3), angular rate ``[p, q, r]``, rad/s.
        accel: shape (..., 3), specific force ``[f_x, f_y, f_z]``, m/s².
    """

    gyro: np.ndarray
    accel: np.ndarray


def body_rates_scalar(s, c, thd, psd):
    """The gyro's ``(p, q, r) = (−ψ̇ sin θ, θ̇, ψ̇ cos θ)``, rad/s, from ``s = sin θ``,
    ``c = cos θ`` and the rates ``θ̇, ψ̇`` (rad/s); floats or arrays alike: the one definition,
    :func:`body_rates` on arrays and :meth:`ImuModel.measure_floats` on floats."""
    return -psd * s, thd, psd * c


def gravity_force_scalar(g, s, c):
    """The accelerometer's ``(f_x, f_z) = (g sin θ, −g cos θ)``, m/s², at the pivot (``f_y = 0``),
    from ``s = sin θ``, ``c = cos θ``; floats or arrays alike (:func:`specific_force`,
    :meth:`ImuModel.measure_floats`)."""
    return g * s, -g * c


def body_rates(x) -> np.ndarray:
    """Gyro reading without errors, ``[−ψ̇ sin θ, θ̇, ψ̇ cos θ]``, shape (..., 3), rad/s.

    Args:
        x: ndarray, shape (..., 4), ``[θ, ψ, θ̇, ψ̇]`` in rad and rad/s.
    """
    x = np.asarray(x, dtype=float)
    th, thd, psd = x[..., 0], x[..., 2], x[..., 3]
    return np.stack(body_rates_scalar(np.sin(th), np.cos(th), thd, psd), axis=-1)


def body_angular_acceleration(x, acc) -> np.ndarray:
    """``ω̇_b`` (rad/s², shape (..., 3)) from the state and the accelerations ``acc = [θ̈, ψ̈]``."""
    x = np.asarray(x, dtype=float)
    acc = np.asarray(acc, dtype=float)
    th, thd, psd = x[..., 0], x[..., 2], x[..., 3]
    thdd, psdd = acc[..., 0], acc[..., 1]
    s, c = np.sin(th), np.cos(th)
    return np.stack([-psdd * s - psd * thd * c, thdd, psdd * c - psd * thd * s], axis=-1)


def specific_force(x, g: float, lever_arm=None, acc=None) -> np.ndarray:
    """Accelerometer reading without errors, body frame, m/s², shape (..., 3).

    Args:
        x: ndarray, shape (..., 4), state ``[θ, ψ, θ̇, ψ̇]``.
        g: gravitational acceleration, m/s².
        lever_arm: ``ρ``, shape (3,), IMU position from the pivot in the body frame, m; None or
            zeros: IMU at the pivot, gravity only.
        acc: ``[θ̈, ψ̈]``, shape (..., 2), rad/s²; needed with a lever arm (else taken as 0).
    """
    x = np.asarray(x, dtype=float)
    th = x[..., 0]
    f_x, f_z = gravity_force_scalar(g, np.sin(th), np.cos(th))
    f = np.stack([f_x, np.zeros_like(th), f_z], axis=-1)
    if lever_arm is None or not np.any(lever_arm):
        return f
    rho = np.asarray(lever_arm, dtype=float)
    w = body_rates(x)
    wdot = body_angular_acceleration(x, acc) if acc is not None else np.zeros_like(w)
    return f + np.cross(wdot, rho) + np.cross(w, np.cross(w, rho))


def pitch_from_accel(accel) -> np.ndarray:
    """Pitch ``θ = atan2(f_x, −f_z)`` (rad) from a specific force (zero roll), shape (...)."""
    accel = np.asarray(accel, dtype=float)
    return np.arctan2(accel[..., 0], -accel[..., 2])


def euler_rates_from_gyro(gyro, theta) -> np.ndarray:
    """``[θ̇, ψ̇] = [q, r cos θ − p sin θ]`` (rad/s, shape (..., 2)) from a gyro reading and θ."""
    gyro = np.asarray(gyro, dtype=float)
    theta = np.asarray(theta, dtype=float)
    p, q, r = gyro[..., 0], gyro[..., 1], gyro[..., 2]
    return np.stack([q, r * np.cos(theta) - p * np.sin(theta)], axis=-1)


def _vec3(value: Any, name: str, nonneg: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        msg = f'imu.{name} must be 3 finite numbers [x, y, z], got {np.asarray(value).tolist()}'
        raise ValueError(msg)
    if nonneg and np.any(arr < 0):
        msg = f'imu.{name} must be >= 0, got {arr.tolist()}'
        raise ValueError(msg)
    return arr


@dataclass(frozen=True)
class ImuParams:
    """Error model and mounting of the IMU
    (defaults: the ``imu:`` block of heli_sim_node's ``config/sim.yaml``).

    Attributes:
        gyro_noise: white-noise std per sample, shape (3,), rad/s.
        accel_noise: white-noise std per sample, shape (3,), m/s².
        gyro_bias: constant bias, shape (3,), rad/s.
        accel_bias: constant bias, shape (3,), m/s².
        lever_arm: IMU position from the pivot, body FRD, shape (3,), m.
        centripetal: add the tangential and centripetal terms of the lever arm.
        g: gravitational acceleration, m/s².
        seed: seed of the noise generator (0 <= seed < 2**32).
    """

    gyro_noise: np.ndarray
    accel_noise: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray
    lever_arm: np.ndarray
    centripetal: bool
    g: float
    seed: int

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], prefix: str = 'imu.') -> 'ImuParams':
        """Build from flattened parameters (``imu.gyro_noise`` ...).

        Raises:
            KeyError: a parameter is missing. ValueError: a value is invalid.
        """

        def get(name):
            key = prefix + name
            if key not in values:
                msg = f'missing IMU parameter {key}'
                raise KeyError(msg)
            return values[key]

        g = float(get('g'))
        if not (math.isfinite(g) and g > 0):
            msg = f'{prefix}g must be > 0, got {g}'
            raise ValueError(msg)
        seed = int(get('seed'))
        if not 0 <= seed < 2**32:
            msg = f'{prefix}seed must satisfy 0 <= seed < 2**32, got {seed}'
            raise ValueError(msg)
        return cls(
            gyro_noise=_vec3(get('gyro_noise'), 'gyro_noise', nonneg=True),
            accel_noise=_vec3(get('accel_noise'), 'accel_noise', nonneg=True),
            gyro_bias=_vec3(get('gyro_bias'), 'gyro_bias'),
            accel_bias=_vec3(get('accel_bias'), 'accel_bias'),
            lever_arm=_vec3(get('lever_arm'), 'lever_arm'),
            centripetal=bool(get('centripetal')),
            g=g,
            seed=seed,
        )


class ImuModel:
    """The IMU: exact kinematics plus bias and seeded white noise.

    Args:
        params: error model and mounting.

    Example (the sim node, once per sample)::

        imu = ImuModel(ImuParams.from_mapping(values))
        sample = imu.measure(plant.x, acc=dynamics(plant.params, plant.x, plant.applied)[2:])
    """

    def __init__(self, params: ImuParams) -> None:
        self.params = params
        self.rng = np.random.default_rng(params.seed)
        self._floats: tuple = (None, None)  # (params, their floats) for measure_floats

    @property
    def needs_acceleration(self) -> bool:
        """True if :meth:`measure` uses ``acc`` (lever arm with centripetal terms)."""
        return bool(self.params.centripetal and np.any(self.params.lever_arm))

    def reset(self) -> None:
        """Restart the noise sequence from the seed."""
        self.rng = np.random.default_rng(self.params.seed)

    def truth(self, x, acc=None) -> ImuSample:
        """Error-free reading at state ``x`` (..., 4); ``acc`` = ``[θ̈, ψ̈]`` (..., 2) or None."""
        p = self.params
        arm = p.lever_arm if p.centripetal else None
        return ImuSample(body_rates(x), specific_force(x, p.g, arm, acc))

    def measure(self, x, acc=None) -> ImuSample:
        """Reading with bias and noise (one draw per call), shapes (..., 3)."""
        p = self.params
        true = self.truth(x, acc)
        shape = true.gyro.shape
        gyro = true.gyro + p.gyro_bias + p.gyro_noise * self.rng.standard_normal(shape)
        accel = true.accel + p.accel_bias + p.accel_noise * self.rng.standard_normal(shape)
        return ImuSample(gyro, accel)

    def measure_floats(self, x) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
        """:meth:`measure` of one state (shape (4,)) on Python floats: ``(gyro, accel)``, three
        floats each, bit for bit what :meth:`measure` gives (and the same draws: its two draws of
        three normals are one draw of six); None where :meth:`measure` needs the lever-arm
        terms (:attr:`needs_acceleration`) or ``x`` is not one state: call it then.

        The same operations in the same order on the same floats (``np.sin``/``np.cos`` of θ
        once each, where the array path evaluates each twice), without NumPy's per-call cost on
        3-element arrays (the sim's per-sample path, heli_common.wire.imu_msg.sample_to_cdr).
        """
        p = self.params
        cached, f = self._floats
        if cached is not p:
            f = None
            if not (p.centripetal and np.any(p.lever_arm)):  # truth(): the pivot's reading
                f = (
                    p.g,
                    tuple(p.gyro_bias.tolist()),
                    tuple(p.gyro_noise.tolist()),
                    tuple(p.accel_bias.tolist()),
                    tuple(p.accel_noise.tolist()),
                )
            self._floats = (p, f)
        if f is None:
            return None
        if type(x) is np.ndarray and x.shape == (4,) and x.dtype == _F64:
            th, _, thd, psd = x.tolist()
        elif np.shape(x) == (4,):
            th, _, thd, psd = (float(v) for v in x)
        else:
            return None
        g, (gb0, gb1, gb2), (gn0, gn1, gn2), (ab0, ab1, ab2), (an0, an1, an2) = f
        s, c = float(np.sin(th)), float(np.cos(th))
        w_p, w_q, w_r = body_rates_scalar(s, c, thd, psd)
        f_x, f_z = gravity_force_scalar(g, s, c)
        z0, z1, z2, z3, z4, z5 = self.rng.standard_normal(6).tolist()
        # measure(): (truth + bias) + noise · draw, per axis; f_y of the truth is 0.0
        return (
            (w_p + gb0 + gn0 * z0, w_q + gb1 + gn1 * z1, w_r + gb2 + gn2 * z2),
            (f_x + ab0 + an0 * z3, 0.0 + ab1 + an1 * z4, f_z + ab2 + an2 * z5),
        )
