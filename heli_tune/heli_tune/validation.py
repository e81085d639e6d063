"""Validation of candidates on plants they were not tuned on (pure NumPy, batched closed loop).

The **validation set** is ``validation.runs`` plants (``validation.seed``: neither the envelope's
draw nor the Monte-Carlo study's), under the envelope's faults, each on time and
``constraints.delay`` samples late: one (fault, delay) **group** of runs each. A candidate
**passes** when every group meets ``constraints.min_within`` under ``validation.rule`` (at most
:func:`heli_tune.envelope.allowed_failures` runs out of the bound) and the mean saturated share
of the undelayed runs stays at most ``constraints.max_saturation``: the envelope's constraints,
on 400 plants instead of 16. With the rule ``interval`` (the default) a group meets 99 % when the
lower end of its share's Wilson 95 % interval does, which at 400 plants means no run out: the
validation set then *shows* ≥ 99 %, where the bare share (rule ``share``, at most 4 of 400 out)
would pass gains whose share on other plants is below it as often as not.

It runs in two places (``heli_tune/README.md``):

* **in the search** (:func:`screen`): a candidate that meets the envelope's constraints with a
  lower objective than every candidate that passed screening so far is checked on the group most
  likely to fail (the groups on which this law's candidates failed most often, then the one
  closest to the bound on the envelope, :func:`group_order`); the outcome is its
  ``validation`` constraint, so the sampler learns where the envelope's optimum does not carry
  over to other plants;
* **after the search** (:func:`complete`, :func:`heli_tune.search.select`): the candidates are
  validated on every group in the order of their objective until one passes.

Every decision depends on the study's history only, so the result is the same on any number of
workers, and the first ``N`` candidates of a study are exactly what a run with budget ``N`` gives.
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Mapping, Sequence

from heli_tune.envelope import Envelope, group_key, simulate_groups

__all__ = [
    'group_order',
    'screen',
    'complete',
    'record_summary',
    'violation',
    'failure_counts',
]


def _keys(env: Envelope) -> list[tuple[str, int]]:
    return [(f, d) for d in (0, env.delay) for f in env.faults]


def group_order(
    env: Envelope, failures: Mapping[str, int], envelope_groups: Mapping[str, Mapping[str, Any]]
) -> list[str]:
    """The validation groups, the one most likely to fail first: most failures of this law's
    earlier candidates, then the largest worst error over the envelope relative to the bound
    (``'worst'`` of :func:`heli_tune.envelope.simulate_groups`), then the envelope's order."""
    keys = [group_key(f, d) for f, d in _keys(env)]
    return sorted(
        keys,
        key=lambda k: (
            -int(failures.get(k, 0)),
            -float(envelope_groups.get(k, {}).get('worst', 0.0)),
            keys.index(k),
        ),
    )


def _unit(venv: Envelope, law: str, gains, keys: Sequence[tuple[str, int]]):
    """One batch of validation groups (a Dask work unit)."""
    return simulate_groups(venv, law, gains, keys)


def _parse(key: str) -> tuple[str, int]:
    f, d = key.rsplit('@', 1)
    return f, int(d)


def _finish(venv: Envelope, rec: dict[str, Any]) -> dict[str, Any]:
    """``passed``, ``failed`` (first group in order out of its allowance) and ``min_share``."""
    allowed = venv.allowed
    checked = [k for k in rec['order'] if k in rec['groups']]
    failed = next((k for k in checked if rec['groups'][k]['fail'] > allowed), None)
    complete = len(checked) == len(rec['order'])
    sat = None
    if all(group_key(f, 0) in rec['groups'] for f in venv.faults):
        sat = sum(rec['groups'][group_key(f, 0)]['sat'] for f in venv.faults) / len(venv.faults)
    if failed is not None:
        passed = False
    elif complete:
        passed = sat is not None and sat <= venv.max_saturation
        if not passed:
            failed = 'saturation'
    else:
        passed = None
    rec.update(
        {
            'failed': failed,
            'complete': complete,
            'saturation': sat,
            'min_share': min(rec['groups'][k]['within'] for k in checked) if checked else None,
            'passed': passed,
            'allowed': allowed,
            'runs': venv.runs,
        }
    )
    return rec


def screen(
    venv: Envelope,
    law: str,
    gains: Mapping[str, Sequence[float]],
    order: Sequence[str],
    engine,
    groups: int = 1,
) -> dict[str, Any]:
    """The first ``groups`` groups of ``order`` on the validation set (in the search).

    Returns:
        the record: ``{'order', 'groups' {key: figures}, 'passed' (False if a group failed,
        None: not every group checked), 'failed', 'complete', 'min_share', 'saturation',
        'allowed', 'runs', 'seconds'}``.
    """
    import time

    t0 = time.perf_counter()
    keys = [_parse(k) for k in order[: max(1, int(groups))]]
    parts = engine.map(_unit, [(venv, law, dict(gains), [k]) for k in keys])
    rec = {'order': list(order), 'groups': {}}
    for p in parts:
        rec['groups'].update(p)
    rec = _finish(venv, rec)
    rec['seconds'] = time.perf_counter() - t0
    return rec


def complete(
    venv: Envelope,
    law: str,
    gains: Mapping[str, Sequence[float]],
    rec: Mapping[str, Any] | None,
    order: Sequence[str],
    engine,
    *,
    first: int = 1,
    max_runs: int = 4000,
) -> dict[str, Any]:
    """Validate on every group: the ones ``rec`` (a screening) has not checked yet; if ``rec``
    is None, the first ``first`` groups of ``order`` alone first (a failure there ends it),
    then the rest, in batches of at most ``max_runs`` runs per delay (runs on one plant share
    their fault-free start, so a batch of several faults costs less per run).

    Returns:
        the record of :func:`screen`, complete unless a group of the first stage failed.
    """
    import time

    t0 = time.perf_counter()
    if rec is None:
        rec = screen(venv, law, gains, order, engine, first)
        if rec['passed'] is False:
            return rec
    rec = {'order': list(rec['order']), 'groups': dict(rec['groups']),
           'seconds': float(rec.get('seconds', 0.0))}  # fmt: skip
    todo = [_parse(k) for k in rec['order'] if k not in rec['groups']]
    per = max(1, int(max_runs) // venv.runs)
    units = []
    for d in sorted({d for _, d in todo}):
        same = [k for k in todo if k[1] == d]
        units += [same[i : i + per] for i in range(0, len(same), per)]
    if units:
        for p in engine.map(_unit, [(venv, law, dict(gains), u) for u in units]):
            rec['groups'].update(p)
    rec = _finish(venv, rec)
    rec['seconds'] += time.perf_counter() - t0
    return rec


def violation(rec: Mapping[str, Any] | None) -> float:
    """The ``validation`` constraint of a candidate (<= 0: met or not checked): the largest
    excess of runs out of the bound over the allowance, as a share of the group's runs
    (``(fail − allowed) / runs`` over the groups checked); a small positive value for a complete
    record that failed on the saturated share."""
    if not rec or not rec.get('groups'):
        return 0.0
    allowed = int(rec['allowed'])
    v = max((g['fail'] - allowed) / g['runs'] for g in rec['groups'].values())
    if rec.get('failed') == 'saturation':
        v = max(v, 1e-6)
    return float(v)


def failure_counts(records: Sequence[Mapping[str, Any] | None]) -> Counter:
    """Group -> how many of ``records`` failed on it (the first failing group of each)."""
    out: Counter = Counter()
    for r in records:
        if r and r.get('failed') and r['failed'] != 'saturation':
            out[r['failed']] += 1
    return out


def record_summary(rec: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The figures of a record the report uses (JSON), None for none."""
    if not rec:
        return None
    return {
        k: rec.get(k)
        for k in (
            'passed',
            'failed',
            'complete',
            'min_share',
            'saturation',
            'allowed',
            'runs',
            'groups',
            'seconds',
        )
    }
