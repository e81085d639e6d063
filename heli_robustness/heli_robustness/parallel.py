"""A study's work units on an engine: one Monte-Carlo batch or one law's sweeps each.

Every unit is independent of the others (same plant draw, same seed, and the runs of a batch do
not interact), so the merged result equals the single-process one whatever the engine and the
number of workers are.
"""

from __future__ import annotations

import time
from typing import Any, Mapping

from heli_robustness.inputs import Setup
from heli_robustness.montecarlo import fault_packs, run_montecarlo

__all__ = ['run_parallel']


def _print(msg: str) -> None:
    print(msg, flush=True)


def _unit(
    fn, setup: Setup, cfg: Mapping[str, Any], law: str, faults: list[str] | None, label: str
) -> tuple[dict[str, Any], list[str]]:
    """One work unit of :func:`run_parallel` (runs wherever the engine puts it): the result and
    its progress lines, each prefixed by ``label`` (printed by the caller's process, so a remote
    worker's progress shows where the study was started)."""
    sub = {**cfg, 'study.laws': [law]}
    if faults is not None:
        sub['study.faults'] = faults
    lines: list[str] = []
    return fn(setup, sub, progress=lambda m: lines.append(f'[{label}] {m}')), lines


def run_parallel(
    fn,
    setup: Setup,
    cfg: Mapping[str, Any],
    jobs: int,
    *,
    scheduler: str | None = None,
    engine: str = 'dask',
) -> dict[str, Any]:
    """Run :func:`~heli_robustness.montecarlo.run_montecarlo` or
    :func:`~heli_robustness.sweeps.run_sweeps` as work units on an engine; merged result.

    Work units: for the Monte-Carlo one batch (a law and one pack of its faults,
    :func:`fault_packs`), for the sweeps one law; they are submitted largest first, so
    two workers stay busy to the end (one law per worker left the last of five laws alone on
    one core). Every unit is independent of the others (same plant draw, same seed, and the
    runs of a batch do not interact), so the merged result equals the single-process one
    whatever the engine and ``jobs`` are.

    Args:
        jobs: worker processes of the local cluster (or pool); 1 without ``scheduler``: this
            process.
        scheduler: an existing Dask scheduler's address (``tcp://HOST:8786``) instead of a
            local cluster.
        engine: ``'dask'`` (``dask.distributed``, default) or ``'pool'`` (forked process pool),
            :mod:`heli_campaign.engine`.
    """
    from heli_campaign.engine import open_engine

    laws = list(cfg['study.laws'])
    t0 = time.perf_counter()
    if fn is run_montecarlo:
        units = [(law, pack) for law in laws for pack in fault_packs(cfg)]
        kind = 'batch'
    else:
        units = [(law, None) for law in laws]
        kind = 'law'
    if (jobs <= 1 and not scheduler) or len(units) == 1:
        return fn(setup, cfg, progress=_print)
    n = len(units)
    order = sorted(range(n), key=lambda i: -len(units[i][1] or ()))  # stable: biggest first

    def done(_i: int, result) -> None:
        for line in result[1]:
            _print(line)

    with open_engine(min(jobs, n), scheduler=scheduler, engine=engine) as eng:
        parts = [
            p
            for p, _ in eng.map(
                _unit,
                [
                    (fn, setup, cfg, law, pack, f'{kind} {i + 1}/{n}')
                    for i, (law, pack) in enumerate(units)
                ],
                order=order,
                done=done,
            )
        ]
    merged = dict(parts[0])
    merged['settings'] = {**parts[0]['settings'], 'laws': laws}
    if fn is run_montecarlo:
        merged['settings']['faults'] = list(cfg['study.faults'])
    for key in ('cells', 'runs', 'laws'):
        if key in merged:
            out: dict[str, Any] = {}
            for part in parts:  # units are law-major, packs in fault order
                for law, by_fault in part[key].items():
                    out.setdefault(law, {}).update(by_fault)
            merged[key] = out
    if 'timing' in merged:
        merged['timing'] = [t for part in parts for t in part['timing']]
    merged['wall_s'] = time.perf_counter() - t0
    return merged
