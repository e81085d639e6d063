"""Fault-magnitude sweeps: the largest magnitude of each fault each law tolerates on the
nominal plant, beside the bound the paper's Remarks 1–3 predict for its gains.

A law **tolerates** magnitude ``m`` (``[m, m]``, both axes) when that run is within the bound
and did not diverge (:func:`heli_robustness.scoring.criterion`); the reported tolerance is the
largest grid magnitude below which every grid point is tolerated (then refined on a second
grid). The error judged is the one on the true angle (``r − θ``), except for *sensor* faults,
which use the measured error (``r − y``): no output-feedback law can reject a sensor bias, whose
true error is the bias itself (SPEC 7.4), so on the truth every law "fails" at ``b = bound`` by
construction.

Remarks 1–3 of the paper (eqs 43–52) bound the switching gain ξ against the fault's term in the
sliding dynamics; each sweep reports the largest magnitude they allow for the gains in use
(:func:`heli_smc_controller.remarks.predicted_tolerance`) beside the one found.

References
----------
The paper (``shared/paper``): Remarks 1–3 (section 4.4), eqs 17, 18.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Mapping

import numpy as np

from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.inputs import Setup
from heli_robustness.scoring import crit_kw, criterion
from heli_smc_controller.core import build_core, build_nominal
from heli_smc_controller.remarks import predicted_tolerance, reference_at_rest, xi_equivalent

__all__ = ['run_sweeps', 'sweep_thresholds', 'threshold_from_grid']


def threshold_from_grid(grid: np.ndarray, ok: np.ndarray) -> dict[str, Any]:
    """Largest tolerated magnitude on an increasing grid.

    Returns:
        ``{'tolerated': largest m with ok at every grid point <= m (None if ok[0] is False),
        'first_fail': smallest failing m (None if all pass), 'monotone': no pass after a fail}``.
    """
    grid = np.asarray(grid, dtype=float)
    ok = np.asarray(ok, dtype=bool)
    fails = np.flatnonzero(~ok)
    if fails.size == 0:
        return {'tolerated': float(grid[-1]), 'first_fail': None, 'monotone': True}
    i = int(fails[0])
    return {
        'tolerated': float(grid[i - 1]) if i > 0 else None,
        'first_fail': float(grid[i]),
        'monotone': not bool(np.any(ok[i:])),
    }


def sweep_thresholds(
    evaluate: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]],
    ranges: Mapping[str, float],
    points: int,
    refine: bool = True,
) -> dict[str, Any]:
    """Grid search (then one refinement grid) for the largest tolerated magnitude of each fault.

    Args:
        evaluate: ``{fault: grid (m,)} -> {fault: ok (m,) bool}``; all faults in one call
            (one batch).
        ranges: fault -> largest magnitude swept (grids run from 0).
        points: grid points per round (>= 2).
        refine: second grid strictly between the last tolerated and the first failing magnitude.

    Returns:
        fault -> ``{'tolerated', 'first_fail', 'monotone', 'grid', 'ok'}`` (grid and ok of both
        rounds, sorted), resolution ``(hi/(points−1))/(points+1)`` after refinement.
    """
    if points < 2:
        raise ValueError(f'sweep points must be >= 2, got {points}')
    grids = {f: np.linspace(0.0, float(hi), int(points)) for f, hi in ranges.items()}
    oks = evaluate(grids)
    out = {}
    for f in grids:
        out[f] = {
            **threshold_from_grid(grids[f], oks[f]),
            'grid': grids[f],
            'ok': np.asarray(oks[f]),
        }
    if refine:
        brackets = {
            f: r
            for f, r in out.items()
            if r['first_fail'] is not None and r['tolerated'] is not None
        }
        if brackets:
            g2 = {
                f: np.linspace(r['tolerated'], r['first_fail'], int(points) + 2)[1:-1]
                for f, r in brackets.items()
            }
            ok2 = evaluate(g2)
            for f, r in brackets.items():
                grid = np.concatenate([r['grid'], g2[f]])
                ok = np.concatenate([r['ok'], np.asarray(ok2[f], dtype=bool)])
                order = np.argsort(grid, kind='stable')
                grid, ok = grid[order], ok[order]
                out[f] = {**threshold_from_grid(grid, ok), 'grid': grid, 'ok': ok}
    return out


def run_sweeps(
    setup: Setup, cfg: Mapping[str, Any], *, progress: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Largest tolerated magnitude of each fault for each law on the nominal plant.

    Every law runs the grids of all faults in one batch per round (``sweep.points`` magnitudes
    each, two rounds with ``sweep.refine``).

    Returns:
        ``{'settings', 'laws': {law: {fault: {'tolerated', 'first_fail', 'monotone', 'grid', 'ok',
        'max_error' (per grid point, (m, 2)), 'criterion_error', 'predicted'}}}, 'wall_s'}``.
    """
    progress = progress or (lambda _m: None)
    laws = list(cfg['study.laws'])
    faults = [f for f in cfg['study.faults'] if setup.faults.get(f)]
    ranges = {f: float(cfg[f'sweep.max.{f}']) for f in faults if f'sweep.max.{f}' in cfg}
    missing = [f for f in faults if f not in ranges]
    if missing:
        raise ValueError(
            f'no sweep.max for faults {missing} (add sweep.max.<fault> to the config)'
        )
    for f in faults:
        if len(setup.faults[f]) != 1:
            raise ValueError(
                f'fault {f!r} is a list of {len(setup.faults[f])} faults; a sweep needs one'
            )
    crit = crit_kw(cfg)
    duration = float(cfg['study.duration'])
    points = int(cfg['sweep.points'])
    ref = reference_at_rest(setup.controller)
    nominal = build_nominal(setup.controller)
    out: dict[str, Any] = {}
    t_all = time.perf_counter()
    for li, law in enumerate(laws):
        core = build_core(setup.values(law), law=law)
        errors: dict[str, list] = {f: [] for f in faults}

        def evaluate(grids: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
            groups, start = [], 0
            for f, g in grids.items():
                m = np.repeat(np.asarray(g, dtype=float)[:, None], 2, axis=1)
                groups.append(
                    FaultGroup(
                        f,
                        slice(start, start + len(g)),
                        make_fault_set(
                            setup.faults[f],
                            len(g),
                            setup.v_max,
                            nominal_damping=[setup.plant.b_p, setup.plant.b_y],
                            magnitudes=m,
                        ),
                    )
                )
                start += len(g)
            t0 = time.perf_counter()
            res = simulate_batch(
                setup.plant,
                core,
                t_end=duration,
                rate_hz=setup.rate_hz,
                substeps=setup.substeps,
                counts_per_rev=setup.counts,
                groups=groups,
                size=start,
                delay=int(cfg.get('study.delay', 0)),
            )
            oks = {}
            for g in groups:
                sensor = setup.faults[g.name][0]['target'] == 'sensor'
                series = res.y if sensor else res.theta
                e = res.r[:, None, :] - series[:, g.rows]
                c = criterion(res.t, e, **crit)
                oks[g.name] = c['within'] & ~res.diverged[g.rows]
                errors[g.name].append((np.asarray(grids[g.name]), c['max_window'], c['diverged']))
            progress(
                f'[sweep {li + 1}/{len(laws)}] {law}: {start} magnitudes in '
                f'{time.perf_counter() - t0:.1f} s'
            )
            return oks

        found = sweep_thresholds(evaluate, ranges, points, bool(cfg['sweep.refine']))
        out[law] = {}
        for f, r in found.items():
            grid = np.concatenate([g for g, _, _ in errors[f]])
            mx = np.concatenate([m for _, m, _ in errors[f]])
            dv = np.concatenate([d for _, _, d in errors[f]])
            order = np.argsort(grid, kind='stable')
            out[law][f] = {
                'tolerated': r['tolerated'],
                'first_fail': r['first_fail'],
                'monotone': r['monotone'],
                'grid': grid[order].tolist(),
                'ok': np.asarray(r['ok'], dtype=bool).tolist(),
                'max_error': mx[order].tolist(),
                'diverged': dv[order].tolist(),
                'criterion_error': 'measured'
                if setup.faults[f][0]['target'] == 'sensor'
                else 'truth',
                'range': ranges[f],
                'predicted': predicted_tolerance(
                    xi_equivalent(law, setup.values(law)),
                    setup.faults[f],
                    nominal,
                    ref,
                    setup.v_max,
                ),
            }
    return {
        'settings': {
            **crit,
            'points': points,
            'refine': bool(cfg['sweep.refine']),
            'duration': duration,
            'ranges': ranges,
            'laws': laws,
            'faults': faults,
        },
        'laws': out,
        'wall_s': time.perf_counter() - t_all,
    }
