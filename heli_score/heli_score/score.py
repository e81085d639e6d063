"""Score one bag: the SPEC 8 ``metrics.json`` dictionary.

Alignment (by header stamp, integer ns): the reference r is the setpoint of
``/heli/controller_state`` (the reference before the controller's prefilter, what the user asked
for, as the paper's e = r − y; the tracked ``reference`` for bags without it)
(whose stamp is the stamp of the measurement it answers), the truth y from
``/heli/ground_truth``, the measurement from ``/heli/measured_joint_states``. Samples are paired
where the stamps are equal; if fewer than ``align_min_fraction`` of the samples pair up (e.g. a
realtime run whose nodes stamp differently), each sample takes the latest reference at or before
it (zero-order hold). Time t is in s from the run's first paired sample t₀; the sample index is
k = round((t − t₀)/dt) with dt the median stamp step, so truth and measurement share k and a
dropped message does not shift the later ones.

Post-fault window: from the first fault's effective start: the latest of its ``start`` and the
stamp of the first ``/heli/fault_state`` listing it (a start in the past means "now"). Its keys
``truth_post_fault``, ``measured_post_fault``, ``truth_samples_post_fault``,
``measured_samples_post_fault`` hold the same integrals over t ≥ t_fault with t and k still
counted from the run's start, so whole = before + after.

Step metrics: on the truth from t₀ until the fault, cut where the reference first moves against
the initial error r₀ − y₀ (a square wave's first switch); the target is the reference at the
window's end, so a step and a smoothed (pre-filtered) step are both handled. Chattering: on
``/heli/voltage_cmd`` (the controller's output; ``/heli/motor_voltages`` if absent); saturated
where the controller's raw command differs from the saturated one (``controller_state``), else
where |u| reaches the limit.

FDI (only when the bag has ``/heli/fdi_state``, the controller's ``fdi.mode`` monitor/active): an
``fdi`` section (:func:`fdi_section`): detection delay, isolation and its correctness (location and
axes against the injected fault), false alarms, the largest fault-free statistic, the final
estimates, and the true tracking error after the fault (heli_fdi.metrics).

Undefined metrics are ``None`` (JSON null).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from heli_bag.errors import BagContentError
from heli_common.contract import graph
from heli_common.contract.jsonsafe import json_safe
from heli_common.contract.params import load_params_file, package_config_path
from heli_fdi import metrics as fm
from heli_fdi.fdi import ESTIMATE_FIELDS
from heli_score import metrics
from heli_score.bagio import read_run
from heli_score.run import RunData

__all__ = ['CONVENTIONS', 'score_bag', 'score_run', 'load_config', 'fault_start_ns', 'fdi_section']

CONVENTIONS = ('seconds', 'samples')
AXES = ('pitch', 'yaw')


def load_config(overrides: dict | None = None) -> dict:
    """Scoring thresholds from ``heli_score/config/score.yaml`` (plus ``overrides``)."""
    cfg = load_params_file(package_config_path('heli_score', 'score.yaml'), 'heli_score')
    cfg.update(overrides or {})
    return cfg


_clean = json_safe


def _increasing(t: np.ndarray) -> bool:
    return t.size < 2 or bool(np.all(t[1:] > t[:-1]))


def _common(ta: np.ndarray, tb: np.ndarray):
    """``np.intersect1d(ta, tb, return_indices=True)[1:]``; by binary search when both increase.

    For strictly increasing stamps (every bag heli-ftc writes) the result is the same, without
    intersect1d's sort of both arrays (a sixth of the time and memory of a one-hour bag's score).
    """
    if not (_increasing(ta) and _increasing(tb)) or not tb.size:
        _, ia, ib = np.intersect1d(ta, tb, assume_unique=False, return_indices=True)
        return ia, ib
    j = np.searchsorted(tb, ta)
    hit = tb[np.minimum(j, tb.size - 1)] == ta
    return np.flatnonzero(hit), j[hit]


def _pair(ta: np.ndarray, tb: np.ndarray, min_fraction: float):
    """Indices (ia, ib) pairing stamps of a with b: equal stamps, else zero-order hold of b."""
    ia, ib = _common(ta, tb)
    if ta.size and ia.size >= min_fraction * min(ta.size, tb.size):
        return ia, ib
    ib = np.searchsorted(tb, ta, side='right') - 1
    keep = ib >= 0
    return np.flatnonzero(keep), ib[keep]


def _monotone_end(r: np.ndarray, direction: float, eps: float = 1e-12) -> int:
    """Length of the leading part of ``r`` that never moves against ``direction``.

    ``direction`` is the sign of the initial error r₀ − y₀ (the way the step goes); 0 (an initial
    error below 1 % of the reference, e.g. a recording that began mid-run) takes the reference's
    first move.
    """
    d = np.diff(r)
    moving = np.flatnonzero(np.abs(d) > eps)
    if not moving.size:
        return int(r.size)
    if direction == 0:
        direction = np.sign(d[moving[0]])
    back = np.flatnonzero(np.sign(d) == -direction)
    back = back[np.abs(d[back]) > eps]
    return int(back[0]) + 1 if back.size else int(r.size)


def fault_start_ns(run: RunData) -> int | None:
    """Effective start (ns) of the first fault, or None for a fault-free run."""
    starts = []
    for f in run.faults:
        s = max(int(round(f['start'] * 1e9)), f['listed_ns'])
        starts.append(s)
    return min(starts) if starts else None


def _first_fault(run: RunData) -> dict:
    if not run.faults:
        return {}
    t = fault_start_ns(run)
    f = min(run.faults, key=lambda f: max(int(round(f['start'] * 1e9)), f['listed_ns']))
    out = {k: f[k] for k in ('id', 'target', 'model', 'magnitude', 'start', 'duration', 'seed')}
    out['effective_start'] = t / 1e9
    out['count'] = len(run.faults)
    return out


def score_run(
    run: RunData, case: str | None = None, convention: str = 'seconds', config: dict | None = None
) -> dict:
    """Metrics dictionary of a bag already read (see module doc and SPEC 8).

    Raises:
        heli_bag.errors.BagContentError: ``/heli/ground_truth`` or ``/heli/controller_state``
            missing or not aligned (a BagError and a ValueError).
    """
    if convention not in CONVENTIONS:
        msg = f'convention must be one of {", ".join(CONVENTIONS)}, got {convention!r}'
        raise ValueError(msg)
    cfg = load_config() if config is None else config
    truth = run.series.get('truth')
    ctrl = run.series.get('controller')
    missing = [
        t.name
        for t, s in ((graph.GROUND_TRUTH, truth), (graph.CONTROLLER_STATE_TOPIC, ctrl))
        if s is None or not len(s)
    ]
    if missing:
        msg = f'{run.path}: bag has no messages on {" and ".join(missing)}'
        raise BagContentError(msg)
    minf = float(cfg['align_min_fraction'])
    it, ic = _pair(truth.t, ctrl.t, minf)
    if it.size < 2:
        msg = f'{run.path}: ground truth and controller state share fewer than 2 stamps'
        raise BagContentError(msg)
    t_ns = truth.t[it]
    t0 = int(t_ns[0])
    steps = np.diff(truth.t)
    steps = steps[steps > 0]
    dt = float(np.median(steps)) / 1e9 if steps.size else float('nan')
    del steps  # n-sized temporaries are dropped as soon as used (a one-hour bag: 6 MB each)
    tf = fault_start_ns(run)

    def seconds_and_index(stamps):
        t = (stamps - t0) / 1e9
        k = np.rint(t / dt) if dt > 0 else np.arange(t.size, dtype=float)
        return t, k

    # errors against the setpoint (the reference before the controller's prefilter), as the
    # paper's e = r − y; bags of controllers without one use the tracked reference
    ref_key = 'setpoint' if 'setpoint' in ctrl.fields else 'reference'
    ref_truth = ctrl.fields[ref_key][ic]
    y_truth = truth.fields['position'][it]
    del it, ic
    meas = run.series.get('measured')
    if meas is not None and len(meas):
        im, icm = _pair(meas.t, ctrl.t, minf)
        keep = meas.t[im] >= t0
        im, icm = im[keep], icm[keep]
        m_ns, y_meas, ref_meas = meas.t[im], meas.fields['position'][im], ctrl.fields[ref_key][icm]
        del im, icm, keep
    else:
        m_ns, y_meas, ref_meas = np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2))

    axes = {}
    for j, ax in enumerate(AXES):
        entry: dict = {}
        for label, stamps, r, y in (
            ('truth', t_ns, ref_truth, y_truth),
            ('measured', m_ns, ref_meas, y_meas),
        ):
            e = r[:, j] - y[:, j] if len(stamps) else np.zeros(0)
            t, k = seconds_and_index(stamps)
            entry[label] = metrics.error_integrals(t, e)
            entry[f'{label}_samples'] = metrics.error_sums(k, e)
            if tf is not None:
                post = stamps >= tf
                entry[f'{label}_post_fault'] = metrics.error_integrals(t[post], e[post])
                entry[f'{label}_samples_post_fault'] = metrics.error_sums(k[post], e[post])
                del post
            del e, t, k
        # step metrics: truth before the fault, while the reference moves one way (a step or a
        # smoothed step); the target is the reference where that window ends
        end = t_ns.size
        if tf is not None:
            end = int(np.searchsorted(t_ns, tf, side='left'))
        e0 = ref_truth[0, j] - y_truth[0, j]
        scale = float(np.abs(ref_truth[:end, j]).max()) if end else 0.0
        end = _monotone_end(ref_truth[:end, j], np.sign(e0) if abs(e0) > 0.01 * scale else 0.0)
        t_step, _ = seconds_and_index(t_ns[:end])
        target = ref_truth[end - 1, j] if end else float('nan')
        entry['step'] = metrics.step_info(
            t_step,
            y_truth[:end, j],
            target,
            settling_threshold=float(cfg['settling_threshold']),
            rise_limits=tuple(cfg['rise_limits']),
        )
        axes[ax] = entry
        del t_step
    del m_ns, y_meas, ref_meas, stamps, r, y

    control = {}
    volt = run.series.get('voltage_cmd') or run.series.get('motor_voltages')
    if volt is not None and len(volt):
        u = volt.fields['voltage']
        ic2 = _pair(volt.t, ctrl.t, minf)[1] if 'command_raw' in ctrl.fields else None
        for j, ax in enumerate(AXES):
            limit = float(cfg['v_max_p' if ax == 'pitch' else 'v_max_y'])
            if ic2 is not None:  # one axis at a time: the same values, half the temporaries
                raw, cmd = ctrl.fields['command_raw'][ic2, j], ctrl.fields['command'][ic2, j]
                s = np.abs(raw - cmd) > 1e-9 * np.maximum(1.0, np.abs(raw))
                del raw, cmd
            else:
                s = np.abs(u[:, j]) >= limit * (1 - 1e-9)
            control[ax] = metrics.chattering(u[:, j], dt, s, float(cfg['hf_cutoff']))
            del s
    else:
        for ax in AXES:
            control[ax] = metrics.chattering(np.zeros(0), dt, None, float(cfg['hf_cutoff']))

    extra = {}
    if run.fdi:
        extra['fdi'] = fdi_section(run, t_ns, ref_truth, y_truth, tf)
    return _clean(
        {
            'case': case if case is not None else run.path.name,
            'law': ctrl.law,
            'fault': _first_fault(run),
            'axes': axes,
            'control': control,
            'samples': int(t_ns.size),
            'dt': dt,
            'convention': convention,
            'bag': str(run.path),
            'topics': dict(sorted(run.counts.items())),
            **extra,
        }
    )


def fdi_section(
    run: RunData,
    t_ns: np.ndarray,
    ref: np.ndarray,
    y_true: np.ndarray,
    tf: int | None,
    settle: float = 3.0,
    tol: float = 0.02,
) -> dict:
    """The ``fdi`` metrics of a bag with ``/heli/fdi_state`` (heli_interfaces/FdiState messages).

    Args:
        run: the bag (``run.fdi`` non-empty).
        t_ns: (n,) stamps of the truth samples, ns. ref: (n, 2) setpoint, rad. y_true: (n, 2)
            true angles, rad.
        tf: effective start of the first fault, ns (None: fault-free run).
        settle: s after the fault from which ``steady_abs`` is taken. tol: rad, recovery band.

    Times are stamps in s (the clock of the faults' ``start``); delays relative to ``tf``.
    """
    msgs = run.fdi
    stamps = [_stamp_ns(m.header.stamp) for m in msgs]
    last = msgs[-1]
    h = float(last.threshold)
    t_fault = tf / 1e9 if tf is not None else None
    t_det = (
        _stamp_ns(last.detect_time) * 1e-9 if last.detected else None
    )  # the core's t: stamp·1e-9
    iso = next((s for s, m in zip(stamps, msgs) if m.isolated), None)
    isolated = {
        'location': last.location,
        'model': last.model,
        'axes': [a for a, on in zip(('pitch', 'yaw'), last.axes) if on],
    }
    before = [(s, m) for s, m in zip(stamps, msgs) if tf is None or s < tf]
    stat_max = max(
        (
            max((float(v) for v in m.statistics if math.isfinite(v)), default=0.0)
            for _, m in before
        ),
        default=math.nan,
    )
    duration_ff = (before[-1][0] - before[0][0]) / 1e9 if len(before) > 1 else 0.0
    alarm_ff = int(t_det is not None and (t_fault is None or t_det < t_fault))
    out = {
        'mode': last.mode,
        'samples': len(msgs),
        'threshold': h,
        'detected': bool(last.detected),
        't_detect': t_det,
        'detection_delay': (
            fm.detection_delay(t_det, t_fault)
            if t_fault is not None and t_det is not None
            else None
        ),
        'isolated': isolated,
        't_isolate': iso / 1e9 if iso is not None else None,
        'isolation_delay': (
            iso / 1e9 - t_fault if iso is not None and t_fault is not None else None
        ),
        'isolation_correct': (
            fm.isolation_correct(isolated, fm.true_fault(run.faults)) if run.faults else None
        ),
        'estimate': {
            key: [float(v) for v in getattr(last, name)]
            for key, name in ESTIMATE_FIELDS.get(last.location, {}).items()
        },
        'compensating': any(bool(m.compensating) for m in msgs),
        'false_alarms': alarm_ff,
        'fault_free_duration': duration_ff,
        'false_alarms_per_hour': fm.false_alarms_per_hour(alarm_ff, duration_ff),
        'max_statistic_fault_free': stat_max / h if h > 0 else None,
    }
    if t_fault is not None and len(t_ns) > 1:
        out['tracking_after_fault'] = fm.tracking_after_fault(
            t_ns / 1e9, ref, y_true, t_fault, settle=settle, tol=tol
        )
    return out


def _stamp_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer ns."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def score_bag(
    path: str | Path,
    case: str | None = None,
    convention: str = 'seconds',
    config: dict | None = None,
) -> dict:
    """Score the bag folder ``path`` (MCAP or sqlite3): the SPEC 8 ``metrics.json`` dict.

    Args:
        path: rosbag2 folder.
        case: the ``case`` value; default the folder's name (its parent's name when the folder
            is called ``bag``, as ``heli_experiment`` lays runs out: ``DIR/<case>/bag``).
        convention: ``'seconds'`` or ``'samples'``: which form tables show first (both are in
            the dict: ``truth``/``measured`` in seconds, ``*_samples`` as sample sums).
        config: thresholds (default :func:`load_config`).

    Raises:
        heli_bag.errors.BagError: unreadable, truncated or corrupt bag (BagReadError), or one
            without the needed topics (BagContentError).
    """
    path = Path(path)
    if case is None:
        case = path.resolve().parent.name if path.name == 'bag' else path.name
    return score_run(read_run(path), case, convention, config)
