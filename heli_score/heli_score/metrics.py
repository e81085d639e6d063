"""Tracking, step and chattering metrics: pure NumPy functions (SPEC 6).

Conventions (stated once, used everywhere):

* Error ``e = r - y`` (paper eq 20), rad; time ``t`` in s measured from the run's first sample.
* ``error_integrals``: ISE = ∫e² dt, IAE = ∫|e| dt, ITSE = ∫t·e² dt, ITAE = ∫t·|e| dt, by the
  trapezoidal rule on the samples' own times (exact for piecewise-linear e; robust to a dropped
  sample).
* ``error_sums``: the paper's sample-sum form Σe_k², Σ|e_k|, Σk·e_k², Σk·|e_k|, with k the
  0-based sample index (the form Table 2's magnitudes fit).
* ``step_info``: python-control's ``step_info`` definitions, re-implemented, on a response
  measured relative to its initial value y₀ (the step size is Δ = y_final − y₀): rise time from
  10 % to 90 % of Δ (first crossings); settling time = time from the first sample until the
  response last leaves the ±2 % band |y − y_final| < 0.02·|Δ| around the final value;
  overshoot = 100·(max excursion beyond y_final in the direction of the step)/|Δ| in %, 0 if
  none; steady-state error = r − y_final. Undefined values are NaN.
* ``chattering``: total variation Σ|u_k − u_{k−1}| (V); high-frequency share = the share of the
  spectral energy (|FFT|² of the linearly detrended signal, DC excluded) above ``cutoff`` Hz;
  saturated fraction = share of samples flagged saturated.

References:
    Paper: "Fault-tolerant sliding-mode control of a 2-DOF helicopter" (shared/paper), eqs 20-21.
    python-control, ``control/timeresp.py``: ``step_info``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    'error_integrals',
    'error_sums',
    'step_info',
    'total_variation',
    'hf_share',
    'chattering',
]

_NAN = float('nan')


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    if y.shape[-1] < 2:
        return 0.0 if y.shape[-1] == 1 else _NAN
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def error_integrals(t, e) -> dict[str, float]:
    """ISE, IAE, ITSE, ITAE of one error signal, integrals in seconds.

    Args:
        t: array, shape (n,), sample times in s from the run's first sample (not necessarily 0
            for a window that starts later, e.g. after a fault).
        e: array, shape (n,), error r − y in rad.

    Returns:
        ``{'ISE', 'IAE', 'ITSE', 'ITAE'}`` in rad²·s, rad·s, rad²·s², rad·s²; NaN for no samples.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    if t.shape != e.shape or t.ndim != 1:
        msg = f'require t and e of equal 1-D shape, got {t.shape} and {e.shape}'
        raise ValueError(msg)
    e2, ea = e * e, np.abs(e)
    return {
        'ISE': _trapz(e2, t),
        'IAE': _trapz(ea, t),
        'ITSE': _trapz(t * e2, t),
        'ITAE': _trapz(t * ea, t),
    }


def error_sums(k, e) -> dict[str, float]:
    """The paper's sample-sum form: Σe², Σ|e|, Σk·e², Σk·|e| (k = 0-based sample index).

    Args:
        k: array, shape (n,), sample indices (0 at the run's first sample).
        e: array, shape (n,), error in rad.
    """
    k = np.asarray(k, dtype=float)
    e = np.asarray(e, dtype=float)
    if k.shape != e.shape or k.ndim != 1:
        msg = f'require k and e of equal 1-D shape, got {k.shape} and {e.shape}'
        raise ValueError(msg)
    if not e.size:
        return dict.fromkeys(('ISE', 'IAE', 'ITSE', 'ITAE'), _NAN)
    e2, ea = e * e, np.abs(e)
    return {
        'ISE': float(e2.sum()),
        'IAE': float(ea.sum()),
        'ITSE': float((k * e2).sum()),
        'ITAE': float((k * ea).sum()),
    }


def step_info(
    t,
    y,
    reference: float = _NAN,
    *,
    y_initial: float | None = None,
    y_final: float | None = None,
    settling_threshold: float = 0.02,
    rise_limits: tuple[float, float] = (0.1, 0.9),
) -> dict[str, float]:
    """Rise time, settling time, overshoot and steady-state error of a step response.

    Args:
        t: array, shape (n,), times in s (increasing).
        y: array, shape (n,), response (rad).
        reference: the step's target r (rad), for the steady-state error r − y_final.
        y_initial: y₀; default ``y[0]``.
        y_final: final value; default ``y[-1]`` (python-control's choice for data).
        settling_threshold: band half-width as a fraction of |Δ| (default 2 %).
        rise_limits: fractions of Δ between which the rise time is measured (default 10-90 %).

    Returns:
        ``{'rise_time' (s), 'settling_time' (s), 'overshoot' (%), 'steady_state_error' (rad)}``;
        NaN where undefined (no samples, zero step, never reaching a level, never settling).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    out = dict.fromkeys(('rise_time', 'settling_time', 'overshoot', 'steady_state_error'), _NAN)
    if t.size < 2 or t.shape != y.shape:
        return out
    y0 = float(y[0]) if y_initial is None else float(y_initial)
    yf = float(y[-1]) if y_final is None else float(y_final)
    out['steady_state_error'] = float(reference) - yf
    step = yf - y0
    if not math.isfinite(step) or step == 0.0:
        return out
    yr = y - y0
    sgn = math.copysign(1.0, step)
    lo = np.flatnonzero(sgn * (yr - rise_limits[0] * step) >= 0)
    hi = np.flatnonzero(sgn * (yr - rise_limits[1] * step) >= 0)
    if lo.size and hi.size:
        out['rise_time'] = float(t[hi[0]] - t[lo[0]])
    outside = np.flatnonzero(np.abs(yr / step - 1.0) >= settling_threshold)
    settled = 0 if outside.size == 0 else int(outside[-1]) + 1
    if settled < t.size:
        out['settling_time'] = float(t[settled] - t[0])
    excess = float((sgn * yr).max()) - abs(step)
    out['overshoot'] = abs(100.0 * excess / step) if excess > 0 else 0.0
    return out


def total_variation(u) -> float:
    """Σ|u_k − u_{k−1}| of a voltage series (V); NaN for no samples."""
    u = np.asarray(u, dtype=float)
    return float(np.abs(np.diff(u)).sum()) if u.size else _NAN


def hf_share(u, dt: float, cutoff: float = 10.0) -> float:
    """Share of the spectral energy of ``u`` above ``cutoff`` Hz (0..1).

    The signal (sampled every ``dt`` s) is linearly detrended (least squares); the energy is
    |rfft|² without the DC bin. NaN with fewer than 4 samples or a signal that is exactly linear
    (no energy at all, e.g. saturated for the whole window).
    """
    u = np.asarray(u, dtype=float)
    if u.size < 4 or not dt > 0:
        return _NAN
    k = np.arange(u.size, dtype=float)
    coef = np.polyfit(k, u, 1)
    x = u - np.polyval(coef, k)
    power = np.abs(np.fft.rfft(x)) ** 2
    freq = np.fft.rfftfreq(u.size, dt)
    total = float(power[1:].sum())
    if not total > 1e-24 * max(1.0, float(np.dot(u, u))):
        return _NAN
    return float(power[1:][freq[1:] > cutoff].sum() / total)


def chattering(u, dt: float, saturated=None, cutoff: float = 10.0) -> dict[str, float]:
    """Chattering metrics of one voltage series.

    Args:
        u: array, shape (n,), voltage in V.
        dt: sample period in s.
        saturated: bool array, shape (n,), samples at the voltage limit (None: NaN fraction).
        cutoff: Hz, see :func:`hf_share`.

    Returns:
        ``{'total_variation' (V), 'hf_share' (0..1), 'saturated_fraction' (0..1)}``.
    """
    frac = _NAN
    if saturated is not None:
        s = np.asarray(saturated, dtype=bool)
        frac = float(s.mean()) if s.size else _NAN
    return {
        'total_variation': total_variation(u),
        'hf_share': hf_share(u, dt, cutoff),
        'saturated_fraction': frac,
    }
