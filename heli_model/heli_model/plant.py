"""A stateful plant around :mod:`heli_model.model` (pure NumPy, no rclpy).

:class:`Plant` holds the state ``x = [θ, ψ, θ̇, ψ̇]`` and the sample index ``k`` of the fixed
control period ``T_s`` (0.005 s at 200 Hz), and advances one period per :meth:`Plant.step` with
``substeps`` classical RK4 steps of eqs 7–15, the voltages held (zero-order hold) after saturation
to ``±[V_p, V_y]``. Optional pitch end stops, encoder quantisation of the reading, and an external
torque ``w`` (the paper's lumped disturbance of eq 15) complete what the node needs.

Plant time is kept in integer nanoseconds, ``t_k = k · T_s``, so stamps never drift.

References
----------
The paper (``shared/paper``): eqs 7–8 (motion), 9–14 (notation), 15 (state space), 16 (output).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from heli_model.model import (
    HeliParams,
    quantize,
    quantize_scalar,
    rk4_scalar,
    rk4_step,
    saturate,
    saturate_scalar,
    torques_scalar,
)

__all__ = ['EndStops', 'Plant', 'plant_params', 'period_ns']


@dataclass(frozen=True)
class EndStops:
    """Mechanical pitch end stops: θ is kept in ``[pitch_min, pitch_max]`` (rad).

    At a stop the pitch rate towards the stop is zeroed (a perfectly inelastic stop); the real
    rig rests on its lower stop at θ ≈ −40.5° (−0.707 rad).
    """

    pitch_min: float
    pitch_max: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.pitch_min) and np.isfinite(self.pitch_max)):
            raise ValueError('end stop limits must be finite')
        if not self.pitch_min < self.pitch_max:
            msg = f'end stops need pitch_min < pitch_max, got {self.pitch_min} >= {self.pitch_max}'
            raise ValueError(msg)

    def apply(self, x: np.ndarray) -> np.ndarray:
        """State ``x`` (shape (4,)) with θ clipped to the stops and the outward rate zeroed."""
        th, thd = x[0], x[2]
        if th < self.pitch_min:
            x = x.copy()
            x[0] = self.pitch_min
            x[2] = max(thd, 0.0)
        elif th > self.pitch_max:
            x = x.copy()
            x[0] = self.pitch_max
            x[2] = min(thd, 0.0)
        return x


_F64 = np.dtype(np.float64)


def _f64(v, n: int) -> bool:
    """``v`` is a float64 ndarray of shape ``(n,)``."""
    return type(v) is np.ndarray and v.shape == (n,) and v.dtype == _F64


def _shape(v) -> tuple[int, ...]:
    """``np.shape(v)``, an ndarray's without NumPy's dispatch."""
    return v.shape if type(v) is np.ndarray else np.shape(v)


def period_ns(rate_hz: float) -> int:
    """Control period in integer nanoseconds (5 000 000 at 200 Hz).

    Raises:
        ValueError: ``rate_hz`` not positive and finite.
    """
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        msg = f'rate_hz must be > 0, got {rate_hz}'
        raise ValueError(msg)
    return int(round(1e9 / rate_hz))


def plant_params(values: Mapping[str, Any]) -> HeliParams:
    """True-plant :class:`HeliParams` from the sim's flattened parameters.

    ``model.*`` supply everything except the damping, which comes from ``damping.pitch`` and
    ``damping.yaw`` (B_p, B_y of eqs 13–14: one source, the live parameters).

    Raises:
        KeyError, ValueError: as :meth:`HeliParams.from_mapping`.
    """
    values = dict(values)
    values.pop('model.b_p', None)
    values.pop('model.b_y', None)
    return HeliParams.from_mapping(values, prefix='model.')


class Plant:
    """The simulated helicopter: state, plant time, one-period steps, encoder reading.

    Args:
        params: true physical parameters.
        rate_hz: control rate, Hz; one :meth:`step` advances ``1/rate_hz`` seconds.
        substeps: RK4 steps per period (integration step ``1/(rate_hz·substeps)``).
        x0: initial state ``[θ, ψ, θ̇, ψ̇]``, shape (4,), rad and rad/s.
        counts_per_rev: encoder resolution ``[pitch, yaw]``, counts per revolution.
        end_stops: pitch end stops, or None for a free pitch axis.

    Raises:
        ValueError: non-finite initial state, substeps < 1, counts < 1.
    """

    def __init__(
        self,
        params: HeliParams,
        *,
        rate_hz: float,
        substeps: int = 1,
        x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
        counts_per_rev: Sequence[int] = (4096, 8192),
        end_stops: EndStops | None = None,
    ) -> None:
        self.params = params
        self.period_ns = period_ns(rate_hz)
        self.dt = self.period_ns * 1e-9
        self.substeps = 1
        self.set_substeps(substeps)
        self.counts_per_rev = np.ones(2)
        self.set_counts(counts_per_rev)
        self.end_stops = end_stops
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (4,) or not np.all(np.isfinite(x0)):
            msg = f'initial state must be 4 finite numbers [θ, ψ, θ̇, ψ̇], got {x0.tolist()}'
            raise ValueError(msg)
        self.x = end_stops.apply(x0) if end_stops is not None else x0.copy()
        self.k = 0
        self.applied = np.zeros(2)

    # -- configuration (all may change while running) ---------------------------------------
    def set_params(self, params: HeliParams) -> None:
        """Replace the physical parameters from the next step on (e.g. a damping fault)."""
        params.validate()
        self.params = params

    def set_substeps(self, substeps: int) -> None:
        if int(substeps) < 1:
            msg = f'substeps must be >= 1, got {substeps}'
            raise ValueError(msg)
        self.substeps = int(substeps)

    def set_counts(self, counts_per_rev: Sequence[int]) -> None:
        counts = np.asarray(counts_per_rev, dtype=float)
        if counts.shape != (2,) or not np.all(counts >= 1):
            msg = f'encoder counts must be two integers >= 1, got {counts.tolist()}'
            raise ValueError(msg)
        self.counts_per_rev = counts
        # the resolutions 2π/counts as floats, formed as quantize forms them (its ``res``), for
        # reading()'s one-state path; None where a float division could not be quantize's
        res = (2.0 * np.pi / counts).tolist()
        self._res = (counts, res if all(0.0 < r < math.inf for r in res) else None)

    # -- time -------------------------------------------------------------------------------
    @property
    def time_ns(self) -> int:
        """Plant time of the current sample, ``k · T_s``, integer ns."""
        return self.k * self.period_ns

    @property
    def time(self) -> float:
        """Plant time of the current sample, s."""
        return self.time_ns * 1e-9

    # -- stepping ---------------------------------------------------------------------------
    def step(self, u: Sequence[float], w: Sequence[float] | None = None) -> np.ndarray:
        """Advance one period with voltages ``u`` and external torques ``w`` held.

        Args:
            u: ``[V_m,p, V_m,y]``, V; saturated to ``±[V_p, V_y]`` before use.
            w: ``[w_θ, w_ψ]``, N·m, or None for no disturbance.

        Returns:
            ndarray, shape (2,): the voltages actually applied (after saturation).

        Raises:
            ValueError: non-finite ``u`` or ``w`` (the caller filters bad input first).
        """
        # a float64 pair once as Python floats (the very numbers of its items), else as given
        uv = u.tolist() if _f64(u, 2) else u
        if len(uv) != 2 or not (math.isfinite(uv[0]) and math.isfinite(uv[1])):
            msg = f'voltages must be two finite numbers, got {list(u)}'
            raise ValueError(msg)
        wv = w
        if w is not None:
            wv = w.tolist() if _f64(w, 2) else w
            if len(wv) != 2 or not (math.isfinite(wv[0]) and math.isfinite(wv[1])):
                msg = f'torques must be two finite numbers, got {list(w)}'
                raise ValueError(msg)
            if wv[0] == 0.0 and wv[1] == 0.0:
                w = wv = None
        p = self.params
        k = p.terms
        x = self.x
        if (
            k.scalar
            and self.end_stops is None
            and _f64(x, 4)
            and (uv is not u or _shape(u) == (2,))
            and (wv is not w or w is None or _shape(w) == (2,))
        ):
            # one state on Python floats: saturate's and rk4_step's one-state paths
            # (model._scalar_case) in one go, the same kernels on the same floats, without the
            # NumPy round trips in between (bit for bit the same: test/sim/test_sim_fast_path.py)
            up = saturate_scalar(float(uv[0]), p.v_max_p)
            uy = saturate_scalar(float(uv[1]), p.v_max_y)
            t_th, t_ps = torques_scalar(k, up, uy)
            if wv is not None:
                t_th += float(wv[0])
                t_ps += float(wv[1])
            th, ps, thd, psd = x.tolist()
            n = self.substeps
            self.x = np.array(rk4_scalar(k, th, ps, thd, psd, t_th, t_ps, self.dt / n, n))
            applied = np.array((up, uy))
        else:
            applied = self._step_arrays(u, w)
        self.k += 1
        self.applied = applied
        return applied

    def _step_arrays(self, u, w) -> np.ndarray:
        """:meth:`step`'s integration through the array functions (end stops, array
        parameters): the applied voltages; ``self.x`` advanced."""
        applied = saturate(self.params, u)
        if self.end_stops is None:
            self.x = rk4_step(self.params, self.x, applied, self.dt, w=w, substeps=self.substeps)
        else:
            h = self.dt / self.substeps
            x = self.x
            for _ in range(self.substeps):
                x = self.end_stops.apply(rk4_step(self.params, x, applied, h, w=w))
            self.x = x
        return applied

    # -- outputs ----------------------------------------------------------------------------
    def reading(self) -> np.ndarray:
        """Encoder angles ``[θ, ψ]`` quantised to ``2π/counts`` (eq 16 without noise), rad.

        One state: :func:`quantize_scalar` on each angle with the resolutions formed as
        :func:`quantize` forms them (the same operations, bit for bit), else :func:`quantize`.
        """
        x, (counts, res) = self.x, self._res
        if res is not None and counts is self.counts_per_rev and _shape(x) == (4,):
            return np.array(
                (quantize_scalar(float(x[0]), res[0]), quantize_scalar(float(x[1]), res[1]))
            )
        return quantize(self.x[:2], self.counts_per_rev)
