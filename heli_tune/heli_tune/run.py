"""One heli_tune run: every law's search and validation, then overlays, the Monte-Carlo shares,
the verdicts on the paper's claims with their sensitivity, and the report."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from heli_tune.envelope import Envelope, build_envelope
from heli_tune.report import claim_verdicts, mc_digest, remark_rows, write_overlay, write_report
from heli_tune.search import Range, select, trial_gains, tune_law

__all__ = ['tune_all', 'finish', 'mc_unit', 'validation_envelope', 'CLAIM_LAWS']

#: The laws the paper's claims are about (the sensitivity study re-tunes these).
CLAIM_LAWS = ('reaching_law', 'paper_super_twisting', 'super_twisting')


def _print(msg: str) -> None:
    print(msg, flush=True)


def validation_envelope(env: Envelope, cfg: Mapping[str, Any]) -> Envelope | None:
    """The validation set: ``validation.runs`` plants of ``validation.seed`` under the
    envelope's faults (None for ``validation.runs: 0``)."""
    n = int(cfg['validation.runs'])
    if n <= 0:
        return None
    return build_envelope(
        env.setup, cfg, runs=n, seed=int(cfg['validation.seed']), rule=str(cfg['validation.rule'])
    )


def tune_all(
    plan: Mapping[str, tuple[list[Range], dict[str, list[float]]]],
    env: Envelope,
    cfg: Mapping[str, Any],
    engine,
    *,
    out: Path,
    venv: Envelope | None = None,
    progress: Callable[[str], None] = _print,
) -> dict[str, dict[str, Any]]:
    """:func:`heli_tune.search.tune_law` then :func:`heli_tune.search.select` for each law of
    ``plan`` (law -> (ranges, start)); ``'best'`` of each result is the selected trial and
    ``'selection'`` what :func:`~heli_tune.search.select` returned."""
    results = {}
    for law, (rngs, start) in plan.items():
        res = tune_law(
            law,
            env,
            cfg,
            rngs,
            start,
            engine,
            out=out,
            storage=str(cfg['search.storage'] or ''),
            venv=venv,
            progress=progress,
        )
        sel = select(res['study'], law, venv, cfg, rngs, engine, progress=progress)
        res['best'] = sel['best']
        res['selection'] = sel
        results[law] = res
    return results


def mc_unit(setup, cfg: Mapping[str, Any], law: str) -> dict[str, Any]:
    """The Monte-Carlo study of one law with ``setup``'s controller values (a work unit): its
    per-run figures (:func:`heli_tune.report.mc_digest`)."""
    from heli_robustness.montecarlo import run_montecarlo

    res = run_montecarlo(setup, {**cfg, 'study.laws': [law]}, keep_runs=True)
    sensor = {f: any(x['target'] == 'sensor' for x in setup.faults[f]) for f in res['runs'][law]}
    return mc_digest(res, law, sensor)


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
        'groups': a.get('groups', {}),
        'screening': a.get('validation'),
        'params': dict(t.params),
    }


def _cells(digest: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """The JSON part of a :func:`mc_digest` (no per-run arrays)."""
    keep = ('k', 'n', 'share', 'median_itae', 'median_tv')
    return {f: {k: c[k] for k in keep} for f, c in digest.items()}


def _mc_cfg(cfg: Mapping[str, Any], env: Envelope, runs: int, delay: int = 0) -> dict[str, Any]:
    from heli_robustness.inputs import load_config

    return {
        **load_config(),
        'study.runs': int(runs),
        'study.faults': list(env.faults),
        'study.duration': env.duration,
        'study.delay': int(delay),
        **{k: v for k, v in cfg.items() if k.startswith('criterion.')},
    }


class _MonteCarlo:
    """The Monte-Carlo runs of a tuning run, each (law, gains, delay) once (a variant of the
    sensitivity study that lands on the same gains reuses them)."""

    def __init__(self, setup, env: Envelope, cfg: Mapping[str, Any], engine, runs: int):
        self.setup, self.env, self.cfg, self.engine, self.runs = setup, env, cfg, engine, runs
        self.done: dict[str, dict[str, Any]] = {}

    @staticmethod
    def key(law: str, values: Mapping[str, Any], delay: int) -> str:
        return json.dumps([law, dict(sorted(values.items())), int(delay)], default=str)

    def get(self, asks: list[tuple[str, Mapping[str, Any], int]]) -> list[dict[str, Any]]:
        """Digests of ``(law, controller values, delay)`` asks, running the missing ones."""
        todo = {}
        for law, values, delay in asks:
            k = self.key(law, values, delay)
            if k not in self.done and k not in todo:
                todo[k] = (
                    replace(self.setup, controller=dict(values)),
                    _mc_cfg(self.cfg, self.env, self.runs, delay),
                    law,
                )
        if todo:
            parts = self.engine.map(mc_unit, list(todo.values()))
            self.done.update(dict(zip(todo, parts)))
        return [self.done[self.key(law, v, d)] for law, v, d in asks]


def _env_share(t, env: Envelope) -> dict[str, Any]:
    """The lowest envelope share of a trial over its (fault, delay) groups: k of n, group."""
    groups = t.user_attrs.get('groups') or {}
    if not groups:
        return {}
    key = min(groups, key=lambda k: (groups[k]['within'], k))
    g = groups[key]
    return {'group': key, 'k': int(g['runs'] - g['fail']), 'n': int(g['runs'])}


def _val_share(rec: Mapping[str, Any] | None) -> dict[str, Any]:
    if not rec or not rec.get('groups'):
        return {}
    groups = rec['groups']
    key = min(groups, key=lambda k: (groups[k]['within'], k))
    g = groups[key]
    return {
        'group': key,
        'k': int(g['runs'] - g['fail']),
        'n': int(g['runs']),
        'complete': bool(rec.get('complete')),
        'passed': rec.get('passed'),
        'failed': rec.get('failed'),
        'saturation': rec.get('saturation'),
    }


def _why(law, setup, values, rec, venv: Envelope) -> str:
    """Why a law met no candidate on the validation set: the failing group and, where a Remark
    bounds it, the switching gain its worst plant needs against the law's."""
    if not rec or not rec.get('failed'):
        return ''
    if rec['failed'] == 'saturation':
        return (
            f'saturated share {100 * rec["saturation"]:.1f} % over the limit '
            f'{100 * venv.max_saturation:g} %: the gains it would take ask the amplifier for '
            'more than its voltage limit too often'
        )
    fault, delay = rec['failed'].rsplit('@', 1)
    g = rec['groups'][rec['failed']]
    text = (
        f'{fault} with the command {delay} samples late keeps only '
        f'{fmt_pct(g["within"])} of {g["runs"]} plants within the bound'
    )
    rows = remark_rows(law, setup, values, values, [fault], plants=venv.plants)
    if rows and rows[0]['tuned'] is not None:
        r = rows[0]
        text += (
            f'; {r["remark"]}: its worst validation plant needs '
            f'[{r["required_worst"][0]:.3g}, {r["required_worst"][1]:.3g}] rad/s², the law '
            f'has [{r["tuned"][0]:.3g}, {r["tuned"][1]:.3g}], and more switching gain costs '
            'saturation and chattering (the objective)'
        )
    return text


def fmt_pct(v: float) -> str:
    return f'{100 * v:.2f} %'


def _alt_results(plan, env, venv, cfg, engine, out, laws, progress):
    """The sensitivity studies: each other envelope size, the claim laws tuned and selected."""
    out_alt = {}
    for n2 in [int(v) for v in cfg['sensitivity.envelope_runs']]:
        if n2 == env.runs:
            continue
        cfg2 = {**cfg, 'envelope.runs': n2}
        env2 = build_envelope(env.setup, cfg2)
        res = {}
        for law in laws:
            rngs, start = plan[law]
            r = tune_law(
                law,
                env2,
                cfg2,
                rngs,
                start,
                engine,
                out=out / 'sensitivity' / f'envelope{n2}',
                storage=str(cfg['search.storage'] or ''),
                venv=venv,
                progress=lambda m, n2=n2: progress(f'[envelope {n2}] {m}'),
            )
            res[law] = r
        out_alt[n2] = res
    return out_alt


def _sensitivity(results, plan, env, venv, cfg, engine, out, mc, progress):
    """The verdicts recomputed for other budgets, envelope sizes and the delayed command."""
    laws = [law for law in cfg['sensitivity.laws'] if law in results]
    if 'reaching_law' not in laws or len(laws) < 2:
        return None
    budget = int(cfg['search.budget'])
    budgets = sorted({budget, *(int(b) for b in cfg['sensitivity.budgets'] if int(b) < budget)})
    alt = _alt_results(plan, env, venv, cfg, engine, out, laws, progress)
    studies = {env.runs: {law: results[law]['study'] for law in laws}}
    studies.update({n2: {law: r['study'] for law, r in res.items()} for n2, res in alt.items()})
    variants = []
    for n_env, by_law in studies.items():
        for b in budgets:
            gains, passed = {}, {}
            for law in laws:
                rngs = plan[law][0]
                if n_env == env.runs and b == budget:
                    sel = results[law]['selection']
                else:
                    sel = select(
                        by_law[law],
                        law,
                        venv,
                        cfg,
                        rngs,
                        engine,
                        budget=b,
                        progress=lambda m, n=n_env, b=b: progress(f'[envelope {n}, {b}] {m}'),
                    )
                gains[law] = trial_gains(sel['best'], rngs)
                passed[law] = sel['passed']
            variants.append(
                {
                    'name': f'budget {b}, envelope {n_env}',
                    'budget': b,
                    'envelope': n_env,
                    'delay': 0,
                    'main': n_env == env.runs and b == budget,
                    'gains': gains,
                    'validated': passed,
                }
            )
    if cfg['sensitivity.delay']:
        variants.append(
            {
                'name': f'main gains, command {env.delay} samples late',
                'budget': budget,
                'envelope': env.runs,
                'delay': env.delay,
                'main': False,
                'gains': {law: results[law]['gains'] for law in laws},
                'validated': {law: results[law]['selection']['passed'] for law in laws},
            }
        )
    asks = [
        (law, {**env.setup.controller, **v['gains'][law], 'law': law}, v['delay'])
        for v in variants
        for law in laws
    ]
    progress(f'[tune] sensitivity: {len(variants)} variants, Monte-Carlo of their gains')
    digs = mc.get(asks)
    it = iter(digs)
    for v in variants:
        tuned = {law: next(it) for law in laws}
        v['verdicts'] = claim_verdicts(
            tuned,
            list(env.faults),
            env.min_within,
            resamples=int(cfg['montecarlo.bootstrap']),
            seed=int(cfg['montecarlo.bootstrap_seed']),
        )
        v['worst'] = {
            law: min(
                ({'fault': f, 'k': c['k'], 'n': c['n']} for f, c in tuned[law].items()),
                key=lambda c: (c['k'] / c['n'], c['fault']),
            )
            for law in laws
        }
    claims = [c['claim'] for c in variants[0]['verdicts']]
    fragile = {
        claim: len({v['verdicts'][i]['verdict'] for v in variants}) > 1
        for i, claim in enumerate(claims)
    }
    return {'laws': laws, 'variants': variants, 'fragile': fragile}


def finish(
    results: Mapping[str, dict[str, Any]],
    plan,
    env: Envelope,
    cfg: Mapping[str, Any],
    engine,
    *,
    out: Path,
    plots: bool = True,
    venv: Envelope | None = None,
    progress: Callable[[str], None] = _print,
) -> list[Path]:
    """Overlays, the Monte-Carlo shares (default against tuned gains), the verdicts and their
    sensitivity, and the report.

    Returns:
        the written paths (overlays, report.md, tune.json, montecarlo.npz, PNGs).
    """
    import optuna

    setup = env.setup
    gains_dir = Path(cfg['gains_dir'])
    written: list[Path] = []
    laws_doc: dict[str, Any] = {}
    from heli_robustness.inputs import load_config
    from heli_robustness.perturb import draw_plants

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
        sel = res.get('selection') or {'passed': None, 'validation': None, 'validated': []}
        gains = trial_gains(best, rngs)
        res['gains'] = gains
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
        if not best.user_attrs['feasible']:
            feasible = 'NO candidate met the envelope constraints: the least violating one'
        elif sel['passed']:
            feasible = 'meets every constraint on the envelope and on the validation set'
        elif sel['passed'] is None:
            feasible = 'meets every constraint on the envelope; not validated'
        else:
            feasible = (
                'meets the envelope constraints; NO candidate passed validation: '
                'the one with the highest validation share'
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
        rec = sel.get('validation')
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
            'screened': res.get('screened', 0),
            'screen_s': res.get('screen_s', 0.0),
            'validation': {
                'passed': sel.get('passed'),
                'validated': sel.get('validated', []),
                'seconds': sel.get('seconds', 0.0),
                'record': rec,
                'lowest': _val_share(rec),
                'why': ''
                if sel.get('passed') or venv is None
                else _why(law, setup, tuned_values[law], rec, venv),
            },
            'envelope_lowest': _env_share(best, env),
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
        mc = _MonteCarlo(setup, env, cfg, engine, n_mc)
        laws = list(results)
        claim = [law for law in CLAIM_LAWS if law in results]
        delayed = claim if cfg['sensitivity.delay'] else []
        progress(
            f'[tune] Monte-Carlo shares: {n_mc} plants × {len(env.faults)} faults × '
            f'{len(laws)} laws, default and tuned gains'
            + (f', and {len(delayed)} laws tuned, {env.delay} samples late' if delayed else '')
        )
        asks = (
            [(law, {**setup.controller, 'law': law}, 0) for law in laws]
            + [(law, tuned_values[law], 0) for law in laws]
            + [(law, tuned_values[law], env.delay) for law in delayed]
        )
        digs = mc.get(asks)
        default = dict(zip(laws, digs[: len(laws)]))
        tuned = dict(zip(laws, digs[len(laws) : 2 * len(laws)]))
        tuned_d = dict(zip(delayed, digs[2 * len(laws) :]))
        doc['montecarlo'] = {
            'runs': n_mc,
            'seed': int(rob['study.seed']),
            'faults': list(env.faults),
            'delay': env.delay,
            'default': {law: _cells(d) for law, d in default.items()},
            'tuned': {law: _cells(d) for law, d in tuned.items()},
            'tuned_delayed': {law: _cells(d) for law, d in tuned_d.items()},
        }
        boot = {
            'resamples': int(cfg['montecarlo.bootstrap']),
            'seed': int(cfg['montecarlo.bootstrap_seed']),
        }
        doc['verdicts'] = claim_verdicts(
            {law: tuned[law] for law in claim}, list(env.faults), env.min_within, **boot
        )
        if cfg['sensitivity.enable']:
            doc['sensitivity'] = _sensitivity(
                results, plan, env, venv, cfg, engine, Path(out), mc, progress
            )
        out.mkdir(parents=True, exist_ok=True)
        arrays = {
            f'{kind}/{law}/{f}/{m}': np.asarray(c[m])
            for kind, by in (('default', default), ('tuned', tuned), ('tuned_delayed', tuned_d))
            for law, d in by.items()
            for f, c in d.items()
            for m in ('itae', 'tv')
        }
        from heli_common.system import atomic

        npz = Path(out) / 'montecarlo.npz'
        with atomic.replacing(npz) as tmp, open(tmp, 'wb') as fh:
            np.savez_compressed(fh, **arrays)
        written.append(npz)
    if venv is not None:
        doc['validation'] = {
            'runs': venv.runs,
            'seed': int(cfg['validation.seed']),
            'rule': venv.rule,
            'allowed': venv.allowed,
        }
    paths = write_report(
        Path(out), doc, plots=plots and bool(cfg['plots.enable']), dpi=int(cfg['plots.dpi'])
    )
    if cfg.get('tuned_scenario'):
        from heli_tune.scenario import write_tuned_scenario

        written.append(write_tuned_scenario(setup.scenario, gains_dir, cfg['tuned_scenario']))
    return written + list(paths.values())
