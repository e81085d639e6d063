"""Fault models of the 2-DOF helicopter (pure NumPy, no rclpy).

Three targets, each with its models (SPEC section 4; paper section 2.2 and section 4):

============  ==================  ==============================================================
target        model               effect, per axis ``i`` in ``[pitch, yaw]``
============  ==================  ==============================================================
sensor        additive            ``y_i = x_i + b_i`` (eq 17), ``b_i`` in [0, 1] rad
sensor        multiplicative      ``y_i = (1 + b_i) x_i``, ``b_i`` in [0, 1]
sensor        drift               ``y_i = x_i + r_i (t - t_start)``, rate ``r_i`` any finite, rad/s
sensor        noise               ``y_i = x_i + n_i``, ``n_i ~ N(0, sigma_i^2)``,
                                  ``sigma_i >= 0`` rad, seeded by ``seed``
sensor        frozen              ``y_i`` held at its value at the fault's first message where
                                  ``mask_i = 1``; ``mask_i`` is 0 or 1
sensor        dropout             each axis is lost with probability ``p_i`` in [0, 1] per message;
                                  a message that loses either axis is dropped as a whole, so
                                  ``P(drop) = 1 - (1 - p_pitch)(1 - p_yaw)``
                                  (use ``[p, 0]`` for ``p``); seeded by ``seed``
actuator      additive            ``u_f,i = u_i - l_i V_max,i``, ``l_i`` in [0, 1]
actuator      multiplicative      ``u_f,i = (1 - l_i) u_i`` (eq 18), ``l_i`` in [0, 1]
actuator      stuck               ``u_f,i`` held at its value at the fault's first command where
                                  ``mask_i = 1``; ``mask_i`` is 0 or 1
component     additive            ``B_i = B_nom,i + Phi_i`` (eq 49-50), ``Phi_i >= -B_nom,i``
                                  (damping stays >= 0), N*m*s/rad
component     multiplicative      ``B_i = (1 - phi_i) B_nom,i``, ``phi_i`` in [0, 1]
imu           additive, ...       the sensor models (all but dropout) on the body gyro rates
                                  ``[q, r]`` (pitch rate, yaw-axis rate, rad/s) of ``/heli/imu``:
                                  additive bias in rad/s (any finite), multiplicative gain error
                                  in [-1, 1], drift in rad/s², noise std rad/s, frozen mask
============  ==================  ==============================================================

IMU faults act on the gyro only (``angular_velocity.y``, ``.z``); the accelerometer and ``p`` pass
unchanged (a pitch-rate gyro bias is what the FDI's IMU pitch estimate integrates, heli_fdi). No
dropout: the controller's in-loop FDI pairs each measurement with the IMU sample of its stamp, so
a lost IMU message would stall a lockstep step.

Time window: a fault is *active* at time ``t`` when ``start <= t < start + duration``, or
``t >= start`` if ``duration == 0`` (permanent). ``t`` is the stamp of the message being relayed
(seconds on the injector's clock; sim time in lockstep), so a lockstep run is deterministic.

Composition: several faults may be active at once. On each message the active faults of the
message's target are applied one after the other, **in order of start time, then id** (the
earliest-starting fault acts first, its output feeds the next). For example an additive bias
0.2 started at 10 s and a multiplicative 0.1 started at 20 s give ``y = 1.1 (x + 0.2)`` after
20 s. Held values (frozen, stuck) are the input of that stage at its first active message, so a
later-starting bias still adds on top of a frozen reading. Component faults compose the same way
on the damping, starting from ``B_nom``; the result is clipped at 0.

Scalar kernels: beside the models, each batchable one's effect on one axis as plain Python on
floats, ``*_scalar`` (:data:`SCALAR_KERNELS`), so that ``numba.njit`` compiles them as written
here (the compiled Monte-Carlo loop, :mod:`heli_robustness.compiled`). The arithmetic ones are
what the ``apply`` methods evaluate on their arrays; the held values and the damping's clip
are checked against their NumPy form by ``test/injector/test_fault_kernels.py``.

Paper errors handled here (SPEC section 7): the sensor fault is eq 17 on the output, not the
dynamics-side drift of eqs 41-42.

References
----------
The paper: "Pitch and yaw motion control of 2 DoF helicopter subjected to faults using
sliding-mode control" (``shared/paper``), eq 17 (sensor bias), eq 18 (loss of actuator
effectiveness), eqs 49-50 (damping change).
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from heli_model.scalar import maximum

__all__ = [
    'TARGETS',
    'MODELS',
    'FLOAT_MODELS',
    'FaultError',
    'FaultSpec',
    'Fault',
    'SensorFault',
    'ActuatorFault',
    'ComponentFault',
    'FaultSet',
    'make_fault',
    'parse_schedule_entry',
    'check_component_range',
    'active_scalar',
    'hold_scalar',
    'sensor_additive_scalar',
    'sensor_multiplicative_scalar',
    'sensor_drift_scalar',
    'actuator_additive_scalar',
    'actuator_multiplicative_scalar',
    'component_additive_scalar',
    'component_multiplicative_scalar',
    'damping_scalar',
    'SCALAR_KERNELS',
]

TARGETS = ('sensor', 'actuator', 'component', 'imu')

#: Fault models of each target.
MODELS: dict[str, tuple[str, ...]] = {
    'sensor': ('additive', 'multiplicative', 'drift', 'noise', 'frozen', 'dropout'),
    'actuator': ('additive', 'multiplicative', 'stuck'),
    'component': ('additive', 'multiplicative'),
    'imu': ('additive', 'multiplicative', 'drift', 'noise', 'frozen'),
}

#: The models without state (no held value, no random draw): their faults apply on Python floats
#: as well as on arrays (FaultSet.measure_floats, FaultSet.actuate_floats: the relays' path).
FLOAT_MODELS = frozenset({'additive', 'multiplicative', 'drift'})

#: What the magnitude of each model means (for messages, ``--help`` and the README).
MAGNITUDE_DOC: dict[tuple[str, str], str] = {
    ('sensor', 'additive'): 'bias b, rad, in [0, 1]',
    ('sensor', 'multiplicative'): 'gain error b, in [0, 1]',
    ('sensor', 'drift'): 'drift rate, rad/s, any finite value',
    ('sensor', 'noise'): 'noise standard deviation, rad, >= 0',
    ('sensor', 'frozen'): 'mask, 0 or 1 (1 = axis frozen)',
    ('sensor', 'dropout'): 'loss probability per message, in [0, 1]',
    ('actuator', 'additive'): 'loss l as a fraction of V_max, in [0, 1]',
    ('actuator', 'multiplicative'): 'loss of effectiveness l, in [0, 1]',
    ('actuator', 'stuck'): 'mask, 0 or 1 (1 = axis stuck)',
    ('component', 'additive'): 'damping change Phi, N*m*s/rad, >= -B_nom',
    ('component', 'multiplicative'): 'damping reduction phi, in [0, 1]',
    ('imu', 'additive'): 'gyro bias, rad/s, any finite value',
    ('imu', 'multiplicative'): 'gyro gain error, in [-1, 1]',
    ('imu', 'drift'): 'gyro bias growth, rad/s^2, any finite value',
    ('imu', 'noise'): 'gyro noise standard deviation, rad/s, >= 0',
    ('imu', 'frozen'): 'mask, 0 or 1 (1 = gyro axis frozen)',
}

_UNIT_RANGE = {
    ('sensor', 'additive'),
    ('sensor', 'multiplicative'),
    ('sensor', 'dropout'),
    ('actuator', 'additive'),
    ('actuator', 'multiplicative'),
    ('component', 'multiplicative'),
}
_MASK = {('sensor', 'frozen'), ('actuator', 'stuck'), ('imu', 'frozen')}


class FaultError(ValueError):
    """A fault request that cannot be honoured; the message says what is wrong."""


def _fmt(values: Iterable[float]) -> str:
    return '[' + ', '.join(f'{v:g}' for v in values) + ']'


@dataclass(frozen=True)
class FaultSpec:
    """One fault as requested: what, how much, when.

    Build with :meth:`create`, which validates; the constructor does not.

    Attributes:
        target: ``sensor``, ``actuator`` or ``component``.
        model: one of ``MODELS[target]``.
        magnitude: per axis ``(pitch, yaw)``; meaning and unit depend on the model
            (:data:`MAGNITUDE_DOC`).
        start: s, on the injector's clock (message stamps).
        duration: s, 0 = permanent.
        seed: random seed of the noise and dropout models (0 <= seed < 2**32).
    """

    target: str
    model: str
    magnitude: tuple[float, float]
    start: float = 0.0
    duration: float = 0.0
    seed: int = 0

    @classmethod
    def create(
        cls,
        target: str,
        model: str,
        magnitude: Sequence[float],
        start: float = 0.0,
        duration: float = 0.0,
        seed: int = 0,
    ) -> 'FaultSpec':
        """Validate and build a spec.

        Raises:
            FaultError: unknown target or model, magnitude not 2 finite values or out of the
                model's range, non-finite start, negative or non-finite duration, bad seed.
                (The component additive bound ``Phi >= -B_nom`` needs the nominal damping:
                see :func:`check_component_range`.)
        """
        target = str(target).strip().lower()
        model = str(model).strip().lower()
        if target not in TARGETS:
            msg = f'unknown target {target!r} (expected one of: {", ".join(TARGETS)})'
            raise FaultError(msg)
        if model not in MODELS[target]:
            known = {m for ms in MODELS.values() for m in ms}
            what = (
                f'model {model!r} does not apply to target {target}'
                if model in known
                else f'unknown model {model!r}'
            )
            msg = f'{what} (expected one of: {", ".join(MODELS[target])})'
            raise FaultError(msg)
        try:
            mag = [float(v) for v in magnitude]
        except (TypeError, ValueError) as err:
            msg = f'magnitude must be 2 numbers [pitch, yaw], got {magnitude!r}'
            raise FaultError(msg) from err
        if len(mag) != 2:
            msg = f'magnitude must have 2 values [pitch, yaw], got {len(mag)}: {_fmt(mag)}'
            raise FaultError(msg)
        if not all(math.isfinite(v) for v in mag):
            msg = f'magnitude must be finite, got {_fmt(mag)}'
            raise FaultError(msg)
        key = (target, model)
        if key in _UNIT_RANGE and not all(0.0 <= v <= 1.0 for v in mag):
            msg = (
                f'{target} {model} magnitude ({MAGNITUDE_DOC[key]}) must lie in [0, 1], '
                f'got {_fmt(mag)}'
            )
            raise FaultError(msg)
        if key in _MASK and not all(v in (0.0, 1.0) for v in mag):
            msg = (
                f'{target} {model} magnitude is a mask: each value must be 0 or 1, got {_fmt(mag)}'
            )
            raise FaultError(msg)
        if key == ('sensor', 'noise') and not all(v >= 0.0 for v in mag):
            msg = f'sensor noise standard deviation must be >= 0 rad, got {_fmt(mag)}'
            raise FaultError(msg)
        if key == ('imu', 'noise') and not all(v >= 0.0 for v in mag):
            msg = f'imu noise standard deviation must be >= 0 rad/s, got {_fmt(mag)}'
            raise FaultError(msg)
        if key == ('imu', 'multiplicative') and not all(-1.0 <= v <= 1.0 for v in mag):
            msg = f'imu multiplicative gain error must lie in [-1, 1], got {_fmt(mag)}'
            raise FaultError(msg)
        try:
            start, duration = float(start), float(duration)
        except (TypeError, ValueError) as err:
            msg = f'start and duration must be numbers, got {start!r}, {duration!r}'
            raise FaultError(msg) from err
        if not math.isfinite(start):
            msg = f'start must be finite, got {start}'
            raise FaultError(msg)
        if not math.isfinite(duration) or duration < 0.0:
            msg = f'duration must be finite and >= 0 s (0 = permanent), got {duration}'
            raise FaultError(msg)
        if isinstance(seed, float):
            if not seed.is_integer():
                msg = f'seed must be an integer, got {seed}'
                raise FaultError(msg)
        try:
            seed = int(seed)
        except (TypeError, ValueError) as err:
            msg = f'seed must be an integer, got {seed!r}'
            raise FaultError(msg) from err
        if not 0 <= seed < 2**32:
            msg = f'seed must satisfy 0 <= seed < 2**32, got {seed}'
            raise FaultError(msg)
        return cls(target, model, (mag[0], mag[1]), start, duration, seed)

    @property
    def end(self) -> float:
        """End of the window, s (``inf`` when permanent)."""
        return math.inf if self.duration == 0.0 else self.start + self.duration

    def active_at(self, t: float) -> bool:
        """True if ``start <= t < start + duration`` (``t >= start`` when permanent)."""
        return active_scalar(t, self.start, self.end)

    def ended_at(self, t: float) -> bool:
        """True once ``t >= start + duration`` (never for a permanent fault)."""
        return t >= self.end

    def describe(self) -> str:
        """One line, e.g. ``sensor additive [0.2, 0.2] from 25 s, permanent``."""
        span = 'permanent' if self.duration == 0.0 else f'for {self.duration:g} s'
        seed = f', seed {self.seed}' if self.model in ('noise', 'dropout') else ''
        return (
            f'{self.target} {self.model} {_fmt(self.magnitude)} from {self.start:g} s, '
            f'{span}{seed}'
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            'target': self.target,
            'model': self.model,
            'magnitude': list(self.magnitude),
            'start': self.start,
            'duration': self.duration,
            'seed': self.seed,
        }


def active_scalar(t: float, start: float, end: float) -> bool:
    """The time window of a fault: active at ``t`` when ``start <= t < end`` (s; ``end = inf``
    when permanent, :attr:`FaultSpec.end`)."""
    return start <= t < end


def check_component_range(spec: FaultSpec, nominal_damping: Sequence[float]) -> None:
    """Refuse a component additive ``Phi`` that would make the damping negative.

    Args:
        spec: the fault (other targets and models pass).
        nominal_damping: ``[B_p, B_y]`` nominal, N*m*s/rad.

    Raises:
        FaultError: ``Phi_i < -B_nom,i`` for an axis.
    """
    if (spec.target, spec.model) != ('component', 'additive'):
        return
    b_nom = [float(v) for v in nominal_damping]
    if any(phi < -b for phi, b in zip(spec.magnitude, b_nom)):
        msg = (
            f'component additive Phi must be >= -B_nom = {_fmt(-b for b in b_nom)} N*m*s/rad '
            f'so the damping stays >= 0, got {_fmt(spec.magnitude)}'
        )
        raise FaultError(msg)


@dataclass
class Fault:
    """A fault held by a :class:`FaultSet`: its id, its spec and its per-fault state.

    Subclasses implement the effect of one target; stateful models (frozen, stuck, noise,
    dropout) keep their held value or random generator here.
    """

    id: int
    spec: FaultSpec
    _held: np.ndarray | None = field(default=None, repr=False)
    _rng: np.random.Generator | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self._mag = np.asarray(self.spec.magnitude, dtype=float)
        #: the magnitudes as Python floats (apply_floats of the stateless models)
        self._mag_floats = tuple(self._mag.tolist())
        if self.spec.model in ('noise', 'dropout'):
            self._rng = np.random.default_rng(self.spec.seed)

    @property
    def order_key(self) -> tuple[float, int]:
        """Composition order: start time, then id."""
        return (self.spec.start, self.id)

    def active_at(self, t: float) -> bool:
        return self.spec.active_at(t)

    def _hold(self, value: np.ndarray) -> np.ndarray:
        """Axes with mask 1 keep the value of the first call (frozen / stuck)."""
        if self._held is None:
            self._held = np.array(value, dtype=float, copy=True)
        return np.where(self._mag > 0.5, self._held, value)


def hold_scalar(value: float, held: float, mask: float) -> float:
    """Frozen sensor / stuck actuator on one axis: ``held`` (the stage's input at the fault's
    first message) where ``mask`` is 1, else ``value`` (:meth:`Fault._hold`)."""
    return held if mask > 0.5 else value


def sensor_additive_scalar(y, b):
    """Sensor bias (eq 17): ``y + b``, rad; floats or arrays alike."""
    return y + b


def sensor_multiplicative_scalar(y, b):
    """Sensor gain error: ``(1 + b) y``, rad; floats or arrays alike."""
    return (1.0 + b) * y


def sensor_drift_scalar(y, r, t, start):
    """Sensor drift: ``y + r (t − t_start)``, rate ``r`` in rad/s, times in s; floats or arrays."""
    return y + r * (t - start)


class SensorFault(Fault):
    """A fault on the measured angles ``y = [theta, psi]`` (rad), eq 17 and beyond."""

    def apply(self, t: float, y: np.ndarray) -> np.ndarray | None:
        """Measured angles after this fault, or None if the message is dropped.

        Args:
            t: stamp of the measurement, s.
            y: shape (2,), angles ``[theta, psi]`` reaching this stage, rad.
        """
        m, b = self.spec.model, self._mag
        if m == 'additive':
            return sensor_additive_scalar(y, b)
        if m == 'multiplicative':
            return sensor_multiplicative_scalar(y, b)
        if m == 'drift':
            return sensor_drift_scalar(y, b, t, self.spec.start)
        if m == 'noise':
            return y + b * self._rng.standard_normal(2)
        if m == 'frozen':
            return self._hold(y)
        if m == 'dropout':
            lost = self._rng.random(2) < b
            return None if bool(np.any(lost)) else y
        raise AssertionError(m)  # unreachable: FaultSpec.create validates the model

    def apply_floats(self, t: float, y0: float, y1: float) -> tuple[float, float]:
        """:meth:`apply` of a stateless model (:data:`FLOAT_MODELS`) on the two angles as
        Python floats: the same kernels on the same numbers, axis by axis."""
        m, (b0, b1) = self.spec.model, self._mag_floats
        if m == 'additive':
            return sensor_additive_scalar(y0, b0), sensor_additive_scalar(y1, b1)
        if m == 'multiplicative':
            return sensor_multiplicative_scalar(y0, b0), sensor_multiplicative_scalar(y1, b1)
        if m == 'drift':
            start = self.spec.start
            return sensor_drift_scalar(y0, b0, t, start), sensor_drift_scalar(y1, b1, t, start)
        raise AssertionError(m)  # a stateful model: FaultSet.measure_floats calls apply


class ActuatorFault(Fault):
    """A fault on the motor voltages ``u = [V_m,p, V_m,y]`` (V), eq 18 and beyond."""

    def apply(self, t: float, u: np.ndarray, v_max: np.ndarray) -> np.ndarray:
        """Voltages after this fault.

        Args:
            t: stamp of the command, s.
            u: shape (2,), voltages reaching this stage, V.
            v_max: shape (2,), voltage limits ``[V_p, V_y]``, V (additive model).
        """
        m, l = self.spec.model, self._mag
        if m == 'additive':
            return actuator_additive_scalar(u, l, v_max)
        if m == 'multiplicative':
            return actuator_multiplicative_scalar(u, l)
        if m == 'stuck':
            return self._hold(u)
        raise AssertionError(m)

    def apply_floats(
        self, t: float, u0: float, u1: float, v_max: tuple[float, float]
    ) -> tuple[float, float]:
        """:meth:`apply` of a stateless model (:data:`FLOAT_MODELS`) on the two voltages as
        Python floats (``v_max`` too): the same kernels on the same numbers, axis by axis."""
        m, (l0, l1) = self.spec.model, self._mag_floats
        if m == 'additive':
            return (
                actuator_additive_scalar(u0, l0, v_max[0]),
                actuator_additive_scalar(u1, l1, v_max[1]),
            )
        if m == 'multiplicative':
            return actuator_multiplicative_scalar(u0, l0), actuator_multiplicative_scalar(u1, l1)
        raise AssertionError(m)  # a stateful model: FaultSet.actuate_floats calls apply


def actuator_additive_scalar(u, l, v_max):
    """Additive actuator loss: ``u − l V_max``, V (``l`` a fraction of the limit ``V_max``, V);
    floats or arrays alike."""
    return u - l * v_max


def actuator_multiplicative_scalar(u, l):
    """Loss of actuator effectiveness (eq 18): ``(1 − l) u``, V; floats or arrays alike."""
    return (1.0 - l) * u


class ComponentFault(Fault):
    """A change of the viscous damping ``B = [B_p, B_y]`` (N*m*s/rad), eqs 49-50."""

    def apply(self, b: np.ndarray) -> np.ndarray:
        """Damping after this fault; ``b`` shape (2,), N*m*s/rad."""
        if self.spec.model == 'additive':
            return component_additive_scalar(b, self._mag)
        if self.spec.model == 'multiplicative':
            return component_multiplicative_scalar(b, self._mag)
        raise AssertionError(self.spec.model)

    def apply_floats(self, b0: float, b1: float) -> tuple[float, float]:
        """:meth:`apply` on the two dampings as Python floats: the same kernels on the same
        numbers, axis by axis."""
        (p0, p1) = self._mag_floats
        if self.spec.model == 'additive':
            return component_additive_scalar(b0, p0), component_additive_scalar(b1, p1)
        if self.spec.model == 'multiplicative':
            return component_multiplicative_scalar(b0, p0), component_multiplicative_scalar(b1, p1)
        raise AssertionError(self.spec.model)


def component_additive_scalar(b, phi):
    """Damping change (eqs 49–50): ``B + Φ``, N·m·s/rad; floats or arrays alike."""
    return b + phi


def component_multiplicative_scalar(b, phi):
    """Damping reduction: ``(1 − φ) B``, N·m·s/rad; floats or arrays alike."""
    return (1.0 - phi) * b


def damping_scalar(b: float) -> float:
    """The damping after the component faults, clipped at 0 (NaN kept), N·m·s/rad: the last step
    of :meth:`FaultSet.damping` on one axis."""
    return maximum(b, 0.0)


_CLASSES = {
    'sensor': SensorFault,
    'actuator': ActuatorFault,
    'component': ComponentFault,
    'imu': SensorFault,
}


def make_fault(fault_id: int, spec: FaultSpec) -> Fault:
    """The fault object of ``spec`` (its class chosen by the target)."""
    return _CLASSES[spec.target](fault_id, spec)


def _order_key(f: Fault) -> tuple[float, int]:
    return f.order_key


class FaultSet:
    """Every fault the injector holds, pending and active, and their combined effect.

    Args:
        v_max: ``[V_p, V_y]`` voltage limits, V (the actuator additive model scales by them).

    Times are message stamps in seconds. Faults are applied in order of start, then id.
    """

    def __init__(self, v_max: Sequence[float]) -> None:
        self.v_max = np.asarray(v_max, dtype=float)
        if (
            self.v_max.shape != (2,)
            or not np.all(np.isfinite(self.v_max))
            or np.any(self.v_max <= 0)
        ):
            msg = f'v_max must be 2 positive finite voltages, got {list(np.atleast_1d(v_max))}'
            raise FaultError(msg)
        self._v_max_floats = tuple(self.v_max.tolist())
        self._faults: dict[int, Fault] = {}
        #: the targets of the held faults (has_target, asked several times per message) and
        #: the earliest end of their windows (expire scans them only from there on)
        self._targets: frozenset[str] = frozenset()
        self._first_end = math.inf
        self._next_id = 1

    # -- book-keeping ------------------------------------------------------------------------
    def add(
        self,
        spec: FaultSpec,
        now: float | None = None,
        nominal_damping: Sequence[float] | None = None,
        *,
        require_nominal: bool = True,
    ) -> Fault:
        """Hold a new fault and return it (ids count up from 1).

        Args:
            spec: a validated spec (:meth:`FaultSpec.create`).
            now: current time, s; a start in the past is moved to ``now`` (so drift starts
                from zero and frozen/stuck hold the next value). None keeps the start as given.
            nominal_damping: ``[B_p, B_y]``, N*m*s/rad; a component additive fault is checked
                against it (:func:`check_component_range`).
            require_nominal: refuse a component additive fault when ``nominal_damping`` is None
                (False: accept it unchecked, the caller checks it once the nominal is known).

        Raises:
            FaultError: component additive fault out of range, or without a nominal damping.
        """
        if (spec.target, spec.model) == ('component', 'additive'):
            if nominal_damping is not None:
                check_component_range(spec, nominal_damping)
            elif require_nominal:
                msg = (
                    "nominal damping not known yet (the sim's parameter service has not been "
                    'reached), cannot check a component additive fault'
                )
                raise FaultError(msg)
        if now is not None and spec.start < now:
            spec = replace(spec, start=float(now))
        fault = make_fault(self._next_id, spec)
        self._faults[fault.id] = fault
        self._next_id += 1
        self._retarget()
        return fault

    def remove(self, ids: Iterable[int] | None = None) -> list[int]:
        """Drop faults by id (None or empty: all); returns the ids dropped, ascending."""
        ids = list(ids or [])
        if not ids:
            dropped = sorted(self._faults)
        else:
            dropped = sorted({i for i in ids if i in self._faults})
        for i in dropped:
            del self._faults[i]
        self._retarget()
        return dropped

    def expire(self, t: float) -> list[int]:
        """Drop the faults whose window has ended at ``t``; returns their ids."""
        if not t >= self._first_end:  # none has ended (ended_at: t >= end), as a scan finds
            return []
        ended = sorted(i for i, f in self._faults.items() if f.spec.ended_at(t))
        if ended:
            for i in ended:
                del self._faults[i]
            self._retarget()
        return ended

    def _retarget(self) -> None:
        self._targets = frozenset(f.spec.target for f in self._faults.values())
        ends = [f.spec.end for f in self._faults.values()]
        # a NaN end (a spec not from create) orders with nothing: then always scan
        self._first_end = -math.inf if any(e != e for e in ends) else min(ends, default=math.inf)

    def __len__(self) -> int:
        return len(self._faults)

    def __contains__(self, fault_id: int) -> bool:
        return fault_id in self._faults

    @property
    def faults(self) -> list[Fault]:
        """Every held fault, by id."""
        return [self._faults[i] for i in sorted(self._faults)]

    def active(self, t: float, target: str | None = None) -> list[Fault]:
        """Faults active at ``t`` (of ``target`` if given), in composition order."""
        out = [
            f
            for f in self._faults.values()
            if (target is None or f.spec.target == target) and f.active_at(t)
        ]
        if len(out) > 1:
            out.sort(key=_order_key)
        return out

    def active_ids(self, t: float) -> frozenset[int]:
        return frozenset(f.id for f in self.active(t))

    def has_target(self, target: str) -> bool:
        return target in self._targets

    # -- effects -----------------------------------------------------------------------------
    def measure(self, t: float, y: Sequence[float]) -> np.ndarray | None:
        """Measured angles at ``t`` after every active sensor fault, or None if dropped.

        Args:
            t: measurement stamp, s.
            y: shape (2,), encoder angles ``[theta, psi]``, rad.

        Returns:
            shape (2,) angles, rad; None when a dropout fault drops the message.
        """
        out = np.array(y, dtype=float)
        for f in self.active(t, 'sensor'):
            out = f.apply(t, out)
            if out is None:
                return None
        return out

    def measure_floats(self, t: float, y0: float, y1: float) -> tuple[float, float] | None:
        """:meth:`measure` of the angles ``y0, y1`` (rad, Python floats): the same numbers as
        floats, or None when dropped. Stateless models (:data:`FLOAT_MODELS`) apply on the floats
        (no NumPy call on 2-element arrays per message), any other through :meth:`measure`."""
        active = self.active(t, 'sensor')
        for f in active:
            if f.spec.model not in FLOAT_MODELS:
                y = self.measure(t, (y0, y1))
                return None if y is None else (float(y[0]), float(y[1]))
        for f in active:
            y0, y1 = f.apply_floats(t, y0, y1)
        return y0, y1

    def measure_imu(self, t: float, gyro: Sequence[float]) -> np.ndarray:
        """Body gyro rates at ``t`` after every active IMU fault (sensor models, no dropout).

        Args:
            t: IMU message stamp, s.
            gyro: shape (3,), ``[p, q, r]``, rad/s; the faults act on ``[q, r]`` (pitch, yaw).

        Returns:
            shape (3,), rad/s (``p`` unchanged).
        """
        out = np.array(gyro, dtype=float)
        qr = out[1:3]
        for f in self.active(t, 'imu'):
            qr = f.apply(t, qr)
        out[1:3] = qr
        return out

    def actuate(self, t: float, u: Sequence[float]) -> np.ndarray:
        """Voltages at ``t`` after every active actuator fault.

        Args:
            t: command stamp, s.
            u: shape (2,), commanded ``[V_m,p, V_m,y]``, V.

        Returns:
            shape (2,), V. Not saturated here: the plant saturates what it applies.
        """
        out = np.array(u, dtype=float)
        for f in self.active(t, 'actuator'):
            out = f.apply(t, out, self.v_max)
        return out

    def actuate_floats(self, t: float, u0: float, u1: float) -> tuple[float, float]:
        """:meth:`actuate` of the voltages ``u0, u1`` (V, Python floats): the same numbers as
        floats; stateless models (:data:`FLOAT_MODELS`) apply on the floats, any other through
        :meth:`actuate`."""
        active = self.active(t, 'actuator')
        for f in active:
            if f.spec.model not in FLOAT_MODELS:
                u = self.actuate(t, (u0, u1))
                return float(u[0]), float(u[1])
        v_max = self._v_max_floats
        for f in active:
            u0, u1 = f.apply_floats(t, u0, u1, v_max)
        return u0, u1

    def damping(self, t: float, nominal: Sequence[float]) -> np.ndarray:
        """Damping ``[B_p, B_y]`` the plant must have at ``t``, N*m*s/rad (eqs 49-50).

        Starts from ``nominal`` and applies the active component faults in order; clipped at 0.
        """
        out = np.array(nominal, dtype=float)
        for f in self.active(t, 'component'):
            out = f.apply(out)
        return np.maximum(out, 0.0)

    def damping_floats(self, t: float, b0: float, b1: float) -> tuple[float, float]:
        """:meth:`damping` from ``B_nom = (b0, b1)`` (Python floats): the same numbers as floats
        (the clip at 0 by :func:`damping_scalar`, ``np.maximum``'s result on every float)."""
        for f in self.active(t, 'component'):
            b0, b1 = f.apply_floats(b0, b1)
        return damping_scalar(b0), damping_scalar(b1)


def parse_schedule_entry(entry: str | Mapping[str, Any]) -> FaultSpec:
    """One entry of the injector's ``schedule`` parameter as a validated spec.

    Two forms (see ``config/schedule_example.yaml``):

    * compact: ``"TARGET MODEL PITCH YAW START [DURATION [SEED]]"``, e.g.
      ``"sensor additive 0.2 0.2 25 0"``;
    * a YAML flow mapping: ``"{target: actuator, model: stuck, magnitude: [1, 0], start: 3,
      duration: 2}"`` (keys as in ``FaultDescription``; start, duration, seed optional).

    Raises:
        FaultError: unparsable entry or invalid fault (:meth:`FaultSpec.create`).
    """
    if isinstance(entry, Mapping):
        return _spec_from_mapping(entry)
    text = str(entry).strip()
    if text.startswith('{'):
        import yaml

        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as err:
            msg = f'schedule entry {text!r} is not valid YAML: {err}'
            raise FaultError(msg) from err
        if not isinstance(doc, Mapping):
            msg = f'schedule entry {text!r} is not a mapping'
            raise FaultError(msg)
        return _spec_from_mapping(doc)
    words = shlex.split(text)
    if not 5 <= len(words) <= 7:
        msg = (
            f'schedule entry {text!r}: expected "TARGET MODEL PITCH YAW START [DURATION [SEED]]", '
            f'got {len(words)} words'
        )
        raise FaultError(msg)
    try:
        nums = [float(w) for w in words[2:]]
    except ValueError as err:
        msg = f'schedule entry {text!r}: PITCH YAW START DURATION SEED must be numbers'
        raise FaultError(msg) from err
    duration = nums[3] if len(nums) > 3 else 0.0
    seed = nums[4] if len(nums) > 4 else 0
    return FaultSpec.create(words[0], words[1], nums[0:2], nums[2], duration, seed)


def _spec_from_mapping(doc: Mapping[str, Any]) -> FaultSpec:
    unknown = set(doc) - {'target', 'model', 'magnitude', 'start', 'duration', 'seed'}
    if unknown:
        msg = f'schedule entry has unknown keys: {", ".join(sorted(map(str, unknown)))}'
        raise FaultError(msg)
    for key in ('target', 'model', 'magnitude'):
        if key not in doc:
            msg = f'schedule entry {dict(doc)!r} lacks {key!r}'
            raise FaultError(msg)
    mag = doc['magnitude']
    if not isinstance(mag, (list, tuple)):
        msg = f'magnitude must be a list [pitch, yaw], got {mag!r}'
        raise FaultError(msg)
    return FaultSpec.create(
        doc['target'],
        doc['model'],
        mag,
        doc.get('start', 0.0),
        doc.get('duration', 0.0),
        doc.get('seed', 0),
    )


#: The scalar kernels of this module (what :mod:`heli_robustness.compiled` compiles).
SCALAR_KERNELS = (
    active_scalar,
    hold_scalar,
    sensor_additive_scalar,
    sensor_multiplicative_scalar,
    sensor_drift_scalar,
    actuator_additive_scalar,
    actuator_multiplicative_scalar,
    component_additive_scalar,
    component_multiplicative_scalar,
    damping_scalar,
)
