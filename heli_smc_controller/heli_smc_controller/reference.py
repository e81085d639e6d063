"""Reference profiles ``r(t)``, ``ṙ(t)``, ``r̈(t)`` for [θ_d, ψ_d]; pure NumPy (no rclpy).

Profiles (``profile`` parameter), all per axis ``[pitch, yaw]`` and equal to ``initial`` before
``start_time``:

* ``step``: ``offset + amplitude`` from ``start_time`` on (the paper's run: initial 0, offset 0,
  amplitude [1, 2] rad, start 0);
* ``square``: ``offset ± amplitude``, +amplitude for the first half ``period``, then alternating;
* ``sine``: ``offset + amplitude · sin(2π (t − start)/period)``;
* ``ramp``: ``offset + slope · (t − start)``;
* ``topic``: the latest /heli/reference message (:class:`ExternalReference`, used by the node;
  :func:`joint_state_reference` reads the message's arrays).

The piecewise-constant part of each profile (the jumps at ``start_time`` and at the square-wave
edges) may go through a critically damped second-order prefilter ``ω²/(s + ω)²`` per axis
(``prefilter_omega`` > 0; 0 = the plain, unfiltered step of the paper). The prefilter is evaluated
in closed form (a sum of filtered step responses), so ``r``, ``ṙ`` and ``r̈`` are exactly consistent
and depend on ``t`` only, never on the call history: lockstep runs stay deterministic.
A unit step filtered at ``ω`` is ``h(τ) = 1 − (1 + ωτ) e^{−ωτ}``, ``ḣ = ω² τ e^{−ωτ}``,
``ḧ = ω² (1 − ωτ) e^{−ωτ}``; its 2 % settling time is ≈ 5.83/ω.

A plain step has ``ṙ = r̈ = 0`` everywhere (the impulse at the jump is not represented), as in
the paper's simulations.

:meth:`Reference.values_with_setpoint` gives ``(r, ṙ, r̈, setpoint)`` as lists of floats in one
pass (the controller core's one-state path), the same floats as ``__call__`` and ``setpoint``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any, Mapping

import numpy as np

from heli_common.contract.errors import MalformedMessage
from heli_common.contract.graph import JOINT_NAMES
from heli_common.wire.conversions import joint_state_arrays

__all__ = [
    'PROFILES',
    'Reference',
    'ExternalReference',
    'filtered_step',
    'joint_state_reference',
]

PROFILES = ('step', 'square', 'sine', 'ramp', 'topic')

_PLAIN = (1.0, 0.0, 0.0)  # (h, ḣ, ḧ) of an unfiltered step
_HORIZON = 60.0  # ω·τ beyond which a filtered edge is complete (e^-60 · 61 < 1e-24)


def filtered_step(tau, omega):
    """Unit step through ``ω²/(s + ω)²`` at time ``tau`` after the jump: ``(h, ḣ, ḧ)``.

    Args:
        tau: time since the jump, s (≥ 0), float or array.
        omega: prefilter bandwidth ω per axis, rad/s; 0 gives the plain step (1, 0, 0).
    """
    tau = np.asarray(tau, dtype=float)
    omega = np.asarray(omega, dtype=float)
    safe = np.where(omega > 0, omega, 1.0)
    x = safe * tau
    ex = np.exp(-x)
    h = np.where(omega > 0, 1.0 - (1.0 + x) * ex, 1.0)
    hd = np.where(omega > 0, safe**2 * tau * ex, 0.0)
    hdd = np.where(omega > 0, safe**2 * (1.0 - x) * ex, 0.0)
    return h, hd, hdd


def _pair(value: Any, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(2, float(arr))
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        msg = (
            f'reference.{name} must be 2 finite values [pitch, yaw], '
            f'got {np.asarray(value).tolist()}'
        )
        raise ValueError(msg)
    return arr


@dataclass(frozen=True)
class Reference:
    """A reference profile ``t -> (r, ṙ, r̈)``, each shape (2,) [pitch, yaw] in rad, rad/s, rad/s².

    Attributes:
        profile: step | square | sine | ramp.
        initial: value before ``start_time``, rad.
        offset: base value from ``start_time`` on, rad.
        amplitude: step height, square or sine amplitude, rad.
        start_time: s (stamp time).
        period: square and sine period, s (> 0).
        slope: ramp rate, rad/s.
        prefilter_omega: ω of the prefilter per axis, rad/s (0 = none).
    """

    profile: str
    initial: np.ndarray
    offset: np.ndarray
    amplitude: np.ndarray
    start_time: float
    period: float
    slope: np.ndarray
    prefilter_omega: np.ndarray

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], prefix: str = 'reference.') -> 'Reference':
        """Build from flattened parameters (``reference.profile`` ...).

        Raises:
            KeyError: a parameter is missing. ValueError: a value is invalid.
        """

        def get(name):
            key = prefix + name
            if key not in values:
                msg = f'missing parameter {key}'
                raise KeyError(msg)
            return values[key]

        profile = str(get('profile'))
        if profile not in PROFILES:
            msg = f'reference.profile must be one of {", ".join(PROFILES)}, got {profile!r}'
            raise ValueError(msg)
        period = float(get('period'))
        if not math.isfinite(period) or period <= 0:
            msg = f'reference.period must be > 0 s, got {period}'
            raise ValueError(msg)
        start = float(get('start_time'))
        if not math.isfinite(start):
            msg = f'reference.start_time must be finite, got {start}'
            raise ValueError(msg)
        omega = _pair(get('prefilter_omega'), 'prefilter_omega')
        if np.any(omega < 0):
            msg = f'reference.prefilter_omega must be >= 0, got {omega.tolist()}'
            raise ValueError(msg)
        return cls(
            profile=profile,
            initial=_pair(get('initial'), 'initial'),
            offset=_pair(get('offset'), 'offset'),
            amplitude=_pair(get('amplitude'), 'amplitude'),
            start_time=start,
            period=period,
            slope=_pair(get('slope'), 'slope'),
            prefilter_omega=omega,
        )

    # -- derived once (the fields are frozen) ----------------------------------------------
    @cached_property
    def _filter(self):
        """``(kind, ω_safe, [ω_safe² per axis], [ω > 0 per axis], keep-horizon ω)`` of the
        prefilter; kind: none | all | mixed (as :func:`filtered_step` splits it)."""
        w = self.prefilter_omega
        pos = w > 0
        kind = 'all' if np.all(pos) else ('none' if not np.any(pos) else 'mixed')
        safe = np.where(pos, w, 1.0)
        return (
            kind,
            safe,
            (safe**2).tolist(),
            pos.tolist(),
            float(np.min(w[pos])) if np.any(pos) else None,
        )

    @cached_property
    def _step_edge(self) -> np.ndarray:
        """Height of the edge at ``start_time`` (step, sine, ramp: the only edge)."""
        return self._level(0) - self.initial

    @cached_property
    def _unfiltered(self) -> 'Reference':
        return replace(self, prefilter_omega=np.zeros(2))

    @cached_property
    def _lists(self):
        """The profile's constants as ``[pitch, yaw]`` lists of floats, formed once (by the
        array operations :meth:`_level` and :meth:`_edges` used to form them per call):
        ``(levels, deltas, ω_safe, amplitude, slope)`` with ``levels`` before the start, after
        an even edge, after an odd edge, and ``deltas`` the heights of edge 0 (at
        ``start_time``), of even edges ``j ≥ 2``, of odd edges."""
        levels = (self.initial.tolist(), self._level(0).tolist(), self._level(1).tolist())
        deltas = (
            self._step_edge.tolist(),
            (self._level(2) - self._level(1)).tolist(),
            (self._level(1) - self._level(0)).tolist(),
        )
        return (
            levels,
            deltas,
            self._filter[1].tolist(),
            self.amplitude.tolist(),
            self.slope.tolist(),
        )

    def _filtered_edge(self, tau: float):
        """:func:`filtered_step` ``(h, ḣ, ḧ)`` at ``tau`` for this reference's ω, per axis as
        Python floats (the same operations; e^{−ωτ} by NumPy's exp on the pair as there).
        ``(h, None, None)`` without a filter: ``h = 1``, ``ḣ = ḧ = 0``."""
        kind, _, (q0, q1), (on0, on1), _ = self._filter
        if kind == 'none':
            return (1.0, 1.0), None, None
        w0, w1 = self._lists[2]
        x0, x1 = w0 * tau, w1 * tau
        e0, e1 = np.exp(np.array([-x0, -x1])).tolist()
        # an axis without the filter (ω = 0): h = 1, ḣ = ḧ = 0
        p = (1.0 - (1.0 + x0) * e0, q0 * tau * e0, q0 * (1.0 - x0) * e0) if on0 else _PLAIN
        y = (1.0 - (1.0 + x1) * e1, q1 * tau * e1, q1 * (1.0 - x1) * e1) if on1 else _PLAIN
        return (p[0], y[0]), (p[1], y[1]), (p[2], y[2])

    # -- piecewise-constant part ------------------------------------------------------------
    def _level(self, n: int) -> np.ndarray:
        """Unfiltered value after edge ``n`` (n = −1: before the start)."""
        if n < 0:
            return self.initial
        if self.profile == 'step':
            return self.offset + self.amplitude
        if self.profile == 'square':
            return self.offset + self.amplitude * (1.0 if n % 2 == 0 else -1.0)
        return self.offset

    def _edges(self, t: float) -> tuple[list[float], list[tuple[float, list[float]]]]:
        """Base value and the recent edges ``(t_j, Δ_j)`` with ``t_j ≤ t``, as lists (from
        :attr:`_lists`: :meth:`_level` of edge ``n`` depends on the parity of ``n`` only)."""
        levels, deltas = self._lists[:2]
        if t < self.start_time:
            return levels[0], []
        if self.profile != 'square':
            return levels[0], [(self.start_time, deltas[0])]
        half = 0.5 * self.period
        n = int(math.floor((t - self.start_time) / half))
        w_min = self._filter[4]
        if w_min is None:
            return levels[1 + n % 2], []
        keep = int(math.ceil(_HORIZON / w_min / half)) + 1
        j0 = max(0, n - keep + 1)
        edges = [
            (self.start_time + j * half, deltas[0 if j == 0 else 1 + j % 2])
            for j in range(j0, n + 1)
        ]
        return (levels[0] if j0 == 0 else levels[1 + (j0 - 1) % 2]), edges

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(r, ṙ, r̈)`` at time ``t`` (s), each shape (2,).

        Evaluated per axis on Python floats (one call per controller sample: NumPy's per-call
        cost on 2 values would dominate), the same operations as on arrays.
        """
        r, rd, rdd = self.values(t)
        return np.array(r), np.array(rd), np.array(rdd)

    def values(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`__call__` as three ``[pitch, yaw]`` lists of floats (the controller core's
        one-state path: no array per sample)."""
        return self._values(float(t), False)[:3]

    def values_with_setpoint(self, t: float) -> tuple[list[float], ...]:
        """``(r, ṙ, r̈, setpoint)`` at ``t``: :meth:`values` and :meth:`setpoint` as lists of
        floats, in one pass where the profile allows it (the same floats as the two calls)."""
        return self._values(float(t), True)

    def _values(self, t: float, with_setpoint: bool):
        """``(r, ṙ, r̈, setpoint or None)``. The setpoint is the unfiltered profile: ``r``
        itself without a filter; the square wave's unfiltered level (:meth:`_edges` of
        :attr:`_unfiltered`); for the other profiles (one edge, at ``start_time``) the value
        :attr:`_unfiltered` computes, ``base + Δ·1`` plus the same sine or ramp terms as ``r``,
        accumulated beside ``r``."""
        base, edges = self._edges(t)
        r0, r1 = base
        rd0 = rd1 = rdd0 = rdd1 = 0.0
        sp = None
        if self._filter[0] == 'none':  # h = 1 (_filtered_edge), ḣ = ḧ = 0: 0 + Δ·0 = 0 exactly
            for _, (d0, d1) in edges:
                r0 += d0 * 1.0
                r1 += d1 * 1.0
        else:
            if with_setpoint:
                if self.profile == 'square':
                    sp = list(self._unfiltered._edges(t)[0])  # its level, no edge: r = base
                else:
                    s0, s1 = base
                    for _, (d0, d1) in edges:
                        s0 += d0 * 1.0
                        s1 += d1 * 1.0
                    sp = [s0, s1]
            for tj, (d0, d1) in edges:
                (h0, h1), hd, hdd = self._filtered_edge(t - tj)
                r0 += d0 * h0
                r1 += d1 * h1
                rd0 += d0 * hd[0]
                rd1 += d1 * hd[1]
                rdd0 += d0 * hdd[0]
                rdd1 += d1 * hdd[1]
        r, rd, rdd = [r0, r1], [rd0, rd1], [rdd0, rdd1]
        if t >= self.start_time:
            tau = t - self.start_time
            if self.profile == 'sine':
                w = 2.0 * math.pi / self.period
                sn, cs = math.sin(w * tau), math.cos(w * tau)
                for i, a in enumerate(self._lists[3]):
                    r[i] += a * sn
                    rd[i] += a * w * cs
                    rdd[i] += -a * w * w * sn
                    if sp is not None:
                        sp[i] += a * sn
            elif self.profile == 'ramp':
                for i, sl in enumerate(self._lists[4]):
                    r[i] += sl * tau
                    rd[i] += sl
                    if sp is not None:
                        sp[i] += sl * tau
        if with_setpoint and sp is None:  # no filter: the setpoint is r (new list, same floats)
            sp = [r[0], r[1]]
        return r, rd, rdd, sp

    def setpoint(self, t: float) -> np.ndarray:
        """The reference before the prefilter at time ``t``
        (what the user asked for), rad, shape (2,).

        Tracking metrics are taken against this, as the paper's e = r − y with r the setpoint.
        """
        if self._filter[0] == 'none':
            return self(t)[0]
        return self._unfiltered(t)[0]

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate at every time of ``t`` (shape (n,)); arrays of shape (n, 2)."""
        out = [self(float(tk)) for tk in np.asarray(t, dtype=float).ravel()]
        return tuple(np.array([o[i] for o in out]).reshape(np.shape(t) + (2,)) for i in range(3))

    def final_value(self) -> np.ndarray:
        """The value a step settles at (``offset + amplitude``), rad."""
        return self.offset + self.amplitude


class ExternalReference:
    """The latest reference received on a topic;
    ``initial`` with zero rates before the first one."""

    def __init__(self, initial) -> None:
        self.value = (_pair(initial, 'initial'), np.zeros(2), np.zeros(2))
        self.received = False

    def set(self, r, r_dot=None, r_ddot=None) -> None:
        """Store a reference (rates default to 0).

        Raises:
            ValueError: not 2 finite values.
        """
        r = _pair(r, 'position')
        rd = np.zeros(2) if r_dot is None else _pair(r_dot, 'velocity')
        rdd = np.zeros(2) if r_ddot is None else _pair(r_ddot, 'effort')
        self.value = (r, rd, rdd)
        self.received = True

    def __call__(self, t: float):
        return tuple(np.array(v) for v in self.value)

    def values(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`__call__` as three ``[pitch, yaw]`` lists of floats."""
        r, rd, rdd = self.value
        return r.tolist(), rd.tolist(), rdd.tolist()

    def setpoint(self, t: float) -> np.ndarray:
        """The latest received position (no prefilter on a topic reference), rad."""
        return np.array(self.value[0])

    def values_with_setpoint(self, t: float) -> tuple[list[float], ...]:
        """``(r, ṙ, r̈, setpoint)`` as lists (the setpoint: the latest position)."""
        r, rd, rdd = self.value
        return r.tolist(), rd.tolist(), rdd.tolist(), r.tolist()


def joint_state_reference(msg):
    """``(r, ṙ, r̈)`` [pitch, yaw] of a /heli/reference JointState ``msg`` (or anything with its
    ``name``, ``position``, ``velocity``, ``effort``; joints in any order; ``ṙ``, ``r̈`` None when
    ``velocity``, ``effort`` are empty), for :meth:`ExternalReference.set` (which checks that the
    rates are finite).

    Raises:
        MalformedMessage: the position checks of
            :func:`heli_common.wire.conversions.joint_state_arrays`, or velocity/effort neither
            empty nor one value per joint.
    """
    r, _ = joint_state_arrays(msg)
    names = list(msg.name)
    order = [names.index(j) for j in JOINT_NAMES]
    velocity, effort = msg.velocity, msg.effort
    rd = [velocity[i] for i in order] if len(velocity) == len(names) else None
    rdd = [effort[i] for i in order] if len(effort) == len(names) else None
    if (len(velocity) and rd is None) or (len(effort) and rdd is None):
        raise MalformedMessage('velocity/effort must be empty or have one value per joint')
    return r, rd, rdd
