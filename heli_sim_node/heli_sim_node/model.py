"""Nonlinear model of the Quanser-type 2-DOF helicopter (pure NumPy, no rclpy).

State ``x = [θ, ψ, θ̇, ψ̇]`` (rad, rad/s), input ``u = [V_m,p, V_m,y]`` (V), external torque
``w = [w_θ, w_ψ]`` (N·m). Every function broadcasts over leading axes: ``x`` may have shape
``(..., 4)`` and every field of :class:`HeliParams` may be an array broadcastable to ``x[..., 0]``,
which is how Monte-Carlo batches run.

This module is the one definition of eqs 7–15: the plant integrates it with the true parameters,
the controllers' equivalent control inverts it with the nominal ones (:func:`inverse_dynamics`).

References
----------
The paper: "Pitch and yaw motion control of 2 DoF helicopter subjected to faults using
sliding-mode control" (``shared/paper``), eqs 2–3 (energy), 7–14 (motion), 15 (state space).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
import math
from typing import Any, Mapping

import numpy as np

__all__ = ['HeliParams', 'DAMPING_ALIASES', 'inertia', 'generalized_forces', 'input_matrix', 'dynamics',
           'rk4_step', 'inverse_dynamics', 'equilibrium_voltages', 'energy', 'linearize',
           'saturate', 'quantize']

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

#: Fallback keys of :meth:`HeliParams.from_mapping`: the sim's live damping parameters are B_p, B_y.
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
    def from_mapping(cls, values: Mapping[str, Any], prefix: str = '',
                     aliases: Mapping[str, str] | None = None) -> 'HeliParams':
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


def _inertia_sc(p: HeliParams, c):
    """``J_θ`` (eq 11) and ``J_ψ`` (eq 12) from ``c = cos θ``; floats or arrays alike."""
    ml2 = p.m_heli * p.l_cm**2
    return p.j_eq_p + ml2 + 0.0 * c, p.j_eq_y + ml2 * c * c


def _forces_sc(p: HeliParams, s, c, thd, psd):
    """``q_θ`` (eq 13) and ``q_ψ`` (eq 14) from ``s = sin θ``, ``c = cos θ``; floats or arrays."""
    ml2 = p.m_heli * p.l_cm**2
    sc = s * c
    q_theta = p.b_p * thd + p.m_heli * p.g * p.l_cm * c + ml2 * sc * psd * psd
    q_psi = p.b_y * psd - 2.0 * ml2 * sc * thd * psd
    return q_theta, q_psi


def inertia(p: HeliParams, theta):
    """Effective inertias ``J_θ`` (eq 11) and ``J_ψ(θ)`` (eq 12), kg·m²."""
    return _inertia_sc(p, np.cos(theta))


def generalized_forces(p: HeliParams, x):
    """Damping, gravity and Coriolis terms ``q_θ`` (eq 13) and ``q_ψ`` (eq 14), N·m.

    Args:
        x: ndarray, shape (..., 4), ``[θ, ψ, θ̇, ψ̇]``; the rates may be estimates.
    """
    x = np.asarray(x, dtype=float)
    th = x[..., 0]
    return _forces_sc(p, np.sin(th), np.cos(th), x[..., 2], x[..., 3])


def _scalar_case(p: HeliParams, x, u, w) -> bool:
    """True for one state (shape (4,)) with float parameters: the pure-Python fast path.

    NumPy's per-call overhead on 0-d arrays dominates a single 2-DOF state (about 10x), so
    :func:`dynamics` and :func:`rk4_step` evaluate the same eqs 9–14 helpers on Python floats.
    """
    return (np.shape(x) == (4,) and np.shape(u) == (2,) and (w is None or np.shape(w) == (2,))
            and all(isinstance(getattr(p, f.name), (int, float)) for f in fields(p)))


def _deriv_scalar(p: HeliParams, th, thd, psd, t_th, t_ps):
    """``(θ̈, ψ̈)`` of eqs 9–10 on Python floats, given the total torques ``t_θ, t_ψ``."""
    s, c = math.sin(th), math.cos(th)
    j_th, j_ps = _inertia_sc(p, c)
    q_th, q_ps = _forces_sc(p, s, c, thd, psd)
    return (t_th - q_th) / j_th, (t_ps - q_ps) / j_ps


def _scalar_torques(p: HeliParams, u, w):
    up, uy = float(u[0]), float(u[1])
    t_th = p.k_pp * up + p.k_py * uy
    t_ps = p.k_yp * up + p.k_yy * uy
    if w is not None:
        t_th += float(w[0])
        t_ps += float(w[1])
    return t_th, t_ps


def input_matrix(p: HeliParams):
    """Thrust-torque matrix ``K = [[K_pp, K_py], [K_yp, K_yy]]`` of eqs 9–10, shape (..., 2, 2)."""
    k = np.stack(np.broadcast_arrays(p.k_pp, p.k_py, p.k_yp, p.k_yy), axis=-1)
    return k.reshape(k.shape[:-1] + (2, 2))


def _torques(p: HeliParams, u):
    u = np.asarray(u, dtype=float)
    up, uy = u[..., 0], u[..., 1]
    return p.k_pp * up + p.k_py * uy, p.k_yp * up + p.k_yy * uy


def dynamics(p: HeliParams, x, u, w=None):
    """State derivative ``ẋ = f(x) + g(x) u`` of eq 15 (eqs 9–10 solved for the accelerations).

    Args:
        x: ndarray, shape (..., 4), rad and rad/s.
        u: ndarray, shape (..., 2), motor voltages [V_m,p, V_m,y], V (applied as given).
        w: ndarray, shape (..., 2) or None, external torques [w_θ, w_ψ], N·m.

    Returns:
        ndarray, shape (..., 4).
    """
    if _scalar_case(p, x, u, w):
        th, _, thd, psd = (float(v) for v in x)
        thdd, psdd = _deriv_scalar(p, th, thd, psd, *_scalar_torques(p, u, w))
        return np.array([thd, psd, thdd, psdd])
    x = np.asarray(x, dtype=float)
    j_th, j_ps = inertia(p, x[..., 0])
    q_th, q_ps = generalized_forces(p, x)
    t_th, t_ps = _torques(p, u)
    if w is not None:
        w = np.asarray(w, dtype=float)
        t_th = t_th + w[..., 0]
        t_ps = t_ps + w[..., 1]
    thdd = (t_th - q_th) / j_th
    psdd = (t_ps - q_ps) / j_ps
    return np.stack(np.broadcast_arrays(x[..., 2], x[..., 3], thdd, psdd), axis=-1)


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
    if _scalar_case(p, x, u, w):
        return _rk4_scalar(p, x, u, w, h, substeps)
    x = np.asarray(x, dtype=float)
    for _ in range(substeps):
        k1 = dynamics(p, x, u, w)
        k2 = dynamics(p, x + 0.5 * h * k1, u, w)
        k3 = dynamics(p, x + 0.5 * h * k2, u, w)
        k4 = dynamics(p, x + h * k3, u, w)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _rk4_scalar(p: HeliParams, x, u, w, h: float, substeps: int):
    """The same RK4 on Python floats for one state (see :func:`_scalar_case`)."""
    t_th, t_ps = _scalar_torques(p, u, w)
    th, ps, thd, psd = (float(v) for v in x)
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(substeps):
        a1, b1 = _deriv_scalar(p, th, thd, psd, t_th, t_ps)
        a2, b2 = _deriv_scalar(p, th + h2 * thd, thd + h2 * a1, psd + h2 * b1, t_th, t_ps)
        v2, r2 = thd + h2 * a1, psd + h2 * b1
        a3, b3 = _deriv_scalar(p, th + h2 * v2, thd + h2 * a2, psd + h2 * b2, t_th, t_ps)
        v3, r3 = thd + h2 * a2, psd + h2 * b2
        a4, b4 = _deriv_scalar(p, th + h * v3, thd + h * a3, psd + h * b3, t_th, t_ps)
        v4, r4 = thd + h * a3, psd + h * b3
        th += h6 * (thd + 2.0 * v2 + 2.0 * v3 + v4)
        ps += h6 * (psd + 2.0 * r2 + 2.0 * r3 + r4)
        thd += h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        psd += h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    return np.array([th, ps, thd, psd])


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
    acc = np.asarray(acc, dtype=float)
    j_th, j_ps = inertia(p, x[..., 0])
    q_th, q_ps = generalized_forces(p, x)
    r_th = j_th * acc[..., 0] + q_th
    r_ps = j_ps * acc[..., 1] + q_ps
    k1 = 1.0 / (p.k_pp * p.k_yy - p.k_py * p.k_yp)
    v_p = k1 * (p.k_yy * r_th - p.k_py * r_ps)
    v_y = k1 * (-p.k_yp * r_th + p.k_pp * r_ps)
    return np.stack(np.broadcast_arrays(v_p, v_y), axis=-1)


def equilibrium_voltages(p: HeliParams, theta, psi=0.0):
    """Voltages that hold the helicopter at rest at pitch ``theta`` (rad), shape (..., 2)."""
    theta = np.asarray(theta, dtype=float)
    x = np.stack(np.broadcast_arrays(theta, psi, 0.0 * theta, 0.0 * theta), axis=-1)
    return inverse_dynamics(p, x, np.zeros(x.shape[:-1] + (2,)))


def energy(p: HeliParams, x):
    """Total mechanical energy ``T + V`` of eqs 2–3, J."""
    x = np.asarray(x, dtype=float)
    th, thd, psd = x[..., 0], x[..., 2], x[..., 3]
    ml2 = p.m_heli * p.l_cm**2
    t = 0.5 * p.j_eq_p * thd**2 + 0.5 * p.j_eq_y * psd**2 \
        + 0.5 * ml2 * (thd**2 + psd**2 * np.cos(th) ** 2)
    v = p.m_heli * p.g * np.sin(th) * p.l_cm
    return t + v


def linearize(p: HeliParams, x0, u0, eps: float = 1e-6):
    """Jacobians ``A = ∂f/∂x`` (4×4) and ``B = ∂f/∂u`` (4×2) at ``(x0, u0)`` by central differences."""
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


def saturate(p: HeliParams, u):
    """Clip voltages to ``±[V_p, V_y]`` (SPEC §3: ±24 V pitch, ±15 V yaw)."""
    if np.shape(u) == (2,) and isinstance(p.v_max_p, (int, float)) \
            and isinstance(p.v_max_y, (int, float)):  # one command: skip NumPy's overhead
        up, uy = float(u[0]), float(u[1])
        return np.array([min(max(up, -p.v_max_p), p.v_max_p), min(max(uy, -p.v_max_y), p.v_max_y)])
    u = np.asarray(u, dtype=float)
    lim = np.stack(np.broadcast_arrays(p.v_max_p, p.v_max_y), axis=-1)
    return np.clip(u, -lim, lim)


def quantize(angles, counts_per_rev):
    """Encoder reading: angles rounded to ``2π/counts`` (rad); counts shape broadcast to (..., 2)."""
    res = 2.0 * np.pi / np.asarray(counts_per_rev, dtype=float)
    return np.round(np.asarray(angles, dtype=float) / res) * res
