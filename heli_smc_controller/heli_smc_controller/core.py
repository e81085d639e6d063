"""The controller without ROS: parameters -> (reference, differentiator, law),
one update per sample.

:class:`ControllerCore` is what the node and :mod:`.closed_loop` both run, so the pure closed-loop
tests exercise the node's logic. Everything time-dependent uses the sample time ``t`` passed in
(the measurement's stamp in the node), never a clock.

Per sample (``update(t, y)``):

1. ``y`` must be finite, else :class:`BadMeasurement` (nothing changes, nothing is output);
2. ``dt = t − t_prev``; ``t`` equal to the previous time returns the previous output again;
   ``t`` earlier than the previous one (time jumped back: a restarted simulation) or a gap
   ``dt > gap`` re-initialises differentiator and law (``dt = 0``) instead of differentiating
   across the gap;
3. ``ẏ`` from the differentiator, ``(r, ṙ, r̈)`` from the reference at ``t``,
   ``e = r − y``, ``ė = ṙ − ẏ`` (eq 20), law -> raw voltages, saturation to ``±v_max``.

One state (``y`` of shape (2,), what the node calls per sample) runs on Python floats
(:meth:`ControllerCore._update_one`): the same operations in the same order as the NumPy path,
composed of the same kernels (the laws' and differentiators' ``*_one`` methods; NumPy where the
NumPy path calls a transcendental function on an array, ``math`` where it calls ``math``), so the
output is the same bit for bit, without NumPy's per-call cost on 2 values
(``test/controller/test_one_state.py`` compares the two paths; ``_one_state = False`` runs the
NumPy path for one state too).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, NamedTuple

import numpy as np

from heli_common.contract import graph
from heli_model.model import HeliParams, saturate, saturate_scalar
from heli_smc_controller.differentiator import DIFFERENTIATORS, make_differentiator
from heli_smc_controller.laws import (
    LAWS,
    PID,
    BoundaryLayer,
    PaperSuperTwisting,
    ReachingLaw,
    SuperTwisting,
)
from heli_smc_controller.reference import ExternalReference, Reference

__all__ = [
    'BadMeasurement',
    'ControlOutput',
    'ControllerCore',
    'build_nominal',
    'build_law',
    'build_differentiator',
    'build_reference',
    'build_core',
    'controller_defaults',
    'overflowed',
    'state_fields',
]

NODE_NAME = graph.CONTROLLER_NODE

_array = np.array  # one global look-up per (2,) array of the one-state path


class BadMeasurement(ValueError):
    """A measurement that must not reach the output (non-finite, wrong shape)."""


def _all_finite(y: np.ndarray) -> bool:
    """``np.all(np.isfinite(y))``, cheaper: one sum (any NaN or inf makes it non-finite)."""
    if y.shape == (2,):
        return math.isfinite(y[0]) and math.isfinite(y[1])
    return math.isfinite(np.add.reduce(y, axis=None)) or bool(np.all(np.isfinite(y)))


def _broadcast(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``np.broadcast_to(a, shape)`` (read-only view), a itself when it has the shape already."""
    if a.shape == shape:
        return a
    if a.ndim == 1 and a.dtype == float and a.flags.c_contiguous and shape[-1:] == a.shape:
        # the same zero-stride view as broadcast_to, built directly (a third of its cost)
        v = np.ndarray(shape, float, a, 0, (0,) * (len(shape) - 1) + a.strides)
        v.flags.writeable = False
        return v
    return np.broadcast_to(a, shape)


def _broadcast_pairs(pairs, shape: tuple[int, ...]) -> list[np.ndarray]:
    """``[np.broadcast_to(a, shape) for a in pairs]`` for (2,) arrays, as read-only views of one
    stacked copy (one view built instead of one per array)."""
    rows = np.array(pairs, dtype=float)
    v = np.ndarray(
        (len(pairs),) + shape,
        float,
        rows,
        0,
        (rows.strides[0],) + (0,) * (len(shape) - 1) + (rows.strides[1],),
    )
    v.flags.writeable = False
    return list(v)


class ControlOutput(NamedTuple):
    """What one update computed; arrays of shape (..., 2) [pitch, yaw]."""

    t: float
    r: np.ndarray  # reference, rad
    r_dot: np.ndarray  # rad/s
    r_ddot: np.ndarray  # rad/s²
    y: np.ndarray  # measured angles, rad
    y_dot: np.ndarray  # estimated rates, rad/s
    e: np.ndarray  # r − y, rad (eq 20)
    e_dot: np.ndarray  # rad/s
    s: np.ndarray  # sliding variable (eq 21), rad/s (0 for PID)
    u_raw: np.ndarray  # V, before saturation
    u: np.ndarray  # V, saturated
    saturated: np.ndarray  # bool per axis
    reinitialised: bool  # differentiator and law were re-initialised at this sample
    r_set: np.ndarray | None = None  # setpoint: the reference before the prefilter, rad


def controller_defaults() -> dict[str, Any]:
    """The defaults of ``config/controller.yaml`` (flattened names)."""
    from heli_common.contract.params import package_defaults

    return package_defaults('heli_smc_controller', 'controller.yaml', NODE_NAME)


def build_nominal(values: Mapping[str, Any]) -> HeliParams:
    """Nominal model of the equivalent control from the ``model.*`` keys (same as sim.yaml)."""
    return HeliParams.from_mapping(values, prefix='model.')


def _v_max(nominal: HeliParams) -> np.ndarray:
    return np.array([float(nominal.v_max_p), float(nominal.v_max_y)])


def build_law(name: str, values: Mapping[str, Any], nominal: HeliParams):
    """The law ``name`` (one of :data:`~.laws.LAWS`) with its gains from ``values``.

    Raises:
        ValueError: unknown law or invalid gains. KeyError: a gain is missing.
    """
    c = values['surface.c']
    if name == 'reaching_law':
        return ReachingLaw(nominal, c, values['reaching_law.xi'])
    if name == 'paper_super_twisting':
        return PaperSuperTwisting(nominal, c, values['paper_super_twisting.xi'])
    if name == 'super_twisting':
        return SuperTwisting(
            nominal,
            c,
            values['super_twisting.k1'],
            values['super_twisting.k2'],
            values['super_twisting.z_max'],
            _v_max(nominal),
        )
    if name == 'boundary_layer':
        return BoundaryLayer(nominal, c, values['boundary_layer.xi'], values['boundary_layer.phi'])
    if name == 'pid':
        return PID(
            nominal,
            values['pid.kp'],
            values['pid.ki'],
            values['pid.kd'],
            values['pid.i_max'],
            _v_max(nominal),
            bool(values['pid.gravity_ff']),
        )
    msg = f'unknown law {name!r} (one of {", ".join(LAWS)})'
    raise ValueError(msg)


def build_differentiator(values: Mapping[str, Any]):
    """Rate estimator from the ``differentiator.*`` keys."""
    kind = str(values['differentiator.type'])
    if kind not in DIFFERENTIATORS:
        msg = f'differentiator.type must be one of {", ".join(DIFFERENTIATORS)}, got {kind!r}'
        raise ValueError(msg)
    return make_differentiator(
        kind,
        lipschitz=values['differentiator.lipschitz'],
        order=values['differentiator.order'],
        substeps=values['differentiator.substeps'],
        cutoff=values['differentiator.cutoff'],
    )


def build_reference(values: Mapping[str, Any]) -> Reference | ExternalReference:
    """The reference profile of the ``reference.*`` keys
    (``topic``: an :class:`ExternalReference`)."""
    ref = Reference.from_mapping(values, prefix='reference.')
    if ref.profile == 'topic':
        return ExternalReference(ref.initial)
    return ref


class ControllerCore:
    """Reference + differentiator + law + saturation, stepped by sample time.

    Args:
        nominal: nominal model (voltage limits ``v_max_p``, ``v_max_y`` saturate the output).
        law: a law of :mod:`.laws`.
        differentiator: a rate estimator of :mod:`.differentiator`.
        reference: callable ``t -> (r, ṙ, r̈)``.
        gap: s; a longer interval between samples re-initialises differentiator and law.
    """

    #: one state (``y`` of shape (2,)) on Python floats when the law, differentiator and
    #: reference can (:meth:`_update_one`); False: the NumPy path for it too (the tests' reference)
    _one_state = True

    def __init__(self, nominal: HeliParams, law, differentiator, reference, gap: float) -> None:
        if not (gap > 0 and math.isfinite(gap)):
            msg = f'gap must be > 0 s, got {gap}'
            raise ValueError(msg)
        self.nominal = nominal
        self.law = law
        self.differentiator = differentiator
        self.reference = reference
        self.gap = float(gap)
        self.last_t: float | None = None
        self.last: ControlOutput | None = None

    @property
    def law_name(self) -> str:
        return self.law.name

    def reset(self) -> None:
        """Forget the past: the next sample re-initialises differentiator and law."""
        self.last_t = None
        self.last = None
        self.differentiator.reset()
        self.law.reset()

    def replace_law(self, law, keep_state: bool) -> None:
        """Swap the law (live gain change); ``keep_state`` carries its integral states over."""
        state = self.law.state() if keep_state else {}
        law.reset(np.shape(self.last.y)[:-1] if self.last is not None else ())
        law.load_state(state)
        self.law = law

    def replace_differentiator(self, differentiator) -> None:
        """Swap the rate estimator; it initialises at the next sample."""
        self.differentiator = differentiator
        self.last_t = None

    def _setpoint(self, t: float, r: np.ndarray) -> np.ndarray:
        setpoint = getattr(self.reference, 'setpoint', None)
        return r if setpoint is None else setpoint(t)

    def update(self, t: float, y) -> ControlOutput:
        """One sample at time ``t`` (s) with measured angles ``y`` (..., 2), rad.

        Raises:
            BadMeasurement: ``y`` has a non-finite value or is not (..., 2).
        """
        y = np.asarray(y, dtype=float)
        t = float(t)
        shape = y.shape
        if shape == (2,) and self._one_state and self._one_ready():
            return self._update_one(t, y)
        if not shape or shape[-1] != 2:
            msg = f'measurement must be [pitch, yaw], got shape {y.shape}'
            raise BadMeasurement(msg)
        if not (math.isfinite(t) and _all_finite(y)):
            msg = f'non-finite measurement t={t} y={y.tolist()}'
            raise BadMeasurement(msg)
        reinit = False
        if self.last_t is None:
            dt = 0.0
            reinit = True
        elif t == self.last_t and self.last is not None:
            return self.last
        elif t < self.last_t or t - self.last_t > self.gap:
            dt = 0.0
            reinit = True
        else:
            dt = t - self.last_t
        if reinit:
            self.differentiator.reset()
            self.law.reset(y.shape[:-1])
        y_dot = self.differentiator.update(dt, y)
        r, r_dot, r_ddot = self.reference(t)
        e = r - y
        e_dot = r_dot - y_dot
        u_raw = self.law.step(dt, e, e_dot, r_ddot, y, y_dot)
        u = saturate(self.nominal, u_raw)
        refs = (r, r_dot, r_ddot, np.asarray(self._setpoint(t, r)))
        if shape != (2,) and shape[-1:] == (2,) and all(np.shape(a) == (2,) for a in refs):
            refs = _broadcast_pairs(refs, shape)  # a batch: the (2,) reference as (..., 2) views
        else:
            refs = [_broadcast(np.asarray(a), shape) for a in refs]
        out = ControlOutput(
            t=t,
            r=refs[0],
            r_dot=refs[1],
            r_ddot=refs[2],
            y=y,
            y_dot=y_dot,
            e=e,
            e_dot=e_dot,
            s=_broadcast(np.asarray(self.law.s), shape),
            u_raw=u_raw,
            u=u,
            saturated=u != u_raw,
            reinitialised=reinit,
            r_set=refs[3],
        )
        self.last_t = t
        self.last = out
        return out

    def _one_ready(self) -> bool:
        """:meth:`_update_one` can run: law, differentiator and reference of one state (see
        their ``one_state``, ``values_with_setpoint``), the output limits floats."""
        nominal = self.nominal
        return (
            self.law.one_state()
            and self.differentiator.one_state()
            and hasattr(self.reference, 'values_with_setpoint')
            and isinstance(nominal.v_max_p, (int, float))
            and isinstance(nominal.v_max_y, (int, float))
        )

    def _update_one(self, t: float, y: np.ndarray) -> ControlOutput:
        """:meth:`update` for ``y`` of shape (2,), on Python floats (module docstring): the
        same checks, the same output (bit for bit, the same types and shapes)."""
        y0, y1 = y.tolist()
        if not (math.isfinite(t) and math.isfinite(y0) and math.isfinite(y1)):
            msg = f'non-finite measurement t={t} y={[y0, y1]}'
            raise BadMeasurement(msg)
        last_t = self.last_t
        reinit = False
        if last_t is None:
            dt = 0.0
            reinit = True
        elif t == last_t and self.last is not None:
            return self.last
        elif t < last_t or t - last_t > self.gap:
            dt = 0.0
            reinit = True
        else:
            dt = t - last_t
        law = self.law
        if reinit:
            self.differentiator.reset()
            law.reset(())
        yd0, yd1 = self.differentiator.update_one(dt, y, y0, y1)
        ref = self.reference
        r, rd, rdd, r_set = ref.values_with_setpoint(t)
        r0, r1 = r
        e0, e1 = r0 - y0, r1 - y1  # eq 20
        ed0, ed1 = rd[0] - yd0, rd[1] - yd1
        ur0, ur1 = law.step_one(dt, e0, e1, ed0, ed1, rdd[0], rdd[1], y0, yd0, yd1)
        nominal = self.nominal
        u0 = saturate_scalar(ur0, nominal.v_max_p)
        u1 = saturate_scalar(ur1, nominal.v_max_y)
        out = ControlOutput(
            t,
            _array(r),
            _array(rd),
            _array(rdd),
            y,
            _array([yd0, yd1]),
            _array([e0, e1]),
            _array([ed0, ed1]),
            law.s,
            _array([ur0, ur1]),
            _array([u0, u1]),
            _array([u0 != ur0, u1 != ur1]),
            reinit,
            _array(r_set),
        )
        self.last_t = t
        self.last = out
        return out


def build_core(
    values: Mapping[str, Any], law: str | None = None, reference=None
) -> ControllerCore:
    """A :class:`ControllerCore` from flattened parameters
    (the node's, or :func:`controller_defaults`).

    Args:
        values: parameters (``law``, ``model.*``, gains, ``differentiator.*``, ``reference.*``,
            ``control.period``, ``stale.periods``).
        law: override of ``values['law']``.
        reference: override of the reference (any ``t -> (r, ṙ, r̈)`` callable).
    """
    nominal = build_nominal(values)
    name = str(values['law'] if law is None else law)
    gap = float(values['control.period']) * float(values['stale.periods'])
    return ControllerCore(
        nominal,
        build_law(name, values, nominal),
        build_differentiator(values),
        build_reference(values) if reference is None else reference,
        gap,
    )


def overflowed(out: ControlOutput) -> bool:
    """A finite but absurd measurement (e.g. 1e300 rad) overflowed: a non-finite rate estimate,
    sliding variable or raw command. Such an output is not sent, and the core must be
    :meth:`~ControllerCore.reset`, or the differentiator and the law would carry NaN into every
    later command."""
    u, y_dot, s = out.u_raw, out.y_dot, out.s
    if u.shape == y_dot.shape == s.shape == (2,):  # one state: six floats
        u0, u1 = u.tolist()
        d0, d1 = y_dot.tolist()
        s0, s1 = s.tolist()
        return not (
            math.isfinite(u0)
            and math.isfinite(u1)
            and math.isfinite(d0)
            and math.isfinite(d1)
            and math.isfinite(s0)
            and math.isfinite(s1)
        )
    return not all(math.isfinite(float(v)) for a in (u, y_dot, s) for v in a)


def state_fields(out: ControlOutput, u_raw, u) -> tuple[float, float, tuple, bool]:
    """``(u_pitch, u_yaw, pairs, saturated)`` of the answer to one measurement: the command sent
    (as floats), the ControllerState's [pitch, yaw] pairs in
    :data:`heli_common.contract.graph.CONTROLLER_STATE_PAIRS` order, and whether the command
    ``u`` differs from ``u_raw`` (saturation, eqs 27-29's ±v_max).

    ``u_raw``, ``u``: the command before and after saturation (the core's, or the FDI mode's
    compensated one), V.
    """
    u0, u1 = float(u[0]), float(u[1])
    pairs = (
        out.r,
        out.r_dot,
        out.r_ddot,
        out.y,
        out.y_dot,
        out.e,
        out.e_dot,
        out.s,
        u_raw,
        (u0, u1),
        out.r_set,
    )
    return u0, u1, pairs, u0 != float(u_raw[0]) or u1 != float(u_raw[1])
