"""Control laws of the 2-DOF helicopter: the paper's sliding-mode laws,
Levant's super-twisting, baselines.

Pure NumPy (no rclpy). Every law works on arrays with a trailing axis of length 2,
``[pitch, yaw]``, and any leading batch axes ``(...)``: a Monte-Carlo runner can step 1000 closed
loops at once by passing arrays of shape ``(1000, 2)`` (gains may also be batched, shape
broadcastable to ``(..., 2)``; the model parameters of the equivalent control may be batched like
the plant's, see :mod:`heli_model.model`).

API
---
Every law has the same call::

    law = SuperTwisting(nominal, c=[8, 6], k1=[6, 6], k2=[20, 20], z_max=[40, 40],
                        v_max=[24, 15])
    law.reset()                      # (or reset(shape=(1000,))) zero the internal states
    u_raw = law.step(dt, e, e_dot, r_ddot, y, y_dot)

with, all of shape ``(..., 2)`` ``[pitch, yaw]``:

* ``dt``: float, seconds since the previous call (integrators use it; 0 on the first call after
  a reset is fine),
* ``e = r − y`` (rad, eq 20) and ``e_dot = ṙ − ẏ`` (rad/s), from the *estimated* rate,
* ``r_ddot``: reference acceleration r̈ (rad/s²),
* ``y``: measured angles [θ, ψ] (rad) and ``y_dot`` the estimated rates (rad/s): the state
  ``x̂ = [θ, ψ, θ̇, ψ̇]`` at which the equivalent control evaluates J(θ) and q(x̂) (eqs 11–14).

It returns the raw (unsaturated) voltages ``[V_m,p, V_m,y]`` (V), shape ``(..., 2)``. Saturation is
the caller's (:func:`heli_model.model.saturate`); laws with an integral state take the limits
``v_max`` for their anti-windup only. After a step, ``law.s`` holds the sliding variable
``s = c e + ė`` (eq 21) it used (NaN-free), and :meth:`state` / :meth:`load_state` copy the
internal states (to keep them across a live gain change).

Sliding-mode laws (:class:`ReachingLaw`, :class:`PaperSuperTwisting`, :class:`SuperTwisting`,
:class:`BoundaryLayer`) share the equivalent control of eqs 27–29: they ask for the accelerations

    a = c ė + r̈ + v(s)        so that, with a perfect model,   ṡ = c ė + r̈ − ÿ = −v(s),

and obtain the voltages ``u = K⁻¹ (J ⊙ a + q)`` from :func:`heli_model.model.inverse_dynamics`
(the plant's own model code, with the controller's nominal parameters). The laws differ in the
switching term ``v(s)`` only:

=====================  =========================================================  ============
law                    v(s)                                                       equations
=====================  =========================================================  ============
reaching_law           ξ sgn(s)                                                   26–28
paper_super_twisting   1.1 ξ sgn(s) + √ξ √|s| sgn(s)  (printed form, no state)   30–32
super_twisting         k₁ √|s| sgn(s) − z,   ż = −k₂ sgn(s)  (Levant)              SPEC 5
boundary_layer         ξ sat(s/φ)                                                 (baseline)
=====================  =========================================================  ============

:class:`PID` is the per-axis baseline ``u = k_p e + k_i ∫e + k_d ė (+ gravity feed-forward)``.

Scalar kernels
--------------
Beside each law, its switching term (and integral state) on one axis as plain Python on floats,
``*_scalar`` (:data:`SCALAR_KERNELS`): operation for operation the NumPy code, so that
``numba.njit`` compiles the law as it is written here (the compiled Monte-Carlo loop,
:mod:`heli_robustness.compiled`); ``test/controller/test_law_kernels.py`` checks each one
against its NumPy law. The surface (eq 21) and the requested acceleration (eqs 27–28) use
arithmetic only: the NumPy laws evaluate those kernels on their arrays.

One state on floats
-------------------
``law.step_one(dt, e0, e1, ė0, ė1, r̈0, r̈1, θ, θ̇, ψ̇)`` is :meth:`~SlidingModeLaw.step` for one
state (``(2,)`` arrays) on Python floats, composed of the same kernels per axis: it returns the
raw voltages ``(V_p, V_y)`` as floats and leaves ``law.s`` and the integral states as ``step``
does, bit for bit (what the controller node runs per sample, :class:`~.core.ControllerCore`;
``test/controller/test_one_state.py`` compares the two). It runs when ``law.one_state()``: gains
of one law (shape (2,)), states of one state, a nominal model of floats.

Gains are read once (as floats) for it: they are not changed after construction (a live gain
change builds a new law, :meth:`~.core.ControllerCore.replace_law`).

References
----------
The paper: "Pitch and yaw motion control of 2 DoF helicopter subjected to faults using
sliding-mode control" (``shared/paper``), eqs 20–32.
A. Levant, "Sliding order and sliding accuracy in sliding mode control", Int. J. Control 58(6),
1993 (the super-twisting algorithm); J. A. Moreno and M. Osorio, "Strict Lyapunov functions for
the super-twisting algorithm", IEEE TAC 57(4), 2012 (gain conditions).
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np

from heli_model.model import (
    HeliParams,
    equilibrium_scalar,
    equilibrium_voltages,
    inverse_at_scalar,
    inverse_dynamics_at,
)
from heli_model.scalar import clip, sign

__all__ = [
    'LAWS',
    'SlidingSurface',
    'SlidingModeLaw',
    'ReachingLaw',
    'PaperSuperTwisting',
    'SuperTwisting',
    'BoundaryLayer',
    'PID',
    'sat',
    'state_estimate',
    'sat_scalar',
    'sliding_variable_scalar',
    'acceleration_scalar',
    'reaching_law_scalar',
    'paper_super_twisting_scalar',
    'super_twisting_scalar',
    'super_twisting_integral_scalar',
    'boundary_layer_scalar',
    'pid_scalar',
    'pid_integral_scalar',
    'SCALAR_KERNELS',
]

#: Law names accepted by the node's ``law`` parameter (SPEC §5).
LAWS = ('reaching_law', 'paper_super_twisting', 'super_twisting', 'boundary_layer', 'pid')


def _pair(value: Any, name: str, *, positive: bool = False, nonneg: bool = False) -> np.ndarray:
    """A gain as a float array broadcastable to ``(..., 2)``; validated."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(2, float(arr))
    if arr.shape[-1] != 2:
        msg = f'{name} must have 2 values [pitch, yaw], got shape {arr.shape}'
        raise ValueError(msg)
    if not np.all(np.isfinite(arr)):
        msg = f'{name} must be finite, got {arr.tolist()}'
        raise ValueError(msg)
    if positive and np.any(arr <= 0):
        msg = f'{name} must be > 0, got {arr.tolist()}'
        raise ValueError(msg)
    if nonneg and np.any(arr < 0):
        msg = f'{name} must be >= 0, got {arr.tolist()}'
        raise ValueError(msg)
    return arr


def _zeros(shape: tuple[int, ...]) -> np.ndarray:
    """Zero states for a batch of leading shape ``shape``, shape ``shape + (2,)``.

    Batched states are kept axis-major (Fortran order: all pitch values, then all yaw values),
    the layout of :mod:`heli_robustness.batch`'s measurements: a per-axis gain of shape (2,)
    then broadcasts along contiguous runs of B values instead of B runs of 2 (cheaper per
    operation for large B). Results do not depend on the layout.
    """
    return np.zeros(tuple(shape) + (2,), order='F')


def sat(x):
    """Saturation ``sat(x) = clip(x, −1, 1)`` of the boundary layer."""
    return np.minimum(np.maximum(x, -1.0), 1.0)  # = np.clip, without its per-call overhead


def sat_scalar(x: float) -> float:
    """:func:`sat` on a float: ``clip(x, −1, 1)``, NaN kept."""
    return clip(x, -1.0, 1.0)


def state_estimate(y, y_dot) -> np.ndarray:
    """``x̂ = [θ, ψ, θ̇, ψ̇]``, shape (..., 4), from angles ``y`` and rates ``y_dot`` (..., 2)."""
    y = np.asarray(y, dtype=float)
    y_dot = np.asarray(y_dot, dtype=float)
    y, y_dot = np.broadcast_arrays(y, y_dot)
    return np.concatenate([y, y_dot], axis=-1)


class SlidingSurface:
    """Sliding variable ``s = c ⊙ e + ė`` (eq 21) with tracking error ``e = r − y`` (eq 20).

    Args:
        c: slope c_i > 0 per axis, shape broadcastable to (..., 2), 1/s. On the surface
            ``ė = −c e``: the error decays with time constant 1/c (2 % in ln(50)/c ≈ 3.9/c s).
    """

    def __init__(self, c) -> None:
        self.c = _pair(c, 'c', positive=True)

    @staticmethod
    def error(r, y) -> np.ndarray:
        """Tracking error ``e = r − y`` (eq 20), rad."""
        return np.asarray(r, dtype=float) - np.asarray(y, dtype=float)

    def __call__(self, e, e_dot) -> np.ndarray:
        """Sliding variable s (eq 21), rad/s, shape (..., 2)."""
        return sliding_variable_scalar(
            self.c, np.asarray(e, dtype=float), np.asarray(e_dot, dtype=float)
        )


def sliding_variable_scalar(c, e, e_dot):
    """Sliding variable ``s = c e + ė`` (eq 21), rad/s, of one axis: slope ``c`` (1/s), error
    ``e`` (rad, eq 20) and its rate ``ė`` (rad/s); floats or arrays alike."""
    return c * e + e_dot


class SlidingModeLaw:
    """Base of the sliding-mode laws: surface, equivalent control (eqs 27–29), a switching term.

    Subclasses define :meth:`switching` ``v(s, dt)``; the law requests ``a = c ė + r̈ + v`` and
    returns ``u = K⁻¹ (J ⊙ a + q)``.

    Args:
        nominal: the controller's nominal model parameters (the ``model.*`` keys).
        c: sliding-surface slope per axis, 1/s (eq 21).
    """

    name = 'sliding_mode'

    def __init__(self, nominal: HeliParams, c) -> None:
        self.nominal = nominal
        self.surface = SlidingSurface(c)
        self.s = np.zeros(2)
        self.v = np.zeros(2)

    # -- state ----------------------------------------------------------------------------
    def reset(self, shape: tuple[int, ...] = ()) -> None:
        """Zero the internal states for a batch of leading shape ``shape``."""
        self.s = _zeros(shape)
        self.v = _zeros(shape)

    def state(self) -> dict[str, np.ndarray]:
        """Copy of the internal states (empty for memoryless laws)."""
        return {}

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore states from :meth:`state` of a law of the same kind."""

    # -- control --------------------------------------------------------------------------
    def switching(self, s: np.ndarray, dt: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def acceleration(self, e_dot, r_ddot, v) -> np.ndarray:
        """Requested accelerations ``a = c ė + r̈ + v`` (the brackets of eqs 27–28), rad/s²."""
        return acceleration_scalar(
            self.surface.c, np.asarray(e_dot, dtype=float), np.asarray(r_ddot, dtype=float), v
        )

    def equivalent(self, y, y_dot, acc) -> np.ndarray:
        """Voltages ``K⁻¹ (J ⊙ acc + q)`` at ``x̂ = [y, ẏ]`` (eqs 27–29), V."""
        return inverse_dynamics_at(self.nominal, y, y_dot, acc)

    def step(self, dt: float, e, e_dot, r_ddot, y, y_dot) -> np.ndarray:
        """One control step; returns raw voltages ``[V_m,p, V_m,y]``, shape (..., 2), V."""
        s = self.surface(e, e_dot)
        v = self.switching(s, dt)
        self.s, self.v = s, v
        u = self.equivalent(y, y_dot, self.acceleration(e_dot, r_ddot, v))
        self._after(s, u, dt)
        return u

    def _after(self, s: np.ndarray, u: np.ndarray, dt: float) -> None:
        """Hook for laws with states (integration after the output is known)."""

    # -- one state on floats (module docstring) ---------------------------------------------
    @cached_property
    def _one(self) -> tuple | None:
        """The gains as ``[pitch, yaw]`` lists of floats (the surface's c first, then those of
        :attr:`_ONE_GAINS`), or None for batched gains."""
        gains = (self.surface.c, *(getattr(self, n) for n in self._ONE_GAINS))
        return tuple(g.tolist() for g in gains) if all(g.shape == (2,) for g in gains) else None

    #: the gains :meth:`_switching_one` and :meth:`_after_one` read from :attr:`_one`
    _ONE_GAINS: tuple[str, ...] = ()

    def one_state(self) -> bool:
        """:meth:`step_one` can run: gains of one law, a nominal model of floats."""
        return self._one is not None and self.nominal.terms.scalar

    def step_one(self, dt: float, e0, e1, ed0, ed1, rdd0, rdd1, th, thd, psd):
        """:meth:`step` for one state on floats: errors ``e`` (rad), ``ė`` (rad/s), ``r̈``
        (rad/s²) per axis, pitch ``θ`` (rad) and rates ``θ̇, ψ̇`` (rad/s) of ``x̂``; the raw
        voltages ``(V_p, V_y)``. The surface (eq 21), the requested accelerations and the
        equivalent control (eqs 27–29) by the kernels of :meth:`step`."""
        gains = self._one
        c0, c1 = gains[0]
        s0 = sliding_variable_scalar(c0, e0, ed0)
        s1 = sliding_variable_scalar(c1, e1, ed1)
        v0, v1 = self._switching_one(gains, s0, s1)
        self.s, self.v = np.array([s0, s1]), np.array([v0, v1])
        u0, u1 = inverse_at_scalar(
            self.nominal.terms,
            th,
            thd,
            psd,
            acceleration_scalar(c0, ed0, rdd0, v0),
            acceleration_scalar(c1, ed1, rdd1, v1),
        )
        self._after_one(gains, s0, s1, u0, u1, dt)
        return u0, u1

    def _switching_one(self, gains, s0, s1):  # pragma: no cover - abstract
        raise NotImplementedError

    def _after_one(self, gains, s0, s1, u0, u1, dt) -> None:
        """:meth:`_after` on floats (laws with states)."""


def acceleration_scalar(c, e_dot, r_ddot, v):
    """Requested acceleration ``a = c ė + r̈ + v`` (the brackets of eqs 27–28), rad/s², of one
    axis: slope ``c`` (1/s), ``ė`` (rad/s), ``r̈`` (rad/s²) and the switching term ``v``;
    floats or arrays alike. The voltages follow from :func:`heli_model.model.inverse_at_scalar`.
    """
    return c * e_dot + r_ddot + v


class ReachingLaw(SlidingModeLaw):
    """Constant-rate reaching law ``ṡ = −ξ sgn(s)`` (eq 26), control of eqs 27–28.

    Args:
        nominal: nominal model parameters.
        c: surface slope per axis, 1/s.
        xi: switching gain ξ per axis, rad/s² (ṡ rate), ≥ 0.
    """

    name = 'reaching_law'

    def __init__(self, nominal: HeliParams, c, xi) -> None:
        super().__init__(nominal, c)
        self.xi = _pair(xi, 'xi', nonneg=True)

    def switching(self, s, dt):
        return self.xi * np.sign(s)

    _ONE_GAINS = ('xi',)

    def _switching_one(self, gains, s0, s1):
        xi = gains[1]
        return reaching_law_scalar(xi[0], s0), reaching_law_scalar(xi[1], s1)


def reaching_law_scalar(xi: float, s: float) -> float:
    """Switching term ``v = ξ sgn(s)`` of the reaching law (eq 26) on one axis, rad/s²."""
    return xi * sign(s)


class PaperSuperTwisting(SlidingModeLaw):
    """The paper's "super-twisting" law exactly as printed (eqs 30–32).

    ``ṡ = −1.1 ξ sgn(s) − √ξ √|s| sgn(s)``: no integral state, so it is the reaching law with a
    larger, still discontinuous gain (SPEC §7.2); kept for comparison with the paper.

    Args:
        nominal: nominal model parameters.
        c: surface slope per axis, 1/s.
        xi: ξ per axis, ≥ 0 (rad/s² for the 1.1ξ term; √ξ multiplies √|s|).
    """

    name = 'paper_super_twisting'

    def __init__(self, nominal: HeliParams, c, xi) -> None:
        super().__init__(nominal, c)
        self.xi = _pair(xi, 'xi', nonneg=True)
        self._a, self._b = 1.1 * self.xi, np.sqrt(self.xi)  # 1.1 ξ and √ξ, formed once

    def switching(self, s, dt):
        sg = np.sign(s)
        return self._a * sg + self._b * np.sqrt(np.abs(s)) * sg

    _ONE_GAINS = ('_a', '_b')

    def _switching_one(self, gains, s0, s1):
        a, b = gains[1], gains[2]
        return (
            paper_super_twisting_scalar(a[0], b[0], s0),
            paper_super_twisting_scalar(a[1], b[1], s1),
        )


def paper_super_twisting_scalar(a: float, b: float, s: float) -> float:
    """Switching term ``v = 1.1 ξ sgn(s) + √ξ √|s| sgn(s)`` of eqs 30–32 on one axis, rad/s²,
    with ``a = 1.1 ξ`` and ``b = √ξ`` formed once (:class:`PaperSuperTwisting`)."""
    sg = sign(s)
    return a * sg + b * math.sqrt(abs(s)) * sg


class SuperTwisting(SlidingModeLaw):
    """Levant's super-twisting algorithm with anti-windup on its integral state.

    Closed loop (perfect model): ``ṡ = −k₁ √|s| sgn(s) + z``, ``ż = −k₂ sgn(s)``. The control is
    continuous (``z`` integrates the discontinuity), so chattering is far below the first-order
    laws; ``z`` converges to minus any slowly varying lumped perturbation δ of the s-dynamics
    (model error, faults), provided ``|δ̇| ≤ L`` with, e.g., ``k₁ = 1.5 √L``, ``k₂ = 1.1 L``.

    Discretisation: ``z`` is integrated by explicit Euler *after* the output,
    ``z_{k+1} = z_k − k₂ sgn(s_k) dt``. Anti-windup: (i) ``|z| ≤ z_max`` per axis; (ii) conditional
    integration: while the raw voltage of an axis is beyond its limit ``v_max``, ``z`` of that axis
    is not moved in the direction that would push the voltage further out (``∂u/∂z = −K⁻¹ J`` has a
    dominant negative diagonal, so lowering z raises that axis's voltage).

    Args:
        nominal: nominal model parameters.
        c: surface slope per axis, 1/s.
        k1: proportional (√|s|) gain per axis, (rad/s)^½/s.
        k2: integral gain per axis, rad/s³.
        z_max: bound of |z| per axis, rad/s² (> the largest perturbation to be absorbed).
        v_max: voltage limits [V_p, V_y], V (for the conditional integration).
    """

    name = 'super_twisting'

    def __init__(self, nominal: HeliParams, c, k1, k2, z_max, v_max) -> None:
        super().__init__(nominal, c)
        self.k1 = _pair(k1, 'k1', nonneg=True)
        self.k2 = _pair(k2, 'k2', nonneg=True)
        self.z_max = _pair(z_max, 'z_max', nonneg=True)
        self.v_max = _pair(v_max, 'v_max', positive=True)
        self.z = np.zeros(2)
        # formed once: −k₂, the lower bounds
        self._neg_k2, self._neg_z_max, self._neg_v_max = -self.k2, -self.z_max, -self.v_max
        self._sg = self._sg_of = None

    def reset(self, shape: tuple[int, ...] = ()) -> None:
        super().reset(shape)
        self.z = _zeros(shape)

    def state(self):
        return {'z': np.array(self.z, copy=True)}

    def load_state(self, state):
        if 'z' in state:
            self.z = np.clip(np.array(state['z'], dtype=float), -self.z_max, self.z_max)

    def switching(self, s, dt):
        sg = np.sign(s)
        self._sg, self._sg_of = sg, s  # sgn(s) again in _after
        return self.k1 * np.sqrt(np.abs(s)) * sg - self.z

    def _after(self, s, u, dt):
        sg = self._sg if s is self._sg_of else np.sign(s)
        z_dot = self._neg_k2 * sg
        # z down raises the voltage of its axis: freeze while that would deepen saturation.
        over = u > self.v_max
        under = u < self._neg_v_max
        z_dot = np.where((over & (z_dot < 0)) | (under & (z_dot > 0)), 0.0, z_dot)
        self.z = np.minimum(np.maximum(self.z + z_dot * float(dt), self._neg_z_max), self.z_max)

    _ONE_GAINS = ('k1', 'k2', 'z_max', 'v_max')

    def one_state(self) -> bool:
        return self._one is not None and self.nominal.terms.scalar and self.z.shape == (2,)

    def _switching_one(self, gains, s0, s1):
        k1 = gains[1]
        z0, z1 = self.z.tolist()
        return super_twisting_scalar(k1[0], z0, s0), super_twisting_scalar(k1[1], z1, s1)

    def _after_one(self, gains, s0, s1, u0, u1, dt):
        _, _, k2, z_max, v_max = gains
        z0, z1 = self.z.tolist()
        self.z = np.array(
            [
                super_twisting_integral_scalar(z0, s0, u0, dt, k2[0], z_max[0], v_max[0]),
                super_twisting_integral_scalar(z1, s1, u1, dt, k2[1], z_max[1], v_max[1]),
            ]
        )


def super_twisting_scalar(k1: float, z: float, s: float) -> float:
    """Switching term ``v = k₁ √|s| sgn(s) − z`` of the super-twisting law (SPEC 5) on one axis,
    rad/s², with its integral state ``z`` (rad/s²)."""
    return k1 * math.sqrt(abs(s)) * sign(s) - z


def super_twisting_integral_scalar(z, s, u, dt, k2, z_max, v_max):
    """The next ``z`` of one axis (:meth:`SuperTwisting._after`): ``z + ż dt`` with
    ``ż = −k₂ sgn(s)``, held while the raw voltage ``u`` (V) beyond ``±v_max`` would be pushed
    further out, and bounded by ``±z_max``. ``dt`` in s, ``k₂`` in rad/s³, ``z`` in rad/s²."""
    z_dot = -k2 * sign(s)
    if (u > v_max and z_dot < 0) or (u < -v_max and z_dot > 0):
        z_dot = 0.0
    return clip(z + z_dot * dt, -z_max, z_max)


class BoundaryLayer(SlidingModeLaw):
    """Boundary-layer SMC baseline: ``ṡ = −ξ sat(s/φ)`` (continuous inside ``|s| < φ``).

    Args:
        nominal: nominal model parameters.
        c: surface slope per axis, 1/s.
        xi: gain ξ per axis, rad/s², ≥ 0.
        phi: boundary-layer width φ per axis, rad/s, > 0.
    """

    name = 'boundary_layer'

    def __init__(self, nominal: HeliParams, c, xi, phi) -> None:
        super().__init__(nominal, c)
        self.xi = _pair(xi, 'xi', nonneg=True)
        self.phi = _pair(phi, 'phi', positive=True)

    def switching(self, s, dt):
        return self.xi * sat(s / self.phi)

    _ONE_GAINS = ('xi', 'phi')

    def _switching_one(self, gains, s0, s1):
        xi, phi = gains[1], gains[2]
        return boundary_layer_scalar(xi[0], phi[0], s0), boundary_layer_scalar(xi[1], phi[1], s1)


def boundary_layer_scalar(xi: float, phi: float, s: float) -> float:
    """Switching term ``v = ξ sat(s/φ)`` of the boundary-layer baseline on one axis, rad/s²."""
    return xi * sat_scalar(s / phi)


class PID:
    """Per-axis PID baseline ``u = k_p e + k_i ∫e dt + k_d ė (+ u_g(θ))``, with anti-windup.

    ``u_g`` (optional, ``gravity_ff``) is the voltage pair that holds the helicopter still at the
    measured pitch (:func:`heli_model.model.equilibrium_voltages`, eqs 9–14 at rest).
    Anti-windup: the integral of an axis is frozen while its raw voltage is beyond ``v_max`` in the
    direction the error pushes, and ``|k_i ∫e| ≤ i_max``.

    Args:
        nominal: nominal model parameters (only for the feed-forward).
        kp: V/rad, ki: V/(rad·s), kd: V·s/rad, per axis.
        i_max: bound of the integral term |k_i ∫e| per axis, V.
        v_max: voltage limits [V_p, V_y], V.
        gravity_ff: add the equilibrium voltages at the measured pitch.
    """

    name = 'pid'

    def __init__(
        self, nominal: HeliParams, kp, ki, kd, i_max, v_max, gravity_ff: bool = True
    ) -> None:
        self.nominal = nominal
        self.kp = _pair(kp, 'kp', nonneg=True)
        self.ki = _pair(ki, 'ki', nonneg=True)
        self.kd = _pair(kd, 'kd', nonneg=True)
        self.i_max = _pair(i_max, 'i_max', nonneg=True)
        self.v_max = _pair(v_max, 'v_max', positive=True)
        self.gravity_ff = bool(gravity_ff)
        # formed once: the lower bounds and the bound of the stored integral, |∫e| <= i_max/k_i
        self._neg_i_max, self._neg_v_max = -self.i_max, -self.v_max
        self._int_max = np.where(
            self.ki > 0, self.i_max / np.where(self.ki > 0, self.ki, 1.0), 0.0
        )
        self._neg_int_max = -self._int_max
        self.reset()

    def reset(self, shape: tuple[int, ...] = ()) -> None:
        self.integral = _zeros(shape)
        self.s = _zeros(shape)

    def state(self):
        return {'integral': np.array(self.integral, copy=True)}

    def load_state(self, state):
        if 'integral' in state:
            self.integral = np.array(state['integral'], dtype=float)

    def step(self, dt: float, e, e_dot, r_ddot, y, y_dot) -> np.ndarray:
        """One step (``r_ddot`` unused); raw voltages, shape (..., 2), V."""
        e = np.asarray(e, dtype=float)
        e_dot = np.asarray(e_dot, dtype=float)
        self.s = np.zeros(np.broadcast_shapes(e.shape, e_dot.shape))
        i_term = np.minimum(np.maximum(self.ki * self.integral, self._neg_i_max), self.i_max)
        u = self.kp * e + i_term + self.kd * e_dot
        if self.gravity_ff:
            u = u + equilibrium_voltages(self.nominal, np.asarray(y, dtype=float)[..., 0])
        grow = e * float(dt)
        frozen = ((u > self.v_max) & (grow > 0)) | ((u < self._neg_v_max) & (grow < 0))
        integral = self.integral + np.where(frozen, 0.0, grow)
        # clamp the stored integral so that |k_i ∫e| never exceeds i_max
        self.integral = np.minimum(np.maximum(integral, self._neg_int_max), self._int_max)
        return u

    # -- one state on floats (module docstring) ---------------------------------------------
    @cached_property
    def _one(self) -> tuple | None:
        """``(kp, ki, kd, i_max, v_max, ∫e bound)`` as lists of floats, or None (batched)."""
        gains = (self.kp, self.ki, self.kd, self.i_max, self.v_max, self._int_max)
        return tuple(g.tolist() for g in gains) if all(g.shape == (2,) for g in gains) else None

    def one_state(self) -> bool:
        """:meth:`step_one` can run: gains and integral of one law, and a nominal model of
        floats for the feed-forward."""
        return (
            self._one is not None
            and self.integral.shape == (2,)
            and (not self.gravity_ff or self.nominal.terms.scalar)
        )

    def step_one(self, dt: float, e0, e1, ed0, ed1, rdd0, rdd1, th, thd, psd):
        """:meth:`step` for one state on floats (:meth:`SlidingModeLaw.step_one`'s arguments;
        ``r̈``, ``θ̇``, ``ψ̇`` unused): :func:`pid_scalar`, the feed-forward
        (:func:`heli_model.model.equilibrium_scalar`), :func:`pid_integral_scalar` per axis."""
        kp, ki, kd, i_max, v_max, int_max = self._one
        i0, i1 = self.integral.tolist()
        self.s = np.zeros(2)
        u0 = pid_scalar(kp[0], ki[0], kd[0], i_max[0], i0, e0, ed0)
        u1 = pid_scalar(kp[1], ki[1], kd[1], i_max[1], i1, e1, ed1)
        if self.gravity_ff:
            g0, g1 = equilibrium_scalar(self.nominal.terms, th)
            u0, u1 = u0 + g0, u1 + g1
        self.integral = np.array(
            [
                pid_integral_scalar(i0, e0, u0, dt, v_max[0], int_max[0]),
                pid_integral_scalar(i1, e1, u1, dt, v_max[1], int_max[1]),
            ]
        )
        return u0, u1


def pid_scalar(kp, ki, kd, i_max, integral, e, e_dot):
    """The PID's voltage of one axis before the feed-forward (:meth:`PID.step`), V:
    ``k_p e + clip(k_i ∫e, ±i_max) + k_d ė``, with the stored integral ``∫e`` (rad·s). The
    feed-forward, when on, is :func:`heli_model.model.equilibrium_scalar` at the measured pitch."""
    return kp * e + clip(ki * integral, -i_max, i_max) + kd * e_dot


def pid_integral_scalar(integral, e, u, dt, v_max, int_max):
    """The next stored integral ``∫e`` of one axis (:meth:`PID.step`), rad·s: ``e dt`` added
    unless the voltage ``u`` (V, with the feed-forward) is beyond ``±v_max`` in the direction
    the error pushes, then bounded by ``±int_max`` (``i_max/k_i``, 0 when ``k_i = 0``)."""
    grow = e * dt
    frozen = (u > v_max and grow > 0) or (u < -v_max and grow < 0)
    return clip(integral + (0.0 if frozen else grow), -int_max, int_max)


#: The scalar kernels of this module (what :mod:`heli_robustness.compiled` compiles).
SCALAR_KERNELS = (
    sat_scalar,
    sliding_variable_scalar,
    acceleration_scalar,
    reaching_law_scalar,
    paper_super_twisting_scalar,
    super_twisting_scalar,
    super_twisting_integral_scalar,
    boundary_layer_scalar,
    pid_scalar,
    pid_integral_scalar,
)
