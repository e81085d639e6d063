"""The gain search: a seeded Optuna TPE study per law over the ranges of ``ranges.yaml``.

Each round asks ``search.parallel`` candidates from the sampler, evaluates them side by side on
the engine (:mod:`heli_robustness.engine`: a local Dask cluster, an existing one, or this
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

from heli_common.params import load_params_file, package_config_path, package_defaults
from heli_common.shutdown import deferred_interrupt
from heli_tune.envelope import CONSTRAINTS, Envelope, evaluate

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
    'TuneError',
]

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
        if k.split('.')[0] in ('envelope', 'objective', 'constraints', 'criterion')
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


def best_trial(study):
    """The feasible complete trial with the lowest objective; if none is feasible, the one with
    the smallest total constraint violation. None without complete trials."""
    import optuna

    done = [
        t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE
    ]
    if not done:
        return None
    feasible = [t for t in done if t.user_attrs.get('feasible')]
    if feasible:
        return min(feasible, key=lambda t: (t.value, t.number))
    return min(
        done,
        key=lambda t: (sum(max(0.0, c) for c in t.user_attrs['constraints']), t.value, t.number),
    )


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
    progress: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run (or resume) the study of ``law`` until it holds ``budget`` complete candidates.

    Args:
        engine: a started :class:`heli_robustness.engine.Engine`.
        budget: candidates in total (default ``search.budget``), the start included.

    Returns:
        ``{'study', 'storage', 'best', 'start_trial', 'wall_s', 'evaluated', 'eval_s'}``.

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
    evaluated, eval_s = 0, 0.0
    while n_done < budget:
        k = min(per_round, budget - n_done)
        trials: list = []
        try:
            with deferred_interrupt():  # ask and suggest write the trial and its params
                trials.extend(study.ask() for _ in range(k))
                units = [(env, law, _suggest(t, rngs)) for t in trials]
            scores = engine.map(_score_unit, units)
        except BaseException:
            with deferred_interrupt():
                for t in trials:
                    study.tell(t, state=optuna.trial.TrialState.FAIL)
            raise
        with deferred_interrupt():
            for t, sc in zip(trials, scores):
                for key, val in _attrs(sc).items():
                    t.set_user_attr(key, val)
                for name, val in zip(CONSTRAINTS, sc['constraints']):  # constrained TPE: <= 0
                    t.set_constraint(name, float(val))
                study.tell(t, sc['objective'])
                evaluated += 1
                eval_s += sc['seconds']
        n_done += k
        best = best_trial(study)
        wall = time.perf_counter() - t0
        rate = evaluated / wall if wall > 0 else float('nan')
        left = (budget - n_done) / rate if rate > 0 else float('nan')
        progress(
            f'[tune {law} {n_done}/{budget}] best J {best.value:.4g} '
            f'({"feasible" if best.user_attrs.get("feasible") else "infeasible"}, '
            f'trial {best.number}); '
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
    }
