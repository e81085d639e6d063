"""The criterion a study judges each run by, and its per-run metrics.

A run is **within the bound** when ``|e_i(t)| < bound`` on both axes for every sample of the
window ``[window_start, window_end]`` (default 30 s to the end, after the 25 s fault's
transient), and it **diverged** when ``|e_i| > divergence`` at any time or the state became
non-finite (``criterion.*`` of robustness.yaml, :func:`crit_kw`). The Monte-Carlo study judges
both the error on the true angle (``r − θ``) and the measured one (``r − y``); the sweeps pick one
per fault (:mod:`heli_robustness.sweeps`). The metrics are the scorer's own formulas
(:mod:`heli_score.metrics`), so a study's figures mean what a graph run's metrics.json means.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from heli_score import metrics

__all__ = [
    'AXES',
    'METRICS',
    'SCORE_CHUNK',
    'crit_kw',
    'criterion',
    'run_metrics',
    'score_group',
    'summarize',
]

METRICS = ('ISE', 'IAE', 'ITSE', 'ITAE')
AXES = ('pitch', 'yaw')


def criterion(
    t: np.ndarray,
    e: np.ndarray,
    *,
    bound: float,
    window_start: float,
    window_end: float,
    divergence: float,
) -> dict[str, np.ndarray]:
    """Within-bound and divergence flags of runs.

    Args:
        t: shape (n,), s.
        e: shape (n, B, 2), error, rad.
        bound: rad; window_start, window_end: s (window_end <= 0: end of the run);
        divergence: rad.

    Returns:
        ``{'within': (B,) bool, 'diverged': (B,) bool,
        'max_window': (B, 2) max |e| in the window}``.
    """
    end = t[-1] if window_end <= 0 else window_end
    w = (t >= window_start) & (t <= end + 1e-12)
    ae = np.abs(e)
    idx = np.flatnonzero(w)
    if not idx.size:
        mx = np.full(e.shape[1:], np.nan)
    elif idx[-1] - idx[0] + 1 == idx.size:  # the window is a range of samples: no copy
        mx = np.max(ae[idx[0] : idx[-1] + 1], axis=0)
    else:
        mx = np.max(ae[w], axis=0)
    # one pass: the largest |e| of a run is NaN if any sample is NaN, inf if any is inf
    peak = np.max(ae, axis=(0, 2))
    diverged = ~np.isfinite(peak) | (peak > divergence)
    within = ~diverged & np.all(mx < bound, axis=-1)
    return {'within': within, 'diverged': diverged, 'max_window': mx}


def run_metrics(t: np.ndarray, e: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
    """Per-run metrics with :mod:`heli_score.metrics` (the scorer's own formulas).

    Args:
        t: shape (n,), s; e: shape (n, B, 2), rad; u: shape (n, B, 2), V.

    Returns:
        ``'<metric>'``: shape (B, 2) (ISE, IAE, ITSE, ITAE in seconds form, time from 0),
        ``'total_variation'``: shape (B, 2), V.
    """
    b = e.shape[1]
    out = {m: np.empty((b, 2)) for m in METRICS}
    tv = np.empty((b, 2))
    # time last and contiguous: each run's series is one cache-friendly row
    e = np.ascontiguousarray(np.moveaxis(e, 0, -1))
    u = np.ascontiguousarray(np.moveaxis(u, 0, -1))
    for i in range(b):
        for j in range(2):
            ints = metrics.error_integrals(t, e[i, j])
            for m in METRICS:
                out[m][i, j] = ints[m]
            tv[i, j] = metrics.total_variation(u[i, j])
    out['total_variation'] = tv
    return out


#: Runs scored at a time by :func:`score_group`: its (n, runs, 2) temporaries stay ~20 MB for
#: 50 s runs, so they are reused from the heap instead of fresh (kernel-zeroed) pages each time.
SCORE_CHUNK = 128


def score_group(res, rows: slice, crit: Mapping[str, float]):
    """:func:`criterion` on the true and the measured error, and :func:`run_metrics`, of the runs
    ``rows`` of a batch result, :data:`SCORE_CHUNK` runs at a time (each run's figures depend on
    its own series only, so the result is the same as all at once).

    Returns:
        ``(criterion on r − θ, criterion on r − y, run_metrics)``, arrays concatenated over runs.
    """
    parts = []
    for lo in range(rows.start, rows.stop, SCORE_CHUNK):
        cut = slice(lo, min(lo + SCORE_CHUNK, rows.stop))
        e = res.r[:, None, :] - res.theta[:, cut]
        parts.append(
            (
                criterion(res.t, e, **crit),
                criterion(res.t, res.r[:, None, :] - res.y[:, cut], **crit),
                run_metrics(res.t, e, res.u[:, cut]),
            )
        )
    return tuple(
        {k: np.concatenate([p[i][k] for p in parts]) for k in parts[0][i]} for i in range(3)
    )


def summarize(a: np.ndarray) -> dict[str, float]:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    if not a.size:
        return {'median': None, 'p95': None, 'mean': None}
    return {
        'median': float(np.median(a)),
        'p95': float(np.percentile(a, 95)),
        'mean': float(np.mean(a)),
    }


def crit_kw(cfg: Mapping[str, Any]) -> dict[str, float]:
    return {
        'bound': float(cfg['criterion.bound']),
        'window_start': float(cfg['criterion.window_start']),
        'window_end': float(cfg['criterion.window_end']),
        'divergence': float(cfg['criterion.divergence']),
    }
