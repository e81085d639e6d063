"""One heli_tune run: every law's search, then overlays, Monte-Carlo shares and the report."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Mapping

from heli_tune.envelope import Envelope
from heli_tune.report import mc_medians, mc_shares, remark_rows, write_overlay, write_report
from heli_tune.search import Range, trial_gains, tune_law

__all__ = ['tune_all', 'finish', 'mc_unit']


def _print(msg: str) -> None:
    print(msg, flush=True)


def tune_all(
    plan: Mapping[str, tuple[list[Range], dict[str, list[float]]]],
    env: Envelope,
    cfg: Mapping[str, Any],
    engine,
    *,
    out: Path,
    progress: Callable[[str], None] = _print,
) -> dict[str, dict[str, Any]]:
    """:func:`heli_tune.search.tune_law` for each law of ``plan`` (law -> (ranges, start))."""
    return {
        law: tune_law(
            law,
            env,
            cfg,
            rngs,
            start,
            engine,
            out=out,
            storage=str(cfg['search.storage'] or ''),
            progress=progress,
        )
        for law, (rngs, start) in plan.items()
    }


def mc_unit(setup, cfg: Mapping[str, Any], law: str) -> dict[str, Any]:
    """The Monte-Carlo study of one law with ``setup``'s controller values (a work unit)."""
    from heli_robustness.study import run_montecarlo

    return run_montecarlo(setup, {**cfg, 'study.laws': [law]}, keep_runs=False)


def _trial_doc(t) -> dict[str, Any]:
    a = t.user_attrs
    return {
        'number': t.number,
        'objective': t.value,
        'itae': a['itae'],
        'tv': a['tv'],
        'feasible': bool(a['feasible']),
        'constraints': a['constraints'],
        'within': a['within'],
        'within_delayed': a['within_delayed'],
        'saturation': a['saturation'],
        'params': dict(t.params),
    }


def finish(
    results: Mapping[str, dict[str, Any]],
    plan,
    env: Envelope,
    cfg: Mapping[str, Any],
    engine,
    *,
    out: Path,
    plots: bool = True,
) -> list[Path]:
    """Overlays, the Monte-Carlo shares (default against tuned gains) and the report.

    Returns:
        the written paths (overlays, report.md, tune.json, PNGs).
    """
    import optuna

    setup = env.setup
    gains_dir = Path(cfg['gains_dir'])
    written: list[Path] = []
    laws_doc: dict[str, Any] = {}
    from heli_robustness.perturb import draw_plants
    from heli_robustness.study import load_config

    rob = load_config()
    mc_plants, _ = draw_plants(
        setup.plant,
        max(1, int(cfg['montecarlo.runs'])),
        float(cfg['study.spread']),
        int(rob['study.seed']),
        list(cfg['study.perturbed']),
    )
    tuned_values: dict[str, dict[str, Any]] = {}
    for law, res in results.items():
        rngs, start = plan[law]
        best = res['best']
        gains = trial_gains(best, rngs)
        tuned_values[law] = {**setup.controller, **gains, 'law': law}
        trials = [
            t
            for t in res['study'].get_trials(deepcopy=False)
            if t.state == optuna.trial.TrialState.COMPLETE
        ]
        curve, run_best = [], None
        for t in sorted(trials, key=lambda t: t.number):
            if t.user_attrs['feasible'] and (run_best is None or t.value < run_best):
                run_best = t.value
            curve.append(run_best)
        feasible = (
            'meets every constraint'
            if best.user_attrs['feasible']
            else 'NO candidate met every constraint: the least violating one'
        )
        overlay = write_overlay(
            gains_dir / f'{law}.yaml',
            law,
            gains,
            f'heli_tune: tuned gains of {law} ({feasible}).\n'
            f'Objective J = {best.value:.6g} (default {res["start_trial"].value:.6g}), '
            f'trial {best.number} of study {res["study"].study_name}.\n'
            f'Load: heli_smc_controller --ros-args --params-file {gains_dir}/{law}.yaml\n'
            'Regenerate: make tune (report: runs/tune/report.md).',
        )
        written.append(overlay)
        laws_doc[law] = {
            'ranges': [
                {'name': r.name, 'low': list(r.low), 'high': list(r.high), 'log': r.log}
                for r in rngs
            ],
            'gains_default': start,
            'gains': gains,
            'overlay': str(overlay),
            'start': _trial_doc(res['start_trial']),
            'best': _trial_doc(best),
            'curve': curve,
            'trials': [_trial_doc(t) for t in trials],
            'storage': res['storage'],
            'wall_s': res['wall_s'],
            'evaluated': res['evaluated'],
            'eval_s': res['eval_s'],
            'remarks': remark_rows(
                law,
                setup,
                {**setup.controller, **start},
                tuned_values[law],
                env.faults,
                plants=mc_plants,
            ),
        }
    doc: dict[str, Any] = {
        'settings': {**{k: v for k, v in cfg.items()}, 'budget': int(cfg['search.budget'])},
        'laws': laws_doc,
    }
    n_mc = int(cfg['montecarlo.runs'])
    if n_mc > 0:
        mc_cfg = {
            **rob,
            'study.runs': n_mc,
            'study.faults': list(env.faults),
            'study.duration': env.duration,
            **{k: v for k, v in cfg.items() if k.startswith('criterion.')},
        }
        laws = list(results)
        units = [(setup, mc_cfg, law) for law in laws] + [
            (replace(setup, controller=tuned_values[law]), mc_cfg, law) for law in laws
        ]
        _print(
            f'[tune] Monte-Carlo shares: {n_mc} plants × {len(env.faults)} faults × '
            f'{len(laws)} laws, '
            'default and tuned gains'
        )
        parts = engine.map(mc_unit, units)
        doc['montecarlo'] = {
            'runs': n_mc,
            'seed': int(mc_cfg['study.seed']),
            'faults': list(env.faults),
            'default': {law: mc_shares(parts[i], law, env.sensor) for i, law in enumerate(laws)},
            'tuned': {
                law: mc_shares(parts[len(laws) + i], law, env.sensor) for i, law in enumerate(laws)
            },
            'medians': {
                kind: {law: mc_medians(parts[off + i], law) for i, law in enumerate(laws)}
                for kind, off in (('default', 0), ('tuned', len(laws)))
            },
        }
    paths = write_report(
        Path(out), doc, plots=plots and bool(cfg['plots.enable']), dpi=int(cfg['plots.dpi'])
    )
    if cfg.get('tuned_scenario'):
        from heli_tune.scenario import write_tuned_scenario

        written.append(write_tuned_scenario(setup.scenario, gains_dir, cfg['tuned_scenario']))
    return written + list(paths.values())
