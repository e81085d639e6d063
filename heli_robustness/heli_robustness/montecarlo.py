"""The Monte-Carlo study: N perturbed plants × each law × each fault, on the batched closed loop.

Every fault's rows hold the same N plants (common random numbers: differences between laws and
faults are not draw noise); the faults of one law are packed into batches
(:func:`fault_packs`); each run is judged and scored by :mod:`heli_robustness.scoring`.
:func:`heli_robustness.parallel.run_parallel` runs the batches as work units on an engine.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Mapping

import numpy as np

from heli_model.model import HeliParams
from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.inputs import Setup
from heli_robustness.perturb import draw_plants
from heli_robustness.scoring import AXES, METRICS, crit_kw, score_group, summarize
from heli_smc_controller.core import build_core

__all__ = ['fault_packs', 'run_montecarlo', 'tile_params']


def fault_packs(cfg: Mapping[str, Any]) -> list[list[str]]:
    """The faults of ``study.faults`` in batches of at most ``study.max_batch_runs`` runs
    (``study.runs`` per fault; at least one fault per batch), in their order."""
    faults = list(cfg['study.faults'])
    per_batch = max(1, int(cfg['study.max_batch_runs']) // int(cfg['study.runs']))
    return [faults[i : i + per_batch] for i in range(0, len(faults), per_batch)]


def tile_params(p: HeliParams, reps: int) -> HeliParams:
    return HeliParams(
        **{k: (np.tile(v, reps) if np.ndim(v) else v) for k, v in p.as_dict().items()}
    )


def run_montecarlo(
    setup: Setup,
    cfg: Mapping[str, Any],
    *,
    progress: Callable[[str], None] | None = None,
    keep_runs: bool = True,
) -> dict[str, Any]:
    """N perturbed plants × each law × each fault (``study.*`` and ``criterion.*`` of ``cfg``).

    The faults of one law are packed into batches of at most ``study.max_batch_runs`` runs; every
    fault's rows hold the same N plants (common random numbers: differences between laws and
    faults are not draw noise). Each law runs :meth:`Setup.values` (its ``--gains``, else
    controller.yaml's); ``study.delay`` (default 0) applies every command that many samples
    late (:func:`heli_robustness.batch.simulate_batch`).

    Returns:
        ``{'settings', 'cells': {law: {fault: summary}}, 'runs': {law: {fault: per-run arrays}}
        (if keep_runs), 'timing'}``.
    """
    progress = progress or (lambda _m: None)
    n = int(cfg['study.runs'])
    laws = list(cfg['study.laws'])
    faults = list(cfg['study.faults'])
    unknown = [f for f in faults if f not in setup.faults]
    if unknown:
        raise ValueError(
            f'faults {unknown} are not defined in {setup.scenario} '
            f'(defined: {", ".join(sorted(setup.faults))})'
        )
    plants, factors = draw_plants(
        setup.plant,
        n,
        float(cfg['study.spread']),
        int(cfg['study.seed']),
        list(cfg['study.perturbed']),
    )
    packs = fault_packs(cfg)
    duration = float(cfg['study.duration'])
    crit = crit_kw(cfg)
    cells: dict[str, dict[str, Any]] = {}
    runs: dict[str, dict[str, Any]] = {}
    timing = []
    b_nom = np.stack([np.broadcast_to(plants.b_p, (n,)), np.broadcast_to(plants.b_y, (n,))], -1)
    total = len(laws) * len(packs)
    done = 0
    t_all = time.perf_counter()
    delay = int(cfg.get('study.delay', 0))
    for law in laws:
        core = build_core(setup.values(law), law=law)
        cells[law], runs[law] = {}, {}
        for pack in packs:
            groups = [
                FaultGroup(
                    f,
                    slice(i * n, (i + 1) * n),
                    make_fault_set(setup.faults[f], n, setup.v_max, nominal_damping=b_nom),
                )
                for i, f in enumerate(pack)
            ]
            t0 = time.perf_counter()
            res = simulate_batch(
                tile_params(plants, len(pack)),
                core,
                t_end=duration,
                rate_hz=setup.rate_hz,
                substeps=setup.substeps,
                counts_per_rev=setup.counts,
                groups=groups,
                size=n * len(pack),
                delay=delay,
            )
            t_sim = time.perf_counter() - t0
            for g in groups:
                c, cm, m = score_group(res, g.rows, crit)
                diverged = c['diverged'] | res.diverged[g.rows]
                sat = res.saturated[g.rows] / res.t.size
                cell = {
                    'runs': n,
                    'within_truth': float(np.mean(c['within'] & ~diverged)),
                    'within_measured': float(np.mean(cm['within'] & ~diverged)),
                    'diverged': float(np.mean(diverged)),
                    'saturated_runs': float(np.mean(np.any(sat > 0, axis=-1))),
                    'axes': {},
                }
                for j, ax in enumerate(AXES):
                    cell['axes'][ax] = {
                        k: summarize(m[k][:, j]) for k in METRICS + ('total_variation',)
                    }
                    cell['axes'][ax]['saturated_fraction'] = summarize(sat[:, j])
                    cell['axes'][ax]['max_error_window'] = summarize(c['max_window'][:, j])
                cells[law][g.name] = cell
                if keep_runs:
                    runs[law][g.name] = {
                        **{k: m[k] for k in METRICS + ('total_variation',)},
                        'saturated_fraction': sat,
                        'within_truth': c['within'] & ~diverged,
                        'within_measured': cm['within'] & ~diverged,
                        'diverged': diverged,
                        'max_error_window': c['max_window'],
                    }
            timing.append(
                {
                    'law': law,
                    'faults': pack,
                    'runs': n * len(pack),
                    'samples': int(res.t.size),
                    'simulate_s': t_sim,
                    'total_s': time.perf_counter() - t0,
                }
            )
            done += 1
            del res
            progress(
                f'[montecarlo {done}/{total}] {law} × {", ".join(pack)}: {n * len(pack)} runs '
                f'in {timing[-1]["total_s"]:.1f} s (closed loop {t_sim:.1f} s); '
                f'{time.perf_counter() - t_all:.0f} s so far'
            )
    return {
        'settings': {
            'runs': n,
            'spread': float(cfg['study.spread']),
            'seed': int(cfg['study.seed']),
            'duration': duration,
            'perturbed': list(cfg['study.perturbed']),
            'laws': laws,
            'faults': faults,
            'delay': delay,
            **crit,
        },
        'cells': cells,
        'runs': runs if keep_runs else {},
        'factors': factors,
        'timing': timing,
        'wall_s': time.perf_counter() - t_all,
    }
