"""Nonlinear model of the Quanser-type 2-DOF helicopter (pure NumPy, no rclpy).

State ``x = [θ, ψ, θ̇, ψ̇]`` (rad, rad/s), input ``u = [V_m,p, V_m,y]`` (V), external torque
``w = [w_θ, w_ψ]`` (N·m). Every function broadcasts over leading axes: ``x`` may have shape
``(..., 4)`` and every field of :class:`HeliParams` may be an array broadcastable to ``x[..., 0]``,
which is how Monte-Carlo batches run.

This module is the one definition of eqs 7–15: the plant integrates it with the true parameters,
the controllers' equivalent control inverts it with the nominal ones (:func:`inverse_dynamics`).
The equations are written once, as the **scalar kernels** ``*_scalar`` (:data:`SCALAR_KERNELS`:
:func:`inertia_scalar`, :func:`forces_scalar`, :func:`accel_scalar`, :func:`torques_scalar`,
:func:`rk4_scalar`, :func:`inverse_scalar`, and around them the encoder and the saturation),
with the parameter combinations formed once per parameter set (:class:`ModelTerms`). They are
plain Python on floats (:mod:`math`, :mod:`.scalar`), so ``numba.njit`` compiles them as they are
(the compiled Monte-Carlo loop, :mod:`heli_robustness.compiled`); the equations' kernels use
arithmetic only, so the NumPy paths run the very same functions on arrays: one state on Python
floats, batches on NumPy arrays, and the Monte-Carlo loop on a batch held as rows
``[θ; ψ; θ̇; ψ̇]`` in preallocated buffers (:class:`BatchRK4`), bit for bit what
:func:`rk4_step` gives. A kernel's ``k`` is a :class:`ModelTerms` or any object with its
attributes (the compiled loop's named tuple). On Python floats, :func:`math.sin` raises
ValueError for an infinite angle where NumPy and the compiled kernels give NaN: the float paths
are for finite states (a diverged batch run is the compiled loop's, which flags it).

References
----------
The paper: "Pitch and yaw motion control of 2 DoF helicopter subjected to faults using
sliding-mode control" (``shared/paper``), eqs 2–3 (energy), 7–14 (motion), 15 (state space).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import Any, Mapping

import numpy as np

from heli_model.scalar import clip, rint

__all__ = [
    'HeliParams',
    'ModelTerms',
    'DAMPING_ALIASES',
    'inertia',
    'generalized_forces',
    'input_matrix',
    'dynamics',
    'rk4_step',
    'BatchRK4',
    'inverse_dynamics',
    'inverse_dynamics_at',
    'equilibrium_voltages',
    'energy',
    'linearize',
    'saturate',
    'quantize',
    'inertia_scalar',
    'forces_scalar',
    'accel_scalar',
    'torques_scalar',
    'rk4_scalar',
    'inverse_scalar',
    'inverse_at_scalar',
    'equilibrium_scalar',
    'saturate_scalar',
    'quantize_scalar',
    'SCALAR_KERNELS',
]

#: Parameter names as in the params file, with their paper symbol and unit.
PARAM_DOC = {
    'k_pp': 'K_pp, pitch torque from the pitch propeller, N·m/V',
    'k_yy': 'K_yy, yaw torque from the yaw propeller, N·m/V',
    'k_py': 'K_py, pitch torque from the yaw propeller, N·m/V',
    'k_yp': 'K_yp, yaw torque from the pitch propeller, N·m/V',
    'b_p': 'B_p, viscous damping about the pitch axis, N·m·s/rad',
    'b_y': 'B_y, viscous damping about the yaw axis, N·m·s/rad',
    'm_heli': 'm_heli, total moving mass, kg',
    'l_cm': 'l_cm, centre-of-mass distance from the pitch axis, m',
    'j_eq_p': 'J_eq,p, moment of inertia about the pitch axis, kg·m²',
    'j_eq_y': 'J_eq,y, moment of inertia about the yaw axis, kg·m²',
    'g': 'g, gravitational acceleration, m/s²',
    'v_max_p': 'V_p limit, pitch motor voltage bound (±), V',
    'v_max_y': 'V_y limit, yaw motor voltage bound (±), V',
}

#: Fallback keys of :meth:`HeliParams.from_mapping`:
#: the sim's live damping parameters are B_p, B_y.
DAMPING_ALIASES = {'b_p': 'damping.pitch', 'b_y': 'damping.yaw'}


@dataclass(frozen=True)
class HeliParams:
    """Physical parameters (paper Table 1; SPEC §3 gives the manufacturer's values).

    Fields are floats or arrays broadcastable against the state batch. No defaults here:
    values come from the params file (``config/sim.yaml``) via :meth:`from_mapping`.
    """

    k_pp: Any
    k_yy: Any
    k_py: Any
    k_yp: Any
    b_p: Any
    b_y: Any
    m_heli: Any
    l_cm: Any
    j_eq_p: Any
    j_eq_y: Any
    g: Any
    v_max_p: Any
    v_max_y: Any

    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any], prefix: str = '', aliases: Mapping[str, str] | None = None
    ) -> 'HeliParams':
        """Build from a (flattened) parameter mapping, e.g. ``{'model.k_pp': 0.204, ...}``.

        The damping coefficients may also come under the sim's live parameter names: when
        ``prefix + 'b_p'`` (``b_y``) is absent, ``damping.pitch`` (``damping.yaw``) is used
        (:data:`DAMPING_ALIASES`), so the sim's params file holds B_p, B_y once while a
        controller's file with ``model.b_p``/``model.b_y`` keeps working.

        Args:
            values: flattened parameters (dotted names).
            prefix: prefix of the model names, e.g. ``'model.'``.
            aliases: field -> fallback key used when ``prefix + field`` is missing
                (default :data:`DAMPING_ALIASES`; ``{}`` disables the fallback).

        Raises:
            KeyError: a parameter is missing.
            ValueError: a parameter is not finite or physically impossible.
        """
        aliases = DAMPING_ALIASES if aliases is None else aliases
        kw = {}
        for f in fields(cls):
            key = prefix + f.name
            if key not in values and aliases.get(f.name) in values:
                key = aliases[f.name]
            if key not in values:
                msg = f'missing model parameter {key}'
                raise KeyError(msg)
            kw[f.name] = values[key]
        params = cls(**kw)
        params.validate()
        return params

    def validate(self) -> None:
        """Raise ValueError if a value is non-finite or out of its physical range."""
        for f in fields(self):
            v = np.asarray(getattr(self, f.name), dtype=float)
            if not np.all(np.isfinite(v)):
                raise ValueError(f'{f.name} must be finite')
            if f.name in ('b_p', 'b_y'):
                if np.any(v < 0):
                    raise ValueError(f'{f.name} must be >= 0 (damping), got {v}')
            elif np.any(v <= 0):
                raise ValueError(f'{f.name} must be > 0, got {v}')
        det = np.asarray(self.k_pp * self.k_yy - self.k_py * self.k_yp)
        if np.any(np.abs(det) < 1e-12):
            raise ValueError('input matrix [[k_pp, k_py], [k_yp, k_yy]] is singular')

    def replace(self, **changes: Any) -> 'HeliParams':
        """A copy with some fields changed (e.g. a damping fault)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @cached_property
    def terms(self) -> 'ModelTerms':
        """The parameter combinations of the equations (:class:`ModelTerms`), formed on first use.

        Cached: array fields must not be changed in place (make a new set with :meth:`replace`).
        """
        return ModelTerms(self)


class ModelTerms:
    """Parameter combinations of eqs 9–14 and 27–29, formed once per parameter set.

    Each combination is computed with the same operations, in the same order, as the equations'
    terms (``m_heli·g·l_cm`` as ``(m_heli·g)·l_cm``, ``J_θ = J_eq,p + m l²``), so using them
    changes no result: it only saves re-deriving them at every evaluation. Attributes are
    floats, or arrays of shape (B,) where the parameters are batched. Get them from
    :attr:`HeliParams.terms` (cached per parameter set).
    """

    __slots__ = (
        'ml2',
        'mgl',
        'two_ml2',
        'j_th',
        'j_eq_y',
        'b_p',
        'b_y',
        'k_pp',
        'k_py',
        'k_yp',
        'k_yy',
        'neg_k_yp',
        'k_inv',
        'scalar',
        'v_hi',
        'v_lo',
    )

    def __init__(self, p: 'HeliParams') -> None:
        self.ml2 = p.m_heli * p.l_cm**2  # m l² (eqs 11–14)
        self.mgl = p.m_heli * p.g * p.l_cm  # m g l (gravity, eq 13)
        self.two_ml2 = 2.0 * self.ml2  # Coriolis, eq 14
        self.j_th = p.j_eq_p + self.ml2  # J_θ (eq 11), independent of θ
        self.j_eq_y = p.j_eq_y
        self.b_p, self.b_y = p.b_p, p.b_y
        self.k_pp, self.k_py, self.k_yp, self.k_yy = p.k_pp, p.k_py, p.k_yp, p.k_yy
        self.neg_k_yp = -p.k_yp
        self.k_inv = 1.0 / (p.k_pp * p.k_yy - p.k_py * p.k_yp)  # K_1 (eq 29)
        #: every parameter a Python number: one state can run on floats (see _scalar_case)
        self.scalar = all(isinstance(getattr(p, f.name), (int, float)) for f in fields(p))
        lim = np.stack(
            np.broadcast_arrays(
                np.asarray(p.v_max_p, dtype=float), np.asarray(p.v_max_y, dtype=float)
            ),
            axis=-1,
        )
        lim = np.asfortranarray(lim)  # batched: axis-major like the batched commands
        self.v_hi, self.v_lo = lim, -lim  # saturation bounds, shape (..., 2)


# -- the scalar kernels of eqs 9–15 (floats; the NumPy paths run them on arrays) ---------------
def inertia_scalar(k: ModelTerms, c):
    """``J_θ`` (eq 11) and ``J_ψ`` (eq 12), kg·m², from ``c = cos θ``; floats or arrays alike.

    ``J_θ`` does not depend on θ: it is returned as is (a float or the parameters' shape).
    """
    return k.j_th, k.j_eq_y + k.ml2 * c * c


def forces_scalar(k: ModelTerms, s, c, thd, psd):
    """``q_θ`` (eq 13) and ``q_ψ`` (eq 14), N·m, from ``s = sin θ``, ``c = cos θ`` and the rates
    ``θ̇, ψ̇`` (rad/s); floats or arrays alike."""
    sc = s * c
    q_theta = k.b_p * thd + k.mgl * c + k.ml2 * sc * psd * psd
    q_psi = k.b_y * psd - k.two_ml2 * sc * thd * psd
    return q_theta, q_psi


def accel_scalar(k: ModelTerms, s, c, thd, psd, t_th, t_ps):
    """``(θ̈, ψ̈)`` of eqs 9–10, rad/s², given the total torques ``t_θ, t_ψ`` (N·m); floats or
    arrays alike.

    The one definition of the accelerations: the single-state path (floats), the array path of
    :func:`dynamics` / :func:`rk4_step`, :class:`BatchRK4` and the compiled loop all evaluate it.
    """
    j_th, j_ps = inertia_scalar(k, c)
    q_th, q_ps = forces_scalar(k, s, c, thd, psd)
    return (t_th - q_th) / j_th, (t_ps - q_ps) / j_ps


def inertia(p: HeliParams, theta):
    """Effective inertias ``J_θ`` (eq 11) and ``J_ψ(θ)`` (eq 12), kg·m², shaped like ``theta``."""
    c = np.cos(theta)
    j_th, j_ps = inertia_scalar(p.terms, c)
    return j_th + 0.0 * c, j_ps


def generalized_forces(p: HeliParams, x):
    """Damping, gravity and Coriolis terms ``q_θ`` (eq 13) and ``q_ψ`` (eq 14), N·m.

    Args:
        x: ndarray, shape (..., 4), ``[θ, ψ, θ̇, ψ̇]``; the rates may be estimates.
    """
    x = np.asarray(x, dtype=float)
    th = x[..., 0]
    return forces_scalar(p.terms, np.sin(th), np.cos(th), x[..., 2], x[..., 3])


def _scalar_case(p: HeliParams, x, u, w) -> bool:
    """True for one state (shape (4,)) with float parameters: the pure-Python fast path.

    NumPy's per-call overhead on 0-d arrays dominates a single 2-DOF state, so
    :func:`dynamics` and :func:`rk4_step` evaluate the same eqs 9–14 helpers on Python floats.
    """
    return (
        p.terms.scalar
        and np.shape(x) == (4,)
        and np.shape(u) == (2,)
        and (w is None or np.shape(w) == (2,))
    )


def torques_scalar(k: ModelTerms, up, uy):
    """Propeller torques ``K u`` of eqs 9–10, N·m, for the voltages ``V_m,p, V_m,y`` (V); floats
    or arrays alike."""
    return k.k_pp * up + k.k_py * uy, k.k_yp * up + k.k_yy * uy


def _scalar_torques(k: ModelTerms, u, w):
    t_th, t_ps = torques_scalar(k, float(u[0]), float(u[1]))
    if w is not None:
        t_th += float(w[0])
        t_ps += float(w[1])
    return t_th, t_ps


def input_matrix(p: HeliParams):
    """Thrust-torque matrix ``K = [[K_pp, K_py], [K_yp, K_yy]]`` of eqs 9–10, shape (..., 2, 2)."""
    k = np.stack(np.broadcast_arrays(p.k_pp, p.k_py, p.k_yp, p.k_yy), axis=-1)
    return k.reshape(k.shape[:-1] + (2, 2))


def _torques(k: ModelTerms, u, w=None):
    """Torques ``K u (+ w)`` of eqs 9–10 for voltages ``u`` (..., 2), as two arrays (...,)."""
    u = np.asarray(u, dtype=float)
    t_th, t_ps = torques_scalar(k, u[..., 0], u[..., 1])
    if w is not None:
        w = np.asarray(w, dtype=float)
        t_th = t_th + w[..., 0]
        t_ps = t_ps + w[..., 1]
    return t_th, t_ps


def dynamics(p: HeliParams, x, u, w=None):
    """State derivative ``ẋ = f(x) + g(x) u`` of eq 15 (eqs 9–10 solved for the accelerations).

    Args:
        x: ndarray, shape (..., 4), rad and rad/s.
        u: ndarray, shape (..., 2), motor voltages [V_m,p, V_m,y], V (applied as given).
        w: ndarray, shape (..., 2) or None, external torques [w_θ, w_ψ], N·m.

    Returns:
        ndarray, shape (..., 4).
    """
    k = p.terms
    if _scalar_case(p, x, u, w):
        th, _, thd, psd = (float(v) for v in x)
        thdd, psdd = accel_scalar(
            k, math.sin(th), math.cos(th), thd, psd, *_scalar_torques(k, u, w)
        )
        return np.array([thd, psd, thdd, psdd])
    x = np.asarray(x, dtype=float)
    th = x[..., 0]
    t_th, t_ps = _torques(k, u, w)
    thdd, psdd = accel_scalar(k, np.sin(th), np.cos(th), x[..., 2], x[..., 3], t_th, t_ps)
    return np.stack(np.broadcast_arrays(x[..., 2], x[..., 3], thdd, psdd), axis=-1)


def rk4_scalar(
    k: ModelTerms,
    th,
    ps,
    thd,
    psd,
    t_th,
    t_ps,
    h: float,
    substeps: int,
    sin=math.sin,
    cos=math.cos,
):
    """``substeps`` classical RK4 steps of ``h`` seconds of eq 15 (the accelerations of eqs 9–10,
    :func:`accel_scalar`), torques ``t_θ, t_ψ`` (N·m) held; floats or arrays alike.

    ``sin``/``cos`` are :mod:`math`'s for floats (the default), NumPy's for arrays
    (:func:`rk4_step`). Returns ``(θ, ψ, θ̇, ψ̇)`` at ``t + substeps·h``, rad and rad/s.
    """
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(substeps):
        a1, b1 = accel_scalar(k, sin(th), cos(th), thd, psd, t_th, t_ps)
        th2, v2, r2 = th + h2 * thd, thd + h2 * a1, psd + h2 * b1
        a2, b2 = accel_scalar(k, sin(th2), cos(th2), v2, r2, t_th, t_ps)
        th3, v3, r3 = th + h2 * v2, thd + h2 * a2, psd + h2 * b2
        a3, b3 = accel_scalar(k, sin(th3), cos(th3), v3, r3, t_th, t_ps)
        th4, v4, r4 = th + h * v3, thd + h * a3, psd + h * b3
        a4, b4 = accel_scalar(k, sin(th4), cos(th4), v4, r4, t_th, t_ps)
        th = th + h6 * (thd + 2.0 * v2 + 2.0 * v3 + v4)
        ps = ps + h6 * (psd + 2.0 * r2 + 2.0 * r3 + r4)
        thd = thd + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        psd = psd + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    return th, ps, thd, psd


def rk4_step(p: HeliParams, x, u, dt: float, w=None, substeps: int = 1):
    """Advance ``x`` by ``dt`` seconds with ``substeps`` classical RK4 steps, ``u`` and ``w`` held.

    Args:
        x: ndarray, shape (..., 4), rad and rad/s.
        u: ndarray, shape (..., 2), V; w: ndarray, shape (..., 2) or None, N·m.
        dt: step, s. substeps: RK4 steps of ``dt/substeps`` each.

    Returns:
        ndarray, shape (..., 4): the state at ``t + dt``.
    """
    h = dt / substeps
    k = p.terms
    if _scalar_case(p, x, u, w):
        th, ps, thd, psd = (float(v) for v in x)
        return np.array(rk4_scalar(k, th, ps, thd, psd, *_scalar_torques(k, u, w), h, substeps))
    x = np.asarray(x, dtype=float)
    t_th, t_ps = _torques(k, u, w)
    out = rk4_scalar(
        k, x[..., 0], x[..., 1], x[..., 2], x[..., 3], t_th, t_ps, h, substeps, np.sin, np.cos
    )
    return np.stack(np.broadcast_arrays(*out), axis=-1)


class BatchRK4:
    """:func:`rk4_step` for a batch held as rows ``X = [θ; ψ; θ̇; ψ̇]``, shape (4, B), in place.

    The same scheme and the same :func:`_accel` (eqs 9–14), so ``X`` ends bit for bit where
    ``rk4_step`` takes ``X.T``; what it saves is allocation and copies. Each stage ``i`` has a
    buffer of rows ``[θ, ψ, θ̇, ψ̇, θ̈, ψ̈]``, allocated once: the stage state is rows 0–3, its
    slope ``k_i = [θ̇, ψ̇, θ̈, ψ̈]`` rows 2–5 (the velocities serve both, not copied), and each
    RK4 combination is one operation on four rows (the batched closed loop's plant step,
    :mod:`heli_robustness.batch`).

    Args:
        size: B, runs of the batch.
    """

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self._stage = [np.empty((6, self.size)) for _ in range(4)]
        self._sin, self._cos = np.empty(self.size), np.empty(self.size)
        self._sum = np.empty((4, self.size))
        self._tmp = np.empty((4, self.size))

    def step(self, p: HeliParams, X: np.ndarray, u, dt: float, substeps: int = 1, w=None) -> None:
        """Advance ``X`` (shape (4, B), C-contiguous, changed in place) by ``dt`` seconds.

        Args:
            p: parameters, fields floats or shape (B,).
            u: voltages, shape (B, 2) (or broadcastable), V, held; w: torques or None, N·m.
        """
        k = p.terms
        t_th, t_ps = _torques(k, u, w)
        h = dt / substeps
        h2, h6 = 0.5 * h, h / 6.0
        b1, b2, b3, b4 = self._stage
        k1, k2, k3, k4 = b1[2:6], b2[2:6], b3[2:6], b4[2:6]
        sn, cs, acc, tmp = self._sin, self._cos, self._sum, self._tmp
        mul, add, sin, cos = np.multiply, np.add, np.sin, np.cos
        for _ in range(substeps):
            b1[2:4] = X[2:4]  # stage 1 is X itself; its slope needs the velocities beside θ̈, ψ̈
            b1[4], b1[5] = accel_scalar(
                k, sin(X[0], out=sn), cos(X[0], out=cs), X[2], X[3], t_th, t_ps
            )
            add(X, mul(h2, k1, out=tmp), out=b2[0:4])
            b2[4], b2[5] = accel_scalar(
                k, sin(b2[0], out=sn), cos(b2[0], out=cs), b2[2], b2[3], t_th, t_ps
            )
            add(X, mul(h2, k2, out=tmp), out=b3[0:4])
            b3[4], b3[5] = accel_scalar(
                k, sin(b3[0], out=sn), cos(b3[0], out=cs), b3[2], b3[3], t_th, t_ps
            )
            add(X, mul(h, k3, out=tmp), out=b4[0:4])
            b4[4], b4[5] = accel_scalar(
                k, sin(b4[0], out=sn), cos(b4[0], out=cs), b4[2], b4[3], t_th, t_ps
            )
            # X += h/6 (k1 + 2 k2 + 2 k3 + k4), summed left to right as rk4_step does
            add(k1, mul(2.0, k2, out=tmp), out=acc)
            acc += mul(2.0, k3, out=tmp)
            acc += k4
            acc *= h6
            X += acc


def inverse_dynamics(p: HeliParams, x, acc):
    """Voltages that give the accelerations ``acc = [θ̈, ψ̈]`` in state ``x`` (eqs 27–29).

    Solves ``K u = J ⊙ acc + q`` for ``u``; with ``acc = c ė + r̈ + ξ sgn(s)`` this is the
    paper's eq 27–28, ``K⁻¹`` written out with ``K_1 = 1/(K_pp K_yy − K_py K_yp)`` (eq 29).

    Args:
        x: ndarray, shape (..., 4), state (rates may be estimates).
        acc: ndarray, shape (..., 2), desired accelerations, rad/s².

    Returns:
        ndarray, shape (..., 2), unsaturated voltages, V.
    """
    x = np.asarray(x, dtype=float)
    return inverse_dynamics_at(p, x[..., 0:2], x[..., 2:4], acc)


def inverse_scalar(k: ModelTerms, s, c, thd, psd, a_th, a_ps):
    """``(V_p, V_y)`` of eqs 27–29, V, that give the accelerations ``a_θ, a_ψ`` (rad/s²) at
    ``s = sin θ``, ``c = cos θ`` and the rates ``θ̇, ψ̇``; floats or arrays alike.

    ``K u = J ⊙ a + q`` solved with ``K_1 = 1/(K_pp K_yy − K_py K_yp)`` (eq 29), from the same
    :func:`inertia_scalar` and :func:`forces_scalar` as the plant's accelerations.
    """
    j_th, j_ps = inertia_scalar(k, c)
    q_th, q_ps = forces_scalar(k, s, c, thd, psd)
    r_th = j_th * a_th + q_th
    r_ps = j_ps * a_ps + q_ps
    return (
        k.k_inv * (k.k_yy * r_th - k.k_py * r_ps),
        k.k_inv * (k.neg_k_yp * r_th + k.k_pp * r_ps),
    )


def inverse_at_scalar(k: ModelTerms, th, thd, psd, a_th, a_ps):
    """:func:`inverse_scalar` at the pitch ``θ`` (rad) itself, on floats: the equivalent control
    of eqs 27–29 at ``x̂ = [θ, ψ, θ̇, ψ̇]`` (:func:`inverse_dynamics_at` for one state)."""
    return inverse_scalar(k, math.sin(th), math.cos(th), thd, psd, a_th, a_ps)


def equilibrium_scalar(k: ModelTerms, th):
    """Voltages ``(V_p, V_y)`` that hold the helicopter at rest at pitch ``θ`` (rad), on floats:
    eqs 9–14 with zero rates and accelerations (:func:`equilibrium_voltages` for one pitch)."""
    zero = 0.0 * th
    return inverse_scalar(k, math.sin(th), math.cos(th), zero, zero, 0.0, 0.0)


def _pair_out(a, b, like_shape):
    """``stack([a, b], axis=-1)`` for per-axis results, shape (..., 2), axis-major (Fortran order).

    Each axis's values are then one contiguous run, the layout the batched laws keep
    (:mod:`heli_smc_controller.laws`); the values do not depend on it.
    """
    shape = np.broadcast_shapes(np.shape(a), np.shape(b), tuple(like_shape)[:-1]) + (2,)
    out = np.empty(shape, order='F')
    out[..., 0] = a
    out[..., 1] = b
    return out


def inverse_dynamics_at(p: HeliParams, y, y_dot, acc):
    """:func:`inverse_dynamics` at ``x̂ = [y, ẏ]`` without building ``x̂`` (what the laws call).

    Args:
        y: shape (..., 2), angles ``[θ, ψ]`` (only θ enters), rad.
        y_dot: shape (..., 2), rates ``[θ̇, ψ̇]``, rad/s.
        acc: shape (..., 2), desired accelerations, rad/s².

    Returns:
        ndarray, shape (..., 2) (the broadcast of the inputs and parameters), V.
    """
    k = p.terms
    if k.scalar and np.shape(y) == (2,) and np.shape(y_dot) == (2,) and np.shape(acc) == (2,):
        return np.array(  # one state: Python floats (see _scalar_case)
            inverse_at_scalar(
                k, float(y[0]), float(y_dot[0]), float(y_dot[1]), float(acc[0]), float(acc[1])
            )
        )
    y = np.asarray(y, dtype=float)
    y_dot = np.asarray(y_dot, dtype=float)
    acc = np.asarray(acc, dtype=float)
    th = y[..., 0]
    v_p, v_y = inverse_scalar(
        k, np.sin(th), np.cos(th), y_dot[..., 0], y_dot[..., 1], acc[..., 0], acc[..., 1]
    )
    return _pair_out(v_p, v_y, np.shape(y))


def equilibrium_voltages(p: HeliParams, theta, psi=0.0):
    """Voltages that hold the helicopter at rest at pitch ``theta`` (rad), shape (..., 2)."""
    k = p.terms
    theta = np.asarray(theta, dtype=float)
    if k.scalar and theta.ndim == 0 and np.ndim(psi) == 0:  # one pitch: Python floats
        return np.array(equilibrium_scalar(k, float(theta)))
    zero = 0.0 * theta  # at rest: θ̇ = ψ̇ = 0, zero accelerations
    v_p, v_y = inverse_scalar(k, np.sin(theta), np.cos(theta), zero, zero, 0.0, 0.0)
    return _pair_out(v_p, v_y, np.shape(psi) + (2,))


def energy(p: HeliParams, x):
    """Total mechanical energy ``T + V`` of eqs 2–3, J."""
    x = np.asarray(x, dtype=float)
    th, thd, psd = x[..., 0], x[..., 2], x[..., 3]
    ml2 = p.m_heli * p.l_cm**2
    t = (
        0.5 * p.j_eq_p * thd**2
        + 0.5 * p.j_eq_y * psd**2
        + 0.5 * ml2 * (thd**2 + psd**2 * np.cos(th) ** 2)
    )
    v = p.m_heli * p.g * np.sin(th) * p.l_cm
    return t + v


def linearize(p: HeliParams, x0, u0, eps: float = 1e-6):
    """Jacobians ``A = ∂f/∂x`` (4×4) and ``B = ∂f/∂u`` (4×2) at ``(x0, u0)``
    by central differences."""
    x0 = np.asarray(x0, dtype=float)
    u0 = np.asarray(u0, dtype=float)
    a = np.zeros((4, 4))
    b = np.zeros((4, 2))
    for i in range(4):
        d = np.zeros(4)
        d[i] = eps
        a[:, i] = (dynamics(p, x0 + d, u0) - dynamics(p, x0 - d, u0)) / (2 * eps)
    for i in range(2):
        d = np.zeros(2)
        d[i] = eps
        b[:, i] = (dynamics(p, x0, u0 + d) - dynamics(p, x0, u0 - d)) / (2 * eps)
    return a, b


def saturate_scalar(u, v_max):
    """One voltage ``u`` (V) clipped to ``±v_max`` (V), NaN kept: the saturation of
    :func:`saturate` (``np.minimum(np.maximum(u, −v_max), v_max)``) on floats."""
    return clip(u, -v_max, v_max)


def saturate(p: HeliParams, u):
    """Clip voltages to ``±[V_p, V_y]`` (SPEC §3: ±24 V pitch, ±15 V yaw)."""
    if (
        np.shape(u) == (2,)
        and isinstance(p.v_max_p, (int, float))
        and isinstance(p.v_max_y, (int, float))
    ):  # one command: skip NumPy's overhead
        return np.array(
            [saturate_scalar(float(u[0]), p.v_max_p), saturate_scalar(float(u[1]), p.v_max_y)]
        )
    k = p.terms
    return np.minimum(np.maximum(np.asarray(u, dtype=float), k.v_lo), k.v_hi)  # = np.clip, cheaper


def quantize_scalar(angle, res):
    """Encoder reading of one angle (rad): rounded to the nearest multiple of the resolution
    ``res = 2π/counts`` (rad), ties to even, as :func:`quantize`."""
    return rint(angle / res) * res


def quantize(angles, counts_per_rev):
    """Encoder reading: angles rounded to ``2π/counts`` (rad);
    counts shape broadcast to (..., 2)."""
    res = 2.0 * np.pi / np.asarray(counts_per_rev, dtype=float)
    return (
        np.rint(np.asarray(angles, dtype=float) / res) * res
    )  # rint = round to nearest even, as np.round


#: The scalar kernels of this module (what :mod:`heli_robustness.compiled` compiles; the helpers
#: of :mod:`heli_model.scalar` they call are listed there).
SCALAR_KERNELS = (
    inertia_scalar,
    forces_scalar,
    accel_scalar,
    torques_scalar,
    rk4_scalar,
    inverse_scalar,
    inverse_at_scalar,
    equilibrium_scalar,
    saturate_scalar,
    quantize_scalar,
)
