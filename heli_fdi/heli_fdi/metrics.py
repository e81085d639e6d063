"""Metrics of fault detection and of active vs passive tolerance (pure NumPy, no rclpy).

Like :func:`control.step_info`: floats, NaN when undefined, thresholds as keywords, time on the
first axis of the series (``t`` shape (n,), errors shape (n, 2) [pitch, yaw]).
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

__all__ = [
    'detection_delay',
    'true_fault',
    'isolation_correct',
    'false_alarms_per_hour',
    'count_alarms',
    'tracking_after_fault',
    'recovery_time',
]

AXES = ('pitch', 'yaw')


def detection_delay(t_detect: float, t_fault: float) -> float:
    """``t_detect − t_fault`` in s; NaN if never detected; negative: an alarm before the fault."""
    if t_detect is None or not math.isfinite(float(t_detect)):
        return math.nan
    return float(t_detect) - float(t_fault)


def true_fault(faults: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """The location and axes the FDI should report for a fault list (the first fault).

    Sensor faults on the encoders are located at ``sensor``; a target of ``imu`` at ``imu``. An
    axis is faulty when its magnitude is non-zero. Empty list:
    ``{'location': 'none', 'axes': []}``.
    """
    faults = list(faults)
    if not faults:
        return {'location': 'none', 'axes': []}
    f = faults[0]
    axes = [a for a, m in zip(AXES, f['magnitude']) if float(m) != 0.0]
    return {'location': str(f['target']), 'model': str(f['model']), 'axes': axes}


def isolation_correct(isolated: Mapping[str, Any], truth: Mapping[str, Any]) -> bool:
    """True if the isolated location and the set of axes equal the truth (model not judged)."""
    return str(isolated.get('location')) == str(truth.get('location')) and set(
        isolated.get('axes', [])
    ) == set(truth.get('axes', []))


def count_alarms(alarm: np.ndarray, *, latched: bool = True) -> np.ndarray:
    """Alarms in a series (axis 0 = time): with ``latched`` (the FDI's behaviour) at most one per
    run (the first alarm); else the number of rising edges. Shape: ``alarm.shape[1:]``."""
    a = np.asarray(alarm, dtype=bool)
    if latched:
        return np.any(a, axis=0).astype(int)
    prev = np.concatenate([np.zeros_like(a[:1]), a[:-1]], axis=0)
    return np.sum(a & ~prev, axis=0)


def false_alarms_per_hour(n_alarms: float, duration_s: float) -> float:
    """False alarms per hour of fault-free running; NaN for a zero duration."""
    if duration_s <= 0:
        return math.nan
    return float(n_alarms) * 3600.0 / float(duration_s)


def recovery_time(t: np.ndarray, err: np.ndarray, t_fault: float, *, tol: float = 0.02) -> float:
    """Seconds after ``t_fault`` from which ``|err| <= tol`` holds to the end of the run.

    Args:
        t: (n,) s. err: (n,) error, rad. t_fault: s. tol: rad.

    Returns:
        s; 0 if never above ``tol`` after the fault; NaN if still above at the end.
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    after = t >= t_fault
    bad = after & (e > tol)
    if not np.any(bad):
        return 0.0
    last = int(np.nonzero(bad)[0][-1])
    if last == len(t) - 1:
        return math.nan
    return float(t[last + 1] - t_fault)


def tracking_after_fault(
    t: np.ndarray,
    r: np.ndarray,
    x_true: np.ndarray,
    t_fault: float,
    *,
    settle: float = 3.0,
    tol: float = 0.02,
) -> dict[str, dict[str, float]]:
    """True tracking error after the fault, per axis.

    Args:
        t: (n,) s. r: (n, 2) reference, rad. x_true: (n, 2) true angles, rad.
        t_fault: fault time, s. settle: s after the fault from which the steady error is taken.
        tol: rad, band of :func:`recovery_time`.

    Returns:
        ``{axis: {'IAE': ∫|e| dt after t_fault (rad·s), 'ISE': ∫e² dt, 'max_abs': max |e| after
        t_fault, 'steady_abs': mean |e| from t_fault + settle to the end (rad), 'recovery_time':
        s}}``.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(r, dtype=float) - np.asarray(x_true, dtype=float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else math.nan
    after = t >= t_fault
    steady = t >= t_fault + settle
    out = {}
    for i, axis in enumerate(AXES):
        ea = e[after, i]
        es = e[steady, i]
        out[axis] = {
            'IAE': float(np.sum(np.abs(ea)) * dt) if ea.size else math.nan,
            'ISE': float(np.sum(ea**2) * dt) if ea.size else math.nan,
            'max_abs': float(np.max(np.abs(ea))) if ea.size else math.nan,
            'steady_abs': float(np.mean(np.abs(es))) if es.size else math.nan,
            'recovery_time': recovery_time(t, e[:, i], t_fault, tol=tol),
        }
    return out


def summarize(values: Sequence[float]) -> float:
    """Mean of the finite values (NaN if none)."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    return float(arr.mean()) if arr.size else math.nan
