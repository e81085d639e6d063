"""Uncertainty of the studies' figures: intervals on shares and rates, paired comparisons.

Pure NumPy (no SciPy, no rclpy). Every function is deterministic (the bootstrap takes a seed).

* :func:`wilson`: the Wilson score interval of a share ``k/n`` (binomial), the interval every
  "share of runs within the bound" carries in the reports; unlike the normal approximation it
  stays inside [0, 1] and is not empty at ``k = n`` (400 of 400 runs: [0.9905, 1]).
* :func:`share_verdict`: a share against a threshold: "meets" when the whole interval lies at or
  above it, "fails" when the whole interval lies below, else "not distinguishable".
* :func:`poisson_interval`: the exact (Garwood) interval of a Poisson count, for false alarms per
  hour (0 alarms in 10 min: [0, 22.1] per hour).
* :func:`paired_bootstrap`: the median of the per-plant differences of two laws run on the same
  plants, with a percentile bootstrap interval that resamples plants (pairs stay together).
* :func:`compare_verdict`: that interval against 0: "lower", "higher", "not distinguishable".

References
----------
E. B. Wilson, "Probable inference, the law of succession, and statistical inference", J. Amer.
Statist. Assoc. 22 (1927) 209–212, the score interval (eq. on p. 210).
F. Garwood, "Fiducial limits for the Poisson distribution", Biometrika 28 (1936) 437–442.
B. Efron, R. Tibshirani, "An Introduction to the Bootstrap", Chapman & Hall (1993), ch. 13
(percentile interval) and 15.2 (paired data).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = [
    'Z95',
    'wilson',
    'share_verdict',
    'poisson_interval',
    'paired_bootstrap',
    'compare_verdict',
    'fmt_share',
    'MEETS',
    'FAILS',
    'UNDECIDED',
]

#: The standard normal quantile of a two-sided 95 % interval.
Z95 = 1.959963984540054

MEETS, FAILS, UNDECIDED = 'meets', 'fails', 'not distinguishable'

#: What a non-finite metric (a diverged run) counts as in :func:`paired_bootstrap`.
DIVERGED = 1e300


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of the share ``k/n``.

    ``(p̂ + z²/2n ± z √(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n)``, ``p̂ = k/n`` (Wilson 1927).

    Args:
        k: successes, ``0 <= k <= n``.
        n: trials, ``n >= 1``.
        z: normal quantile (default: 95 %, two-sided).

    Returns:
        (low, high), shares in [0, 1].

    Raises:
        ValueError: n < 1 or k outside [0, n].

    >>> [round(v, 4) for v in wilson(400, 400)]
    [0.9905, 1.0]
    """
    k, n = int(k), int(n)
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f'a share needs 0 <= k <= n and n >= 1, got k = {k}, n = {n}')
    p = k / n
    z2 = z * z
    mid = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    lo, hi = max(0.0, mid - half), min(1.0, mid + half)
    if k == n:  # exact ends (the formula gives 1 up to rounding)
        hi = 1.0
    if k == 0:
        lo = 0.0
    return lo, hi


def share_verdict(k: int, n: int, threshold: float, z: float = Z95) -> str:
    """:data:`MEETS` if the Wilson interval of ``k/n`` lies at or above ``threshold``,
    :data:`FAILS` if it lies below, else :data:`UNDECIDED` (the sample cannot tell)."""
    lo, hi = wilson(k, n, z)
    if lo >= threshold:
        return MEETS
    if hi < threshold:
        return FAILS
    return UNDECIDED


def _poisson_cdf(k: int, mu: float) -> float:
    """P(X <= k) for X ~ Poisson(mu), summed in log space (no overflow for large k, mu)."""
    if mu <= 0:
        return 1.0
    terms = [i * math.log(mu) - mu - math.lgamma(i + 1) for i in range(k + 1)]
    top = max(terms)
    return min(1.0, math.exp(top) * sum(math.exp(t - top) for t in terms))


def _solve(f, lo: float, hi: float) -> float:
    """The root of the increasing ``f`` in [lo, hi] by bisection (to a relative 1e-12)."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


def poisson_interval(k: int, exposure: float = 1.0, level: float = 0.95) -> tuple[float, float]:
    """Exact (Garwood) interval of a Poisson rate: ``k`` events in ``exposure``.

    Lower end μ_lo with P(X >= k | μ_lo) = α/2 (0 for k = 0), upper end μ_hi with
    P(X <= k | μ_hi) = α/2, both divided by ``exposure`` (Garwood 1936).

    Args:
        k: events counted, >= 0.
        exposure: the time (or trials) they were counted over, > 0; the rate's unit is its
            inverse (hours -> per hour).
        level: confidence level.

    Returns:
        (low, high) rate.

    >>> [round(v, 3) for v in poisson_interval(0)]
    [0.0, 3.689]
    """
    k = int(k)
    if k < 0 or not exposure > 0:
        raise ValueError(f'need k >= 0 and exposure > 0, got k = {k}, exposure = {exposure}')
    a = (1.0 - level) / 2.0
    top = 10.0 * (k + 10.0)
    hi = _solve(lambda mu: a - _poisson_cdf(k, mu), 0.0, top)
    lo = 0.0 if k == 0 else _solve(lambda mu: (1.0 - _poisson_cdf(k - 1, mu)) - a, 0.0, top)
    return lo / exposure, hi / exposure


def paired_bootstrap(
    a: Sequence[float],
    b: Sequence[float],
    *,
    resamples: int = 2000,
    seed: int = 1,
    level: float = 0.95,
) -> dict[str, float]:
    """Median of the paired differences ``a_i − b_i`` with its percentile bootstrap interval.

    ``a`` and ``b`` are one metric of two laws on the same plants (row ``i`` = plant ``i``);
    resampling plants keeps each pair together, so what the plants share (a hard plant is hard
    for both laws) does not widen the interval (Efron & Tibshirani 1993, 15.2). A non-finite value
    (a diverged run) counts as :data:`DIVERGED`, larger than any metric: the worse of any pair it
    is in, and no difference where both diverged.

    Args:
        a, b: shape (n,), n >= 1.
        resamples: bootstrap resamples.
        seed: seed of ``numpy.random.default_rng``.
        level: confidence level of the interval.

    Returns:
        ``{'median', 'low', 'high', 'n'}``: the median difference and the interval's ends.
    """
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 1:
        raise ValueError(f'paired samples need the same shape (n,), got {x.shape} and {y.shape}')
    x = np.where(np.isfinite(x), x, DIVERGED)
    y = np.where(np.isfinite(y), y, DIVERGED)
    d = x - y  # both diverged: no difference
    rng = np.random.default_rng(int(seed))
    idx = rng.integers(0, d.size, size=(int(resamples), d.size))
    meds = np.median(d[idx], axis=1)
    q = (1.0 - level) / 2.0
    lo, hi = np.quantile(meds, [q, 1.0 - q])
    return {'median': float(np.median(d)), 'low': float(lo), 'high': float(hi), 'n': int(d.size)}


def compare_verdict(cmp: dict[str, float]) -> str:
    """``'lower'`` if the interval of :func:`paired_bootstrap` lies below 0, ``'higher'`` if above,
    else :data:`UNDECIDED`."""
    if cmp['high'] < 0:
        return 'lower'
    if cmp['low'] > 0:
        return 'higher'
    return UNDECIDED


def fmt_share(k: int, n: int, digits: int = 1) -> str:
    """``'99.5 % [98.2, 99.9]'``: the share and its Wilson 95 % interval, in percent."""
    lo, hi = wilson(k, n)
    return f'{100 * k / n:.{digits}f} % [{100 * lo:.{digits}f}, {100 * hi:.{digits}f}]'
