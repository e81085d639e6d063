"""Monte-Carlo robustness study and fault-magnitude sweeps on the batched closed loop (pure NumPy).

Inputs come from their owners, never copied: the true plant, rate, substeps and encoders from
``heli_sim_node/config/sim.yaml``; gains, differentiator and reference from
``heli_smc_controller/config/controller.yaml`` (as the controller node loads them); the faults
from the scenario file's ``faults:`` section (``config/scenarios/paper.yaml``); the study's own
settings from ``heli_robustness/config/robustness.yaml``.

Criterion ("within the bound", "tolerates"): a run is **within the bound** when
``|e_i(t)| < bound`` on both axes for every sample of the window ``[window_start, window_end]``
(default 30 s to the end, after the 25 s fault's transient), and it **diverged** when
``|e_i| > divergence`` at any time or the state became non-finite. ``e`` is the error on the
true angle (``r − θ``), except for the sweep of *sensor* faults, which uses the measured error
(``r − y``): no output-feedback law can reject a sensor bias, whose true error is the bias
itself (SPEC 7.4), so on the truth every law "fails" at ``b = bound`` by construction. A law
**tolerates** magnitude ``m`` (``[m, m]``, both axes) on the nominal plant when that run is
within the bound and did not diverge; the reported tolerance is the largest grid magnitude
below which every grid point is tolerated (then refined on a second grid).

Remarks 1–3 of the paper (eqs 43–52) bound the switching gain ξ against the fault's term in the
sliding dynamics; each sweep reports the largest magnitude they allow for the gains in use
(:func:`heli_smc_controller.remarks.predicted_tolerance`) beside the one found.

References
----------
The paper (``shared/paper``): Remarks 1–3 (section 4.4), eqs 17, 18.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from heli_campaign.scenario import load_scenario
from heli_common.params import package_defaults
from heli_model.model import HeliParams
from heli_model.plant import plant_params
from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.perturb import draw_plants
from heli_score import metrics
from heli_sim_node.defaults import sim_defaults
from heli_smc_controller.core import build_core, build_nominal, controller_defaults
from heli_smc_controller.remarks import predicted_tolerance, reference_at_rest, xi_equivalent

__all__ = [
    'Setup',
    'load_config',
    'load_setup',
    'run_montecarlo',
    'run_sweeps',
    'run_parallel',
    'fault_packs',
    'sweep_thresholds',
    'threshold_from_grid',
    'criterion',
    'crit_kw',
    'score_group',
    'tile_params',
    'METRICS',
    'AXES',
]

METRICS = ('ISE', 'IAE', 'ITSE', 'ITAE')
AXES = ('pitch', 'yaw')
NODE_NAME = 'heli_montecarlo'

Progress = Callable[[str], None]


def load_config(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The study settings (flattened): ``robustness.yaml`` defaults, or the file ``path``."""
    if path is None:
        return package_defaults('heli_robustness', 'robustness.yaml', NODE_NAME)
    from heli_common.params import load_params_file

    cfg = package_defaults('heli_robustness', 'robustness.yaml', NODE_NAME)
    cfg.update(load_params_file(path, NODE_NAME))
    return cfg


def find_scenario(name: str) -> Path:
    """A scenario path: as given, else relative to ``$HELI_FTC_ROOT`` (set by ``env.sh``).

    Raises:
        FileNotFoundError: neither exists.
    """
    p = Path(name)
    if p.is_file():
        return p
    root = os.environ.get('HELI_FTC_ROOT')
    if root and not p.is_absolute() and (Path(root) / p).is_file():
        return Path(root) / p
    raise FileNotFoundError(
        f'scenario {name!r} not found (looked in the current folder'
        + (f' and {root}' if root else '; HELI_FTC_ROOT unset')
        + ')'
    )


@dataclass
class Setup:
    """Everything a batch needs, read from the owners' config files.

    Attributes:
        plant: nominal true plant (sim.yaml ``model.*`` and ``damping.*``).
        controller: the controller's flattened parameters (controller.yaml).
        rate_hz, substeps, counts: the sim's sample rate, RK4 substeps and encoder counts.
        faults: fault name -> list of fault mappings (the scenario's ``faults:``).
        scenario: path of the scenario file.
        gains: law -> controller parameters over ``controller`` for that law (a params file
            given with ``--gains``/``--tuned``, :mod:`heli_robustness.gains`); laws not in it
            run controller.yaml's values.
        gains_files: law -> the params files its ``gains`` came from (for the reports).
    """

    plant: HeliParams
    controller: dict[str, Any]
    rate_hz: float
    substeps: int
    counts: tuple[float, float]
    faults: dict[str, list[dict[str, Any]]]
    scenario: str
    gains: dict[str, dict[str, Any]] = field(default_factory=dict)
    gains_files: dict[str, list[str]] = field(default_factory=dict)

    @property
    def v_max(self) -> list[float]:
        return [float(self.plant.v_max_p), float(self.plant.v_max_y)]

    def values(self, law: str) -> dict[str, Any]:
        """The controller's parameters ``law`` runs with: controller.yaml's, then its gains."""
        return {**self.controller, **self.gains.get(law, {})}


def load_setup(scenario: str | os.PathLike) -> Setup:
    """Read the sim, controller and scenario files (see module doc)."""
    sim = sim_defaults()
    path = find_scenario(str(scenario))
    _, cases = load_scenario(path)
    tuned = [
        (c.name, sorted(k for k in c.params.get('heli_smc_controller', {}) if k != 'law'))
        for c in cases
        if any(
            not k.startswith('reference.') and k != 'law'
            for k in c.params.get('heli_smc_controller', {})
        )
    ]
    if tuned:  # the studies read the scenario's faults only: per-case gains would be ignored
        name, keys = tuned[0]
        raise ValueError(
            f'{path}: {len(tuned)} cases set controller gains (e.g. {name}: {", ".join(keys)}), '
            'which the studies on the pure core do not read (they take its faults:); '
            'give the gains with --tuned or --gains FILE...'
        )
    faults: dict[str, list[dict[str, Any]]] = {}
    for c in cases:
        faults.setdefault(c.fault, c.faults)
    faults.setdefault('none', [])
    return Setup(
        plant=plant_params(sim),
        controller=controller_defaults(),
        rate_hz=float(sim['rate_hz']),
        substeps=int(sim['substeps']),
        counts=(float(sim['encoder.counts_pitch']), float(sim['encoder.counts_yaw'])),
        faults=faults,
        scenario=str(path),
    )


# -- criterion and per-run metrics ---------------------------------------------------------------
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


def _summary(a: np.ndarray) -> dict[str, float]:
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


# -- Monte-Carlo ---------------------------------------------------------------------------------
def run_montecarlo(
    setup: Setup,
    cfg: Mapping[str, Any],
    *,
    progress: Progress | None = None,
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
                        k: _summary(m[k][:, j]) for k in METRICS + ('total_variation',)
                    }
                    cell['axes'][ax]['saturated_fraction'] = _summary(sat[:, j])
                    cell['axes'][ax]['max_error_window'] = _summary(c['max_window'][:, j])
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
    """Run :func:`run_montecarlo` or :func:`run_sweeps` as work units on an engine; merged result.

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
            :mod:`heli_robustness.engine`.
    """
    from heli_robustness.engine import open_engine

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


# -- sweeps --------------------------------------------------------------------------------------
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
    setup: Setup, cfg: Mapping[str, Any], *, progress: Progress | None = None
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
