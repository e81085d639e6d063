"""Rate estimation from the measured (quantised) angles: Levant's robust exact differentiator or a
filtered difference. Pure NumPy (no rclpy), vectorised over leading axes like :mod:`.laws`.

API::

    d = make_differentiator('levant', lipschitz=[60, 60], order=2)    # or 'filtered_difference'
    d.reset()                          # forget everything; the next update re-initialises
    y_dot = d.update(dt, y)            # y: (..., 2) rad, dt: s since the previous sample
                                       # -> (..., 2) rad/s

The first update after a reset initialises the estimator at the sample (rate 0); callers reset it
after a gap in the measurements instead of differentiating across the gap.

Beside each estimator, one step of it on one axis as plain Python on floats, ``*_scalar``
(:data:`SCALAR_KERNELS`): operation for operation the NumPy update, so that ``numba.njit``
compiles it as written here (the compiled Monte-Carlo loop, :mod:`heli_robustness.compiled`);
``test/controller/test_differentiator_kernels.py`` checks each against its NumPy update.
``update_one(dt, y, y0, y1)`` is ``update`` for one sample of shape (2,) composed of these
kernels on floats (the controller core's one-state path), bit for bit the same: where ``update``
calls NumPy's ``exp`` or ``power`` on an array, it calls them on the pair of axes
(``test/controller/test_one_state.py``).

References
----------
A. Levant, "Higher-order sliding modes, differentiation and output-feedback control",
Int. J. Control 76(9–10), 2003 (the differentiator and its coefficients λ).
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np

from heli_model.scalar import sign

__all__ = [
    'DIFFERENTIATORS',
    'LevantDifferentiator',
    'FilteredDifference',
    'make_differentiator',
    'levant1_scalar',
    'levant2_scalar',
    'levant2_power_scalar',
    'filtered_difference_scalar',
    'SCALAR_KERNELS',
]

DIFFERENTIATORS = ('levant', 'filtered_difference')

# Levant (2003): lambda_0..lambda_n for orders 1 and 2 (the standard, tested choices).
_LAMBDA = {1: (1.1, 1.5), 2: (1.1, 1.5, 2.0)}


class LevantDifferentiator:
    """Robust exact differentiator of order 1 or 2 (Levant 2003), explicit-Euler discretised.

    Order 1 (``f`` the measured angle, ``L`` a bound of |f̈|)::

        ż₀ = −1.5 L^½ |z₀ − f|^½ sgn(z₀ − f) + z₁,   ż₁ = −1.1 L sgn(z₀ − f)

    Order 2 (``L`` bounds |f⃛|; more accurate rates from quantised angles)::

        ż₀ = −2 L^⅓ |z₀ − f|^⅔ sgn(z₀ − f) + z₁
        ż₁ = −1.5 L^½ |z₁ − ż₀|^½ sgn(z₁ − ż₀) + z₂,   ż₂ = −1.1 L sgn(z₂ − ż₁)

    The estimate is ``z₁`` (rad/s). Each sample interval ``dt`` is integrated in ``substeps`` Euler
    steps with the sample held.

    Args:
        lipschitz: L per axis [pitch, yaw] (rad/s² for order 1, rad/s³ for order 2), > 0.
        order: 1 or 2.
        substeps: Euler steps per sample, ≥ 1.
    """

    def __init__(self, lipschitz, order: int = 2, substeps: int = 1) -> None:
        lip = np.asarray(lipschitz, dtype=float)
        if lip.ndim == 0:
            lip = np.full(2, float(lip))
        if lip.shape[-1] != 2 or not np.all(np.isfinite(lip)) or np.any(lip <= 0):
            msg = f'differentiator lipschitz must be 2 finite values > 0, got {lip.tolist()}'
            raise ValueError(msg)
        if order not in _LAMBDA:
            msg = f'differentiator order must be 1 or 2, got {order}'
            raise ValueError(msg)
        if int(substeps) < 1:
            msg = f'differentiator substeps must be >= 1, got {substeps}'
            raise ValueError(msg)
        self.lipschitz = lip
        self.order = int(order)
        self.substeps = int(substeps)
        self.z: np.ndarray | None = None
        lam = _LAMBDA[self.order]
        # the gains of the update, formed once as the update used to form them each step
        if self.order == 1:
            self._g = (-lam[1] * np.sqrt(lip), -lam[0] * lip)
        else:
            self._g = (-lam[2] * np.cbrt(lip), -lam[1] * np.sqrt(lip), -lam[0] * lip)

    def reset(self) -> None:
        self.z = None

    def update(self, dt: float, y) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if self.z is None or self.z.shape[:-1] != y.shape:
            self.z = np.zeros(y.shape + (self.order + 1,), order='F')  # z[..., i] laid out as y
            self.z[..., 0] = y
            return np.array(self.z[..., 1])
        h = float(dt) / self.substeps
        if h <= 0:
            return np.array(self.z[..., 1])
        z = self.z
        sign, sqrt, absolute = np.sign, np.sqrt, np.abs
        for _ in range(self.substeps):
            z0, z1 = z[..., 0], z[..., 1]
            d0 = z0 - y
            new = np.empty_like(z)
            if self.order == 1:
                g0, g1 = self._g
                v0 = g0 * sqrt(absolute(d0)) * sign(d0) + z1
                v1 = g1 * sign(d0)
                new[..., 0] = z0 + h * v0
                new[..., 1] = z1 + h * v1
            else:
                g0, g1, g2 = self._g
                z2 = z[..., 2]
                v0 = g0 * absolute(d0) ** (2.0 / 3.0) * sign(d0) + z1
                d1 = z1 - v0
                v1 = g1 * sqrt(absolute(d1)) * sign(d1) + z2
                d2 = z2 - v1
                v2 = g2 * sign(d2)
                new[..., 0] = z0 + h * v0
                new[..., 1] = z1 + h * v1
                new[..., 2] = z2 + h * v2
            z = new
        self.z = z
        return np.array(z[..., 1])

    def one_state(self) -> bool:
        """:meth:`update_one` can run: gains of one estimator (shape (2,))."""
        return self.lipschitz.shape == (2,)

    def update_one(self, dt: float, y: np.ndarray, y0: float, y1: float) -> tuple[float, float]:
        """:meth:`update` for one sample ``y`` of shape (2,) (``y0, y1 = y.tolist()``), on
        Python floats: the rate estimate ``z₁`` (pitch, yaw) as floats, the state as
        :meth:`update` leaves it, bit for bit (the kernels :func:`levant1_scalar`,
        :func:`levant2_power_scalar` per axis; ``|d|^⅔`` by NumPy's power on the pair, as the
        array update computes it)."""
        if self.z is None or self.z.shape[:-1] != (2,):
            self.update(dt, y)
            return 0.0, 0.0
        h = float(dt) / self.substeps
        za, zb = self.z.tolist()  # per axis: [z₀, z₁(, z₂)]
        if h <= 0:
            return za[1], zb[1]
        if self.order == 1:
            (a0, a1), (b0, b1) = za, zb
            (g00, g01), (g10, g11) = self._g_one
            for _ in range(self.substeps):
                a0, a1 = levant1_scalar(a0, a1, y0, g00, g10, h)
                b0, b1 = levant1_scalar(b0, b1, y1, g01, g11, h)
            self.z = np.array([[a0, a1], [b0, b1]], order='F')
        else:
            (a0, a1, a2), (b0, b1, b2) = za, zb
            (g00, g01), (g10, g11), (g20, g21) = self._g_one
            for _ in range(self.substeps):
                da, db = a0 - y0, b0 - y1
                pa, pb = (np.array([abs(da), abs(db)]) ** (2.0 / 3.0)).tolist()
                a0, a1, a2 = levant2_power_scalar(a0, a1, a2, da, pa, g00, g10, g20, h)
                b0, b1, b2 = levant2_power_scalar(b0, b1, b2, db, pb, g01, g11, g21, h)
            self.z = np.array([[a0, a1, a2], [b0, b1, b2]], order='F')
        return a1, b1

    @cached_property
    def _g_one(self) -> tuple:
        """The gains :attr:`_g` as ``[pitch, yaw]`` lists of floats."""
        return tuple(g.tolist() for g in self._g)


def levant1_scalar(z0: float, z1: float, f: float, g0: float, g1: float, h: float):
    """One explicit-Euler step of ``h`` seconds of the order-1 differentiator (Levant 2003) on
    one axis: ``(z₀, z₁)`` after it, for the sample ``f`` (rad) held.

    ``g0 = −1.5 L^½`` and ``g1 = −1.1 L`` are the update's gains as
    :class:`LevantDifferentiator` forms them; ``z₁`` is the rate estimate, rad/s.
    """
    d0 = z0 - f
    v0 = g0 * math.sqrt(abs(d0)) * sign(d0) + z1
    v1 = g1 * sign(d0)
    return z0 + h * v0, z1 + h * v1


def levant2_scalar(z0, z1, z2, f, g0, g1, g2, h):
    """One explicit-Euler step of ``h`` seconds of the order-2 differentiator (Levant 2003) on
    one axis: ``(z₀, z₁, z₂)`` after it, for the sample ``f`` (rad) held.

    ``g0 = −2 L^⅓``, ``g1 = −1.5 L^½``, ``g2 = −1.1 L`` as :class:`LevantDifferentiator` forms
    them. ``|d|^⅔`` is ``**`` (libm's ``pow`` on floats; NumPy's ``power`` on arrays may differ
    from it in the last bit).
    """
    d0 = z0 - f
    return levant2_power_scalar(z0, z1, z2, d0, abs(d0) ** (2.0 / 3.0), g0, g1, g2, h)


def levant2_power_scalar(z0, z1, z2, d0, p0, g0, g1, g2, h):
    """:func:`levant2_scalar` given ``d0 = z₀ − f`` and ``p0 = |d0|^⅔``, computed by the caller
    (``**`` on a float there; NumPy's ``power`` on the pair of axes in
    :meth:`LevantDifferentiator.update_one`, as the array update computes it)."""
    v0 = g0 * p0 * sign(d0) + z1
    d1 = z1 - v0
    v1 = g1 * math.sqrt(abs(d1)) * sign(d1) + z2
    d2 = z2 - v1
    v2 = g2 * sign(d2)
    return z0 + h * v0, z1 + h * v1, z2 + h * v2


class FilteredDifference:
    """Backward difference through a first-order low-pass of cut-off ``ω_c``.

    ``v_k = α v_{k−1} + (1 − α) (y_k − y_{k−1}) / dt`` with ``α = exp(−ω_c dt)`` (exact
    discretisation of ``ω_c/(s + ω_c)`` for a held difference quotient).

    Args:
        cutoff: ω_c per axis, rad/s, > 0.
    """

    def __init__(self, cutoff) -> None:
        wc = np.asarray(cutoff, dtype=float)
        if wc.ndim == 0:
            wc = np.full(2, float(wc))
        if wc.shape[-1] != 2 or not np.all(np.isfinite(wc)) or np.any(wc <= 0):
            msg = f'differentiator cutoff must be 2 finite values > 0, got {wc.tolist()}'
            raise ValueError(msg)
        self.cutoff = wc
        self.prev: np.ndarray | None = None
        self.rate: np.ndarray | None = None
        self._dt = None
        self._alpha = self._beta = None
        self._ab = None  # (dt, α pitch, α yaw, β pitch, β yaw) of update_one (its own cache)

    def reset(self) -> None:
        self.prev = None
        self.rate = None

    def update(self, dt: float, y) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if self.prev is None or self.prev.shape != y.shape:
            self.prev = np.array(y)
            self.rate = np.zeros_like(y)
            return np.array(self.rate)
        dt = float(dt)
        if dt <= 0:
            return np.array(self.rate)
        self._coefficients(dt)
        self.rate = filtered_difference_scalar(
            self.rate, self.prev, y, self._alpha, self._beta, dt
        )
        self.prev = np.array(y)
        return np.array(self.rate)

    def _coefficients(self, dt: float) -> None:
        """α = exp(−ω_c dt) and β = 1 − α, formed again only when the interval changes."""
        if dt != self._dt:
            self._dt = dt
            self._alpha = np.exp(-self.cutoff * dt)
            self._beta = 1.0 - self._alpha

    def one_state(self) -> bool:
        """:meth:`update_one` can run: cut-offs of one estimator (shape (2,))."""
        return self.cutoff.shape == (2,)

    @cached_property
    def _cutoff_one(self) -> list[float]:
        return self.cutoff.tolist()

    def update_one(self, dt: float, y: np.ndarray, y0: float, y1: float) -> tuple[float, float]:
        """:meth:`update` for one sample ``y`` of shape (2,) (``y0, y1 = y.tolist()``), on
        Python floats (:func:`filtered_difference_scalar` per axis): the rate as floats, the
        state as :meth:`update` leaves it, bit for bit (α = exp(−ω_c dt) by NumPy's exp on the
        pair as there; formed once per interval ``dt`` as there, cached apart from the array
        update's α, β)."""
        if self.prev is None or self.prev.shape != (2,):
            self.update(dt, y)
            return 0.0, 0.0
        dt = float(dt)
        r0, r1 = self.rate.tolist()
        if dt <= 0:
            return r0, r1
        ab = self._ab
        if ab is None or ab[0] != dt:  # α, β of this interval: _coefficients on floats
            w0, w1 = self._cutoff_one
            a0, a1 = np.exp(np.array([-w0 * dt, -w1 * dt])).tolist()  # NumPy's exp, as there
            ab = self._ab = (dt, a0, a1, 1.0 - a0, 1.0 - a1)
        _, a0, a1, b0, b1 = ab
        p0, p1 = self.prev.tolist()
        r0 = filtered_difference_scalar(r0, p0, y0, a0, b0, dt)
        r1 = filtered_difference_scalar(r1, p1, y1, a1, b1, dt)
        self.rate = np.array([r0, r1])
        self.prev = np.array(y)
        return r0, r1


def filtered_difference_scalar(rate, prev, y, alpha, beta, dt):
    """One update of the filtered difference, rad/s: ``α v + β (y − y_prev)/dt`` with
    ``α = exp(−ω_c dt)``, ``β = 1 − α`` (as :class:`FilteredDifference` forms them), the previous
    rate ``v`` (rad/s), samples ``y_prev``, ``y`` (rad) and ``dt`` (s); floats or arrays alike."""
    return alpha * rate + beta * (y - prev) / dt


def make_differentiator(kind: str, **kw: Any):
    """Build a differentiator by name: ``levant`` (lipschitz, order, substeps) or
    ``filtered_difference`` (cutoff).

    Raises:
        ValueError: unknown kind or bad settings.
    """
    if kind == 'levant':
        return LevantDifferentiator(
            kw['lipschitz'], order=int(kw.get('order', 2)), substeps=int(kw.get('substeps', 1))
        )
    if kind == 'filtered_difference':
        return FilteredDifference(kw['cutoff'])
    msg = f'unknown differentiator {kind!r} (one of {", ".join(DIFFERENTIATORS)})'
    raise ValueError(msg)


#: The scalar kernels of this module (what :mod:`heli_robustness.compiled` compiles).
SCALAR_KERNELS = (levant1_scalar, levant2_power_scalar, levant2_scalar, filtered_difference_scalar)
