"""The gain search: a seeded Optuna TPE study per law over the ranges of ``ranges.yaml``.

Each round asks ``search.parallel`` candidates from the sampler, evaluates them side by side on
the engine (:mod:`heli_campaign.engine`: a local Dask cluster, an existing one, or this
process) and tells the results in trial order. The sampler sees the same history whatever the
number of workers, so the same seed and budget give the same gains. The first candidate is the
start (controller.yaml's gains unless another overlay is given), so the tuned law is never worse
than the default on the envelope when the default is feasible. Constraints go to the sampler with
``Trial.set_constraint`` (Optuna's constrained TPE); the best candidate is the feasible one with
the lowest objective.

Storage: a journal file per law by default, or any SQLAlchemy URL (``sqlite:///tune.db``,
``postgresql://...``), which several machines can share; a study is named after the law, the
seed and a digest of the settings and ranges, so a rerun with the same settings resumes it.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from heli_common.contract.params import load_params_file, package_config_path, package_defaults
from heli_common.system.shutdown import deferred_interrupt
from heli_tune.envelope import CONSTRAINTS, Envelope, evaluate
from heli_tune.validation import (
    complete,
    failure_counts,
    group_order,
    record_summary,
    screen,
    violation,
)

__all__ = [
    'NODE_NAME',
    'Range',
    'load_settings',
    'load_ranges',
    'law_ranges',
    'start_gains',
    'open_study',
    'tune_law',
    'best_trial',
    'trial_gains',
    'select',
    'TuneError',
    'VALIDATION',
]

#: Name of the constraint the validation screening sets (after the envelope's CONSTRAINTS).
VALIDATION = 'validation'

NODE_NAME = 'heli_tune'


class TuneError(ValueError):
    """Settings or ranges that cannot be tuned with; the message says which and why."""


@dataclass(frozen=True)
class Range:
    """Search range of one controller parameter, per axis [pitch, yaw].

    Attributes:
        name: controller parameter (``reaching_law.xi``).
        low, high: (2,) bounds in the parameter's unit.
        log: search on a log scale.
    """

    name: str
    low: tuple[float, float]
    high: tuple[float, float]
    log: bool


def load_settings(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """tune.yaml (or ``path`` over it) with robustness.yaml's ``criterion.*``, ``study.spread`` and
    ``study.perturbed`` (one definition of the tracking criterion for both tools)."""
    rob = package_defaults('heli_robustness', 'robustness.yaml', 'heli_montecarlo')
    cfg = {
        k: v
        for k, v in rob.items()
        if k.startswith('criterion.') or k in ('study.spread', 'study.perturbed')
    }
    cfg.update(package_defaults('heli_tune', 'tune.yaml', NODE_NAME))
    if path is not None:
        cfg.update(load_params_file(path, NODE_NAME))
    return cfg


def load_ranges(path: str | os.PathLike | None = None) -> dict[str, list[Range]]:
    """Law -> its ranges, from ``ranges.yaml`` (or ``path``).

    Raises:
        TuneError: a range without low/high, not of shape (2,), or with low > high or low <= 0
            on a log scale.
    """
    path = package_config_path('heli_tune', 'ranges.yaml') if path is None else Path(path)
    flat = load_params_file(path, NODE_NAME)
    found: dict[str, dict[str, dict[str, Any]]] = {}
    for key, value in flat.items():
        if not key.startswith('ranges.'):
            continue
        law, rest = key[len('ranges.') :].split('.', 1)
        name, attr = rest.rsplit('.', 1)
        found.setdefault(law, {}).setdefault(name, {})[attr] = value
    out: dict[str, list[Range]] = {}
    for law, params in found.items():
        out[law] = []
        for name, spec in params.items():
            try:
                low = tuple(float(v) for v in spec['low'])
                high = tuple(float(v) for v in spec['high'])
            except (KeyError, TypeError) as err:
                raise TuneError(
                    f'{path}: range {law}/{name} needs low and high [pitch, yaw]'
                ) from err
            log = bool(spec.get('log', False))
            if len(low) != 2 or len(high) != 2:
                raise TuneError(f'{path}: range {law}/{name}: low and high must be [pitch, yaw]')
            if any(a > b for a, b in zip(low, high)) or (log and min(low) <= 0):
                raise TuneError(
                    f'{path}: range {law}/{name}: need low <= high (and low > 0 on a log '
                    f'scale), got low {list(low)} high {list(high)}'
                )
            out[law].append(Range(name, low, high, log))
    return out


def law_ranges(
    ranges: Mapping[str, list[Range]], law: str, controller: Mapping[str, Any]
) -> list[Range]:
    """The ranges of ``law``, checked against the controller's parameter names.

    Raises:
        TuneError: no ranges for the law, or a name the controller does not have.
    """
    if law not in ranges:
        raise TuneError(f'no search ranges for law {law!r} (ranges.yaml has {", ".join(ranges)})')
    bad = [r.name for r in ranges[law] if r.name not in controller]
    if bad:
        raise TuneError(f'ranges of {law}: {bad} are not heli_smc_controller parameters')
    return ranges[law]


def start_gains(
    rngs: list[Range], controller: Mapping[str, Any], overlay: str | os.PathLike | None = None
) -> dict[str, list[float]]:
    """The first candidate: the ranged parameters of controller.yaml, or of ``overlay`` (a params
    file for heli_smc_controller, e.g. a deliberately bad start or an earlier result)."""
    values = dict(controller)
    if overlay is not None:
        values.update(load_params_file(overlay, 'heli_smc_controller'))
    return {r.name: [float(v) for v in values[r.name]] for r in rngs}


def _digest(law: str, cfg: Mapping[str, Any], rngs: list[Range], start: Mapping[str, Any]) -> str:
    keys = sorted(
        k
        for k in cfg
        if k.split('.')[0] in ('envelope', 'objective', 'constraints', 'criterion', 'validation')
        or k
        in ('study.spread', 'study.perturbed', 'search.parallel', 'search.startup', 'scenario')
    )
    doc = {
        'law': law,
        'cfg': {k: cfg[k] for k in keys},
        'ranges': [r.__dict__ for r in rngs],
        'start': start,
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:10]


def open_study(
    law: str,
    cfg: Mapping[str, Any],
    rngs: list[Range],
    start: Mapping[str, Any],
    out: Path,
    storage: str = '',
):
    """Create or load the Optuna study of ``law`` (seeded TPE with the envelope's constraints).

    Args:
        storage: '' for the journal file ``out/<law>/study.journal``, else an SQLAlchemy URL.

    Returns:
        (study, storage description).
    """
    import warnings

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings('ignore', category=optuna.exceptions.ExperimentalWarning)
    if storage:
        where = storage
        store: Any = optuna.storages.RDBStorage(storage)
    else:
        from optuna.storages.journal import JournalFileBackend

        path = out / law / 'study.journal'
        path.parent.mkdir(parents=True, exist_ok=True)
        where = str(path)
        store = optuna.storages.JournalStorage(JournalFileBackend(str(path)))
    sampler = optuna.samplers.TPESampler(
        seed=int(cfg['search.seed']),
        n_startup_trials=int(cfg['search.startup']),
        multivariate=True,
    )
    name = f'heli_tune-{law}-seed{int(cfg["search.seed"])}-{_digest(law, cfg, rngs, start)}'
    study = optuna.create_study(
        study_name=name, storage=store, sampler=sampler, direction='minimize', load_if_exists=True
    )
    return study, where


def _suggest(trial, rngs: list[Range]) -> dict[str, list[float]]:
    return {
        r.name: [
            trial.suggest_float(f'{r.name}[{i}]', r.low[i], r.high[i], log=r.log) for i in range(2)
        ]
        for r in rngs
    }


def trial_gains(trial, rngs: list[Range]) -> dict[str, list[float]]:
    """The gains of a finished trial, controller parameter -> [pitch, yaw]."""
    return {r.name: [float(trial.params[f'{r.name}[{i}]']) for i in range(2)] for r in rngs}


def _attrs(score: Mapping[str, Any]) -> dict[str, Any]:
    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        if isinstance(v, float) and not math.isfinite(v):
            return 1e12
        return v

    return clean(dict(score))


def _score_unit(env: Envelope, law: str, gains: dict[str, list[float]]) -> dict[str, Any]:
    """One candidate on the envelope (a Dask work unit)."""
    return evaluate(env, law, gains)


def _complete_trials(study, budget: int | None = None) -> list:
    import optuna

    return [
        t
        for t in study.get_trials(deepcopy=False)
        if t.state == optuna.trial.TrialState.COMPLETE and (budget is None or t.number < budget)
    ]


def _screen_failed(t) -> bool:
    rec = t.user_attrs.get('validation')
    return bool(rec) and rec.get('failed') is not None


def best_trial(study, budget: int | None = None):
    """Among the complete trials (numbered below ``budget``), the one with the lowest objective
    that meets the envelope's constraints and did not fail its validation screening; if none,
    the one with the smallest total violation of the envelope's constraints. None without
    complete trials. (The tuned gains are :func:`select`'s: validated in full.)"""
    done = _complete_trials(study, budget)
    if not done:
        return None
    feasible = [t for t in done if t.user_attrs.get('feasible') and not _screen_failed(t)]
    if feasible:
        return min(feasible, key=lambda t: (t.value, t.number))
    feasible = [t for t in done if t.user_attrs.get('feasible')]
    if feasible:
        return min(feasible, key=lambda t: (t.value, t.number))
    return min(
        done,
        key=lambda t: (sum(max(0.0, c) for c in t.user_attrs['constraints']), t.value, t.number),
    )


def select(
    study,
    law: str,
    venv: Envelope | None,
    cfg: Mapping[str, Any],
    rngs: list[Range],
    engine,
    *,
    budget: int | None = None,
    progress: Callable[[str], None] = print,
) -> dict[str, Any]:
    """The tuned gains of a study: the candidate with the lowest objective among those that
    meet the envelope's constraints and pass validation (:mod:`heli_tune.validation`).

    The candidates numbered below ``budget`` (all: None) that meet the envelope's constraints
    are taken in the order of their objective; one that failed its screening in the search is
    skipped; the others are validated on every group (the groups its screening checked are not
    run again) until one passes or ``validation.candidates`` have been validated. Records are
    kept in the study (user attribute ``validation:<trial>``), so a rerun or a smaller budget
    reuses them; every decision depends on the trials below ``budget`` only, so the result is
    what a run with that budget gives. If none passes: the validated candidate with the highest
    lowest share (``passed`` False, the report says so). Without a validation set (``venv``
    None): :func:`best_trial`.

    Returns:
        ``{'best' (trial), 'validation' (its record or None), 'passed' (bool or None),
        'validated' [{'number', 'objective', 'passed', 'failed', 'min_share'}], 'seconds'}``.
    """
    import time

    t0 = time.perf_counter()
    if venv is None:
        return {'best': best_trial(study, budget), 'validation': None, 'passed': None,
                'validated': [], 'seconds': 0.0}  # fmt: skip
    done = sorted(_complete_trials(study, budget), key=lambda t: t.number)
    fails = failure_counts([t.user_attrs.get('validation') for t in done])
    cands = sorted(
        (t for t in done if t.user_attrs.get('feasible')), key=lambda t: (t.value, t.number)
    )
    if not cands:  # nothing meets the envelope: validate the least violating one, for its share
        cands = [best_trial(study, budget)]
    limit = max(1, int(cfg['validation.candidates']))
    first = int(cfg['validation.screen'])
    max_runs = int(cfg.get('study.max_batch_runs', 4000))
    stored = dict(study.user_attrs)
    tried, chosen, validated = 0, None, []
    records: dict[int, dict[str, Any]] = {}
    for t in cands:
        screened = t.user_attrs.get('validation')
        if screened and screened.get('failed') is not None:
            records[t.number] = screened
            continue
        if tried >= limit:
            break
        key = f'validation:{t.number}'
        rec = stored.get(key)
        if rec is None:
            order = (screened or {}).get('order') or group_order(
                venv, fails, t.user_attrs.get('groups', {})
            )
            rec = complete(
                venv, law, trial_gains(t, rngs), screened, order, engine,
                first=first, max_runs=max_runs,
            )  # fmt: skip
            rec = _attrs(record_summary(rec))
            with deferred_interrupt():
                study.set_user_attr(key, rec)
            progress(
                f'[validate {law}] trial {t.number} (J {t.value:.4g}): '
                + ('passes' if rec['passed'] else f'fails on {rec["failed"]}')
                + f' (lowest share {100 * rec["min_share"]:.2f} % of {rec["runs"]} plants)'
            )
        tried += 1
        records[t.number] = rec
        if rec.get('failed') and rec['failed'] != 'saturation':
            fails[rec['failed']] += 1
        validated.append(
            {'number': t.number, 'objective': t.value, 'passed': bool(rec['passed']),
             'failed': rec['failed'], 'min_share': rec['min_share']}
        )  # fmt: skip
        if rec['passed']:
            chosen = t
            break
    if chosen is None:
        pool = [t for t in cands if t.number in records and records[t.number].get('groups')]
        if pool:
            chosen = min(
                pool,
                key=lambda t: (-float(records[t.number]['min_share']), t.value, t.number),
            )
        else:
            chosen = cands[0]
    rec = records.get(chosen.number)
    return {
        'best': chosen,
        'validation': rec,
        'passed': bool(rec and rec.get('passed')),
        'validated': validated,
        'seconds': time.perf_counter() - t0,
    }


def tune_law(
    law: str,
    env: Envelope,
    cfg: Mapping[str, Any],
    rngs: list[Range],
    start: dict[str, list[float]],
    engine,
    *,
    out: Path,
    storage: str = '',
    budget: int | None = None,
    venv: Envelope | None = None,
    progress: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run (or resume) the study of ``law`` until it holds ``budget`` complete candidates.

    With a validation set ``venv``, a candidate that meets the envelope's constraints with a
    lower objective than every candidate that passed screening so far is screened on it
    (:func:`heli_tune.validation.screen`, ``validation.screen`` groups, the likeliest to fail
    first) before it is told; the outcome is its ``validation`` constraint.

    Args:
        engine: a started :class:`heli_campaign.engine.Engine`.
        budget: candidates in total (default ``search.budget``), the start included.
        venv: the validation set (:func:`heli_tune.envelope.build_envelope` with
            ``validation.runs`` and ``validation.seed``), or None.

    Returns:
        ``{'study', 'storage', 'best', 'start_trial', 'wall_s', 'evaluated', 'eval_s',
        'screened', 'screen_s'}`` (``best``: :func:`best_trial`).

    Raises:
        KeyboardInterrupt: after marking the round's running candidates as failed (the storage
            keeps every finished one; a rerun resumes).
    """
    import optuna

    budget = int(cfg['search.budget'] if budget is None else budget)
    per_round = max(1, int(cfg['search.parallel']))
    # Every write to the storage runs with Ctrl-C held off (deferred_interrupt): a
    # KeyboardInterrupt inside Optuna's journal lock, taken or released, leaves a broken lock
    # and a FileNotFoundError instead of a clean stop. Only the evaluation is cut short.
    with deferred_interrupt():
        study, where = open_study(law, cfg, rngs, start, out, storage)
        complete = optuna.trial.TrialState.COMPLETE
        n_done = sum(t.state == complete for t in study.get_trials(deepcopy=False))
        if n_done == 0 and not study.get_trials(deepcopy=False):
            study.enqueue_trial({f'{k}[{i}]': v[i] for k, v in start.items() for i in range(2)})
    t0 = time.perf_counter()
    evaluated, eval_s, screened, screen_s = 0, 0.0, 0, 0.0
    history = sorted(_complete_trials(study), key=lambda t: t.number)
    fails = failure_counts([t.user_attrs.get('validation') for t in history])
    passed = [
        t.value
        for t in history
        if t.user_attrs.get('validation') and t.user_attrs['validation'].get('failed') is None
    ]
    best_ok = min(passed) if passed else None  # lowest J that passed screening
    while n_done < budget:
        k = min(per_round, budget - n_done)
        trials: list = []
        try:
            with deferred_interrupt():  # ask and suggest write the trial and its params
                trials.extend(study.ask() for _ in range(k))
                units = [(env, law, _suggest(t, rngs)) for t in trials]
            scores = engine.map(_score_unit, units)
            recs = []
            for (_, _, gains), sc in zip(units, scores):  # in trial order: the history decides
                rec = None
                if (
                    venv is not None
                    and sc['feasible']
                    and (best_ok is None or sc['objective'] < best_ok)
                ):
                    order = group_order(venv, fails, sc['groups'])
                    rec = screen(venv, law, gains, order, engine, int(cfg['validation.screen']))
                    screened += 1
                    screen_s += rec['seconds']
                    if rec['failed'] is None:
                        best_ok = sc['objective']
                    elif rec['failed'] != 'saturation':
                        fails[rec['failed']] += 1
                    rec = {**record_summary(rec), 'order': rec['order']}
                recs.append(rec)
        except BaseException:
            with deferred_interrupt():
                for t in trials:
                    study.tell(t, state=optuna.trial.TrialState.FAIL)
            raise
        with deferred_interrupt():
            for t, sc, rec in zip(trials, scores, recs):
                for key, val in _attrs({**sc, 'validation': rec}).items():
                    t.set_user_attr(key, val)
                for name, val in zip(CONSTRAINTS, sc['constraints']):  # constrained TPE: <= 0
                    t.set_constraint(name, float(val))
                t.set_constraint(VALIDATION, violation(rec))
                study.tell(t, sc['objective'])
                evaluated += 1
                eval_s += sc['seconds']
        n_done += k
        best = best_trial(study)
        wall = time.perf_counter() - t0
        rate = evaluated / wall if wall > 0 else float('nan')
        left = (budget - n_done) / rate if rate > 0 else float('nan')
        state = 'feasible' if best.user_attrs.get('feasible') else 'infeasible'
        if venv is not None and best.user_attrs.get('validation'):
            state += ', failed screening' if _screen_failed(best) else ', passed screening'
        progress(
            f'[tune {law} {n_done}/{budget}] best J {best.value:.4g} '
            f'({state}, trial {best.number}); {screened} screened on the validation set; '
            f'{rate:.2f} candidates/s, ~{left:.0f} s left'
        )
    start_trial = next((t for t in study.get_trials(deepcopy=False) if t.number == 0), None)
    return {
        'study': study,
        'storage': where,
        'best': best_trial(study),
        'start_trial': start_trial,
        'wall_s': time.perf_counter() - t0,
        'evaluated': evaluated,
        'eval_s': eval_s,
        'screened': screened,
        'screen_s': screen_s,
    }
