"""Rate estimation from the measured (quantised) angles: Levant's robust exact differentiator or a
filtered difference. Pure NumPy (no rclpy), vectorised over leading axes like :mod:`.laws`.

API::

    d = make_differentiator('levant', lipschitz=[60, 60], order=2)    # or 'filtered_difference'
    d.reset()                          # forget everything; the next update re-initialises
    y_dot = d.update(dt, y)            # y: (..., 2) rad, dt: s since the previous sample -> (..., 2) rad/s

The first update after a reset initialises the estimator at the sample (rate 0); callers reset it
after a gap in the measurements instead of differentiating across the gap.

References
----------
A. Levant, "Higher-order sliding modes, differentiation and output-feedback control",
Int. J. Control 76(9–10), 2003 (the differentiator and its coefficients λ).
"""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ['DIFFERENTIATORS', 'LevantDifferentiator', 'FilteredDifference', 'make_differentiator']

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

    def reset(self) -> None:
        self.z = None

    def update(self, dt: float, y) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if self.z is None or self.z.shape[:-1] != y.shape:
            self.z = np.zeros(y.shape + (self.order + 1,))
            self.z[..., 0] = y
            return np.array(self.z[..., 1])
        h = float(dt) / self.substeps
        if h <= 0:
            return np.array(self.z[..., 1])
        lam = _LAMBDA[self.order]
        L = self.lipschitz
        z = self.z
        for _ in range(self.substeps):
            d0 = z[..., 0] - y
            if self.order == 1:
                v0 = -lam[1] * np.sqrt(L) * np.sqrt(np.abs(d0)) * np.sign(d0) + z[..., 1]
                v1 = -lam[0] * L * np.sign(d0)
                z = z + h * np.stack([v0, v1], axis=-1)
            else:
                v0 = -lam[2] * np.cbrt(L) * np.abs(d0) ** (2.0 / 3.0) * np.sign(d0) + z[..., 1]
                d1 = z[..., 1] - v0
                v1 = -lam[1] * np.sqrt(L) * np.sqrt(np.abs(d1)) * np.sign(d1) + z[..., 2]
                d2 = z[..., 2] - v1
                v2 = -lam[0] * L * np.sign(d2)
                z = z + h * np.stack([v0, v1, v2], axis=-1)
        self.z = z
        return np.array(z[..., 1])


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
        alpha = np.exp(-self.cutoff * dt)
        self.rate = alpha * self.rate + (1.0 - alpha) * (y - self.prev) / dt
        self.prev = np.array(y)
        return np.array(self.rate)


def make_differentiator(kind: str, **kw: Any):
    """Build a differentiator by name: ``levant`` (lipschitz, order, substeps) or
    ``filtered_difference`` (cutoff).

    Raises:
        ValueError: unknown kind or bad settings.
    """
    if kind == 'levant':
        return LevantDifferentiator(kw['lipschitz'], order=int(kw.get('order', 2)),
                                    substeps=int(kw.get('substeps', 1)))
    if kind == 'filtered_difference':
        return FilteredDifference(kw['cutoff'])
    msg = f'unknown differentiator {kind!r} (one of {", ".join(DIFFERENTIATORS)})'
    raise ValueError(msg)
