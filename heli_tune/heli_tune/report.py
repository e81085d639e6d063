"""heli_tune's outputs: params-file overlays, the Markdown report, JSON,
convergence and Pareto PNGs.

The overlays (``config/gains/<law>.yaml``) are ROS 2 params files for ``heli_smc_controller``:
``heli_smc_controller --ros-args --params-file config/gains/<law>.yaml`` runs the law with its
tuned gains (every other parameter keeps its controller.yaml default).

References
----------
The paper (``shared/paper``): Remarks 1–3 (section 4.4, eqs 43–52); docs/gains.md for the
corrected actuator bound ``ξ > l/(1 − l)·|q/J|``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from heli_campaign.equal_effort import SUPER_TWISTING
from heli_common.system import atomic
from heli_robustness.inputs import Setup
from heli_robustness.stats import (
    FAILS,
    MEETS,
    UNDECIDED,
    compare_verdict,
    fmt_share,
    paired_bootstrap,
    share_verdict,
)
from heli_smc_controller.core import build_nominal
from heli_smc_controller.remarks import (
    conditions,
    fault_coefficients,
    reference_at_rest,
    xi_equivalent,
)

__all__ = [
    'write_overlay',
    'overlay_values',
    'remark_rows',
    'pareto_front',
    'write_report',
    'mc_digest',
    'claim_verdicts',
]


def overlay_values(law: str, gains: Mapping[str, Sequence[float]]) -> dict[str, Any]:
    """The nested ``ros__parameters`` of an overlay: ``law`` and the gains
    (dotted names nested)."""
    tree: dict[str, Any] = {'law': law}
    for name, vals in gains.items():
        node = tree
        *parents, leaf = name.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = [float(v) for v in vals]
    return tree


def write_overlay(
    path: Path, law: str, gains: Mapping[str, Sequence[float]], comment: str
) -> Path:
    """Write the overlay of ``law`` to ``path`` (a ROS 2 params file for heli_smc_controller)."""
    body = yaml.safe_dump(
        {'heli_smc_controller': {'ros__parameters': overlay_values(law, gains)}},
        default_flow_style=None,
        sort_keys=False,
    )
    head = ''.join(f'# {line}\n' for line in comment.splitlines())
    return atomic.write_text(path, head + body)


def remark_rows(
    law: str,
    setup: Setup,
    default: Mapping[str, Any],
    tuned: Mapping[str, Any],
    faults: Sequence[str],
    plants=None,
) -> list[dict[str, Any]]:
    """The Remarks 1–3 bounds at the paper's fault magnitudes beside the law's ξ (default, tuned).

    Each condition of :func:`heli_smc_controller.remarks.conditions` (at rest on the reference,
    on the nominal model): required ``ξ_i = m_i · a_i``, and for the multiplicative actuator
    fault also the corrected ``m/(1 − m) · a_i`` (docs/gains.md §4). ``ξ`` of the law:
    :func:`heli_smc_controller.remarks.xi_equivalent` (z_max for super_twisting, 1.1 ξ for
    paper_super_twisting, None for pid). With ``plants`` (HeliParams, fields scalars or shape
    (n,)), ``required_worst`` is the largest ``m · a_i`` over those plants (each plant's own K, J,
    q in place of the nominal model's): a law must dominate the term of the plant it actually
    drives.
    """
    ref = reference_at_rest(setup.controller)
    nominal = build_nominal(setup.controller)
    xi_d = xi_equivalent(law, default)
    xi_t = xi_equivalent(law, tuned)
    rows = []
    for f in faults:
        for spec in setup.faults.get(f, []):
            needs = conditions(spec, nominal, ref, setup.v_max)
            if not needs:
                continue
            m = np.asarray(spec['magnitude'], dtype=float)
            worst = _worst(spec, setup, ref, plants, m) if plants is not None else None
            for j, cond in enumerate(needs):
                req = cond.required
                w = None
                if worst is not None:  # the Remark's own term, else rescaled by the condition
                    w = (
                        worst if j == 0 else cond.factor * worst / np.where(m > 0, m, 1.0)
                    ).tolist()
                rows.append(
                    {
                        'fault': f,
                        'remark': cond.text,
                        'required': req.tolist(),
                        'required_worst': w,
                        'default': None if xi_d is None else xi_d.tolist(),
                        'tuned': None if xi_t is None else xi_t.tolist(),
                        'default_met': None if xi_d is None else bool(np.all(xi_d > req)),
                        'tuned_met': None if xi_t is None else bool(np.all(xi_t > req)),
                    }
                )
    return rows


def _worst(spec, setup: Setup, ref: np.ndarray, plants, m: np.ndarray) -> np.ndarray:
    """max over ``plants`` of ``m · a_i`` (:func:`heli_smc_controller.remarks.
    fault_coefficients` with each plant as the model), shape (2,)."""
    fields = {
        k: np.atleast_1d(np.asarray(v, dtype=float))
        for k, v in plants.as_dict().items()
        if f'model.{k}' in setup.controller
    }
    n = max(v.size for v in fields.values())
    worst = np.zeros(2)
    for i in range(n):
        values = {
            **setup.controller,
            **{f'model.{k}': float(v[i if v.size > 1 else 0]) for k, v in fields.items()},
        }
        a, _ = fault_coefficients(spec, build_nominal(values), ref, setup.v_max)
        worst = np.maximum(worst, m * a)
    return worst


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``points`` (n, 2), both columns minimised, by the
    first column."""
    pts = np.asarray(points, dtype=float)
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    keep, best = [], np.inf
    for i in order:
        if pts[i, 1] < best:
            keep.append(i)
            best = pts[i, 1]
    return np.asarray(keep, dtype=int)


def mc_digest(
    result: Mapping[str, Any], law: str, sensor: Mapping[str, bool]
) -> dict[str, dict[str, Any]]:
    """Fault -> what the verdicts need of a Monte-Carlo study (``run_montecarlo`` with
    ``keep_runs``): ``k`` runs within the bound of ``n`` (measured error for sensor faults),
    ``share``, and per run (the same plants for every law) ``itae`` θ + ψ (rad·s²) and ``tv``
    V_p + V_y (V), with their medians."""
    runs = result['runs'][law]
    out = {}
    for f, r in runs.items():
        ok = np.asarray(r['within_measured' if sensor[f] else 'within_truth'], dtype=bool)
        itae = np.asarray(r['ITAE'], dtype=float).sum(axis=1)
        tv = np.asarray(r['total_variation'], dtype=float).sum(axis=1)
        out[f] = {
            'k': int(ok.sum()),
            'n': int(ok.size),
            'share': float(ok.mean()),
            'itae': itae,
            'tv': tv,
            'median_itae': _finite_median(itae),
            'median_tv': _finite_median(tv),
        }
    return out


def _finite_median(a: np.ndarray) -> float | None:
    a = a[np.isfinite(a)]
    return float(np.median(a)) if a.size else None


def _share_status(cells: Mapping[str, Mapping[str, Any]], faults, min_within: float):
    """(status of the law: meets / fails / not distinguishable, {fault: status})."""
    per = {f: share_verdict(cells[f]['k'], cells[f]['n'], min_within) for f in faults}
    if any(v == FAILS for v in per.values()):
        return FAILS, per
    if all(v == MEETS for v in per.values()):
        return MEETS, per
    return UNDECIDED, per


def _pair(status: Mapping[str, str]) -> tuple[str, str]:
    """Claim (a) for the pair (reaching law, super-twisting): (verdict, detail)."""
    rl, pst, st = (status.get(k) for k in ('reaching_law', *SUPER_TWISTING))
    if rl == FAILS:
        return 'does not hold', 'the reaching law fails'
    if rl == UNDECIDED:
        return UNDECIDED, 'the reaching law is not distinguishable from the threshold'
    if pst == MEETS:
        return 'holds', ''
    if st == MEETS:
        if pst == FAILS:
            return 'holds only if "super-twisting" is super_twisting', 'eq 30 fails'
        return UNDECIDED, 'eq 30 not distinguishable; super_twisting meets it'
    if pst == FAILS and st in (FAILS, None):
        return 'does not hold', 'both super-twisting laws fail'
    return UNDECIDED, 'super-twisting not distinguishable from the threshold'


def _lower_claim(per_law: Mapping[str, str]) -> tuple[str, str]:
    """Claims (b), (c) from each super-twisting law's status: (verdict, detail)."""
    holds = [l for l, v in per_law.items() if v == 'holds']
    if holds and len(holds) == len(per_law):
        return 'holds', ''
    if holds:
        other = [f'{l}: {v}' for l, v in per_law.items() if l not in holds]
        return f'holds only if "super-twisting" is {holds[0]}', '; '.join(other)
    if per_law and all(v == 'does not hold' for v in per_law.values()):
        return 'does not hold', ''
    return UNDECIDED, '; '.join(f'{l}: {v}' for l, v in per_law.items())


def claim_verdicts(
    tuned: Mapping[str, Mapping[str, Mapping[str, Any]]],
    faults: Sequence[str],
    min_within: float,
    *,
    resamples: int = 2000,
    seed: int = 1,
) -> list[dict[str, Any]]:
    """The paper's claims at equal tuning effort, from the Monte-Carlo study at the tuned gains,
    each with the uncertainty of the sample (:mod:`heli_robustness.stats`).

    (a) both SMC laws tolerate all six faults: a law meets it when the Wilson 95 % interval of
        every fault's share within the bound lies at or above ``min_within``, fails it when one
        lies wholly below, else it is not distinguishable from the threshold;
    (b) super-twisting chatters less than the reaching law, (c) it tracks better: per fault, the
        median over the plants of the paired difference (TV p + y; ITAE θ + ψ) super-twisting −
        reaching law, with a paired bootstrap 95 % interval; "lower" when the interval lies
        below 0. A law holds the claim when it is lower under every fault (the fault-free run
        included), does not when it is higher under one, else not distinguishable.

    (b) and (c) are judged for the paper's law (eq 30) and Levant's; "holds only if" names the
    one it holds for.

    Args:
        tuned: law -> :func:`mc_digest`.
        faults: the study's faults (``'none'`` is left out of (a)).

    Returns:
        ``[{'claim', 'verdict', 'detail', 'numbers', 'laws' {law: status}}]``.
    """
    out = []
    six = [f for f in faults if f != 'none']
    judged = [l for l in ('reaching_law', 'paper_super_twisting', 'super_twisting') if l in tuned]
    if 'reaching_law' in tuned and len(judged) > 1:
        status, parts = {}, []
        for l in judged:
            status[l], per = _share_status(tuned[l], six, min_within)
            worst = min(six, key=lambda f: (tuned[l][f]['share'], f))
            c = tuned[l][worst]
            off = [f for f in six if per[f] != MEETS]
            parts.append(
                f'{l} {status[l]}: lowest {worst} {fmt_share(c["k"], c["n"])}'
                + (
                    f' (not ≥ {100 * min_within:g} % with 95 % confidence: '
                    + ', '.join(f'{f} {_share_cell(tuned[l][f])}' for f in off)
                    + ')'
                    if off
                    else ''
                )
            )
        verdict, detail = _pair(status)
        out.append(
            {
                'claim': '(a) both SMC laws tolerate all six faults '
                f'(≥ {100 * min_within:g} % of the plants within the bound, 95 % Wilson interval)',
                'verdict': verdict,
                'detail': detail,
                'numbers': '; '.join(parts),
                'laws': status,
            }
        )
    if 'reaching_law' in tuned and any(law in tuned for law in SUPER_TWISTING):
        for key, claim in (
            ('tv', '(b) super-twisting chatters less than the reaching law (TV p+y, V)'),
            ('itae', '(c) super-twisting tracks better than the reaching law (ITAE θ+ψ, rad·s²)'),
        ):
            per_law, parts = {}, []
            for law in SUPER_TWISTING:
                if law not in tuned:
                    continue
                cmps = {
                    f: paired_bootstrap(
                        tuned[law][f][key],
                        tuned['reaching_law'][f][key],
                        resamples=resamples,
                        seed=seed,
                    )
                    for f in faults
                }
                vs = {f: compare_verdict(c) for f, c in cmps.items()}
                if all(v == 'lower' for v in vs.values()):
                    per_law[law] = 'holds'
                elif any(v == 'higher' for v in vs.values()):
                    per_law[law] = 'does not hold'
                else:
                    per_law[law] = UNDECIDED
                n_low = sum(v == 'lower' for v in vs.values())
                parts.append(
                    f'{law} lower under {n_low}/{len(faults)} faults, median difference '
                    '[95 % paired bootstrap]: '
                    + ', '.join(
                        f'{f} {_fmt(c["median"], 3)} [{_fmt(c["low"], 3)}, {_fmt(c["high"], 3)}]'
                        + ('' if vs[f] == 'lower' else f' ({vs[f]})')
                        for f, c in cmps.items()
                    )
                )
            verdict, detail = _lower_claim(per_law)
            out.append(
                {
                    'claim': claim + ', paired over the same plants',
                    'verdict': verdict,
                    'detail': detail,
                    'numbers': '; '.join(parts),
                    'laws': per_law,
                }
            )
    return out


def at_edge(value, low, high, log: bool, share: float = 0.05) -> list[int]:
    """Axes (0 pitch, 1 yaw) on which ``value`` lies within ``share`` of the range's width (on
    the search's scale) of one of its ends: the search stopped at a bound, and the best gains
    may lie beyond it.

    >>> at_edge([9.73, 3.0], [1.0, 1.0], [10.0, 8.0], log=True)
    [0]
    """
    f = np.log if log else (lambda v: np.asarray(v, dtype=float))
    v, lo, hi = f(np.asarray(value, dtype=float)), f(np.asarray(low)), f(np.asarray(high))
    near = np.minimum(v - lo, hi - v) <= share * (hi - lo)
    return [int(i) for i in np.flatnonzero(near)]


def _fmt(v, digits=4) -> str:
    if v is None:
        return 'n/a'
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_fmt(x, digits) for x in v) + ']'
    return f'{v:.{digits}g}'


def _plots(out: Path, laws_doc: Mapping[str, Any], dpi: int) -> dict[str, Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    paths = {}
    fig, ax = plt.subplots(figsize=(7, 4))
    for law, d in laws_doc.items():
        curve = d['curve']
        if any(v is not None for v in curve):
            ax.plot(np.arange(len(curve)), [np.nan if v is None else v for v in curve], label=law)
    ax.set_xlabel('candidate')
    ax.set_ylabel('best feasible J so far')
    ax.set_yscale('log')
    ax.set_title('heli_tune convergence (feasible candidates)')
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    paths['convergence'] = out / 'convergence.png'
    fig.savefig(paths['convergence'], dpi=dpi)
    plt.close(fig)
    for law, d in laws_doc.items():
        pts = np.array([[t['itae'], t['tv']] for t in d['trials']], dtype=float)
        ok = np.array([t['feasible'] for t in d['trials']], dtype=bool)
        fig, ax = plt.subplots(figsize=(6, 4.5))
        good = ok & np.all(np.isfinite(pts), axis=1) & (pts[:, 0] < 1e11)
        if np.any(~ok):
            bad = ~ok & (pts[:, 0] < 1e11)
            ax.scatter(pts[bad, 0], pts[bad, 1], marker='x', color='0.75', label='infeasible')
        if np.any(good):
            idx = np.flatnonzero(good)
            ax.scatter(pts[idx, 0], pts[idx, 1], s=12, color='tab:blue', label='feasible')
            front = idx[pareto_front(pts[idx])]
            ax.plot(
                pts[front, 0], pts[front, 1], '-o', color='tab:red', ms=4, label='Pareto front'
            )
        s, b = d['start'], d['best']
        ax.scatter(
            [s['itae']], [s['tv']], marker='*', s=160, color='k', label='default (start)', zorder=5
        )
        ax.scatter(
            [b['itae']], [b['tv']], marker='D', s=60, color='tab:green', label='tuned', zorder=5
        )
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel('mean over faults of median ITAE θ+ψ (rad·s²)')
        ax.set_ylabel('mean over faults of median TV p+y (V)')
        ax.set_title(f'{law}: ITAE against chattering')
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths[f'pareto_{law}'] = out / f'pareto_{law}.png'
        fig.savefig(paths[f'pareto_{law}'], dpi=dpi)
        plt.close(fig)
    return paths


def _share_cell(c: Mapping[str, Any] | None) -> str:
    """``k/n`` as a share with its Wilson 95 % interval (– for none)."""
    if not c or not c.get('n'):
        return '–'
    return fmt_share(int(c['k']), int(c['n']))


def _lowest_cell(c: Mapping[str, Any] | None) -> str:
    if not c or not c.get('n'):
        return '–'
    return f'{_share_cell(c)} ({c.get("group") or c.get("fault")})'


def _mc_lowest(cells: Mapping[str, Mapping[str, Any]] | None) -> dict[str, Any] | None:
    if not cells:
        return None
    f = min(cells, key=lambda f: (cells[f]['k'] / cells[f]['n'], f))
    return {'fault': f, 'k': cells[f]['k'], 'n': cells[f]['n']}


def _shares_section(doc: Mapping[str, Any]) -> list[str]:
    """Per law: envelope share -> validation share -> Monte-Carlo share, each the lowest over
    the faults (and delays) with its interval; the laws that reached no validated candidate."""
    s, mc = doc['settings'], doc.get('montecarlo') or {}
    val = doc.get('validation')
    lines = [
        '## Envelope → validation → Monte-Carlo: the lowest share within the bound',
        '',
        f'Per law at its tuned gains, the lowest share over the faults (and, for the envelope '
        f'and the validation set, the delays 0 and {s["constraints.delay"]}) of the runs within '
        f'{s["criterion.bound"]:g} rad, with its Wilson 95 % interval: the envelope the search '
        f'fitted ({s["envelope.runs"]} plants, seed {s["envelope.seed"]}), the validation set '
        + (
            f'it was checked on ({val["runs"]} other plants, seed {val["seed"]})'
            if val
            else '(none: validation.runs is 0)'
        )
        + (
            f', the Monte-Carlo study neither saw ({mc["runs"]} plants, seed {mc["seed"]})'
            if mc
            else ''
        )
        + '.',
        '',
        '| law | envelope | validation | validated | Monte-Carlo | Monte-Carlo, command '
        f'{s["constraints.delay"]} samples late |',
        '|---|---|---|---|---|---|',
    ]
    notes = []
    for law, d in doc['laws'].items():
        v = d.get('validation') or {}
        low = v.get('lowest') or {}
        passed = v.get('passed')
        tag = '–' if passed is None else ('**yes**' if passed else '**no**')
        lines.append(
            f'| {law} | {_lowest_cell(d.get("envelope_lowest"))} | {_lowest_cell(low)} | {tag} | '
            f'{_lowest_cell(_mc_lowest((mc.get("tuned") or {}).get(law)))} | '
            f'{_lowest_cell(_mc_lowest((mc.get("tuned_delayed") or {}).get(law)))} |'
        )
        if passed is False:
            notes.append(
                f'* **{law}: no candidate passed validation** ({len(v.get("validated", []))} '
                f'validated after the search, {d.get("screened", 0)} screened in it); the '
                f'overlay holds the one with the highest lowest share, {_lowest_cell(low)}: '
                f'{v.get("why") or "see its section"}.'
            )
    lines.append('')
    if notes:
        lines += notes + ['']
    return lines


def _mc_section(doc: Mapping[str, Any]) -> list[str]:
    mc = doc['montecarlo']
    faults = mc['faults']
    s = doc['settings']
    lines = [
        f'## Monte-Carlo: share of {mc["runs"]} plants within the bound, default → tuned',
        '',
        f"Plants drawn with the Monte-Carlo study's seed {mc['seed']} (neither the envelope's "
        f"nor the validation set's), ±{100 * s['study.spread']:g} %; measured error for sensor "
        'faults; Wilson 95 % intervals.',
        '',
        '| law | ' + ' | '.join(faults) + ' |',
        '|---' * (len(faults) + 1) + '|',
    ]
    for law in mc['default']:
        cells = [
            f'{_share_cell(mc["default"][law][f])} → **{_share_cell(mc["tuned"][law][f])}**'
            for f in faults
        ]
        lines.append(f'| {law} | ' + ' | '.join(cells) + ' |')
    lines.append('')
    if mc.get('tuned_delayed'):
        lines += [
            f'Tuned gains with every command {mc["delay"]} samples late (the delay the envelope '
            'and the validation set also check):',
            '',
            '| law | ' + ' | '.join(faults) + ' |',
            '|---' * (len(faults) + 1) + '|',
        ]
        for law, cells in mc['tuned_delayed'].items():
            lines.append(f'| {law} | ' + ' | '.join(_share_cell(cells[f]) for f in faults) + ' |')
        lines.append('')
    return lines


def _verdict_text(v: Mapping[str, Any]) -> str:
    return f'**{v["verdict"]}**' + (f' ({v["detail"]})' if v.get('detail') else '')


def _sensitivity_section(sens: Mapping[str, Any], fragile_mark: str = '**fragile**') -> list[str]:
    variants = sens['variants']
    claims = [c['claim'].split(' ', 1)[0] for c in variants[0]['verdicts']]
    laws = sens['laws']
    lines = [
        '## Sensitivity of the verdicts',
        '',
        'The verdicts above recomputed with the gains of other tuning runs: a smaller budget (the '
        'first candidates of the same studies, what a run with that budget gives), another '
        'envelope size (studies of their own for the laws of the claims), and the main gains '
        'with the command late; every variant validated by the same rule and judged on the same '
        'Monte-Carlo plants. A claim whose verdict changes between variants is **fragile**.',
        '',
        '| variant | '
        + ' | '.join(claims)
        + ' | lowest Monte-Carlo share: '
        + ', '.join(laws)
        + ' | validated |',
        '|---|' + '---|' * len(claims) + '---|---|',
    ]
    for v in variants:
        cells = [_verdict_text(c) for c in v['verdicts']]
        worst = '; '.join(
            f'{_share_cell(v["worst"][law])} ({v["worst"][law]["fault"]})' for law in laws
        )
        ok = ', '.join(f'{law} {"yes" if v["validated"].get(law) else "no"}' for law in laws)
        name = f'**{v["name"]}** (main)' if v.get('main') else v['name']
        lines.append(f'| {name} | ' + ' | '.join(cells) + f' | {worst} | {ok} |')
    lines.append(
        '| **stability** | '
        + ' | '.join(
            fragile_mark if sens['fragile'][c['claim']] else 'stable'
            for c in variants[0]['verdicts']
        )
        + ' | | |'
    )
    lines.append('')
    return lines


def write_report(
    out: Path, doc: Mapping[str, Any], *, plots: bool = True, dpi: int = 110
) -> dict[str, Path]:
    """Write ``out/report.md``, ``out/tune.json`` and (``plots``) ``out/plots/*.png``.

    Args:
        doc: ``{'settings', 'laws': {law: {'ranges', 'start', 'best', 'gains_default', 'gains',
            'overlay', 'remarks', 'curve', 'trials', 'storage', 'wall_s', 'validation',
            'envelope_lowest'}}, 'validation', 'montecarlo', 'verdicts', 'sensitivity'}``
            (:func:`heli_tune.run.finish`).
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = {'json': out / 'tune.json', 'md': out / 'report.md'}
    paths['json'].write_text(json.dumps(doc, indent=1, default=float))
    figs: dict[str, Path] = {}
    if plots:
        (out / 'plots').mkdir(exist_ok=True)
        figs = _plots(out / 'plots', doc['laws'], dpi)
    paths.update(figs)
    s = doc['settings']
    val = doc.get('validation')
    lines = [
        '# Equal tuning effort: tuned gains (heli_tune)',
        '',
        f'Each law searched with a seeded TPE sampler (Optuna, seed {s["search.seed"]}, '
        f'{s["budget"]} candidates, {s["search.parallel"]} per round, the default gains first) '
        f'on an envelope of {s["envelope.runs"]} plants drawn within '
        f'±{100 * s["study.spread"]:g} % (seed {s["envelope.seed"]}) × '
        f'{len(s["envelope.faults"])} faults ({", ".join(s["envelope.faults"])}), '
        f'{s["envelope.duration"]:g} s step runs, each also with '
        f'the command {s["constraints.delay"]} samples late.',
        '',
        f'Objective J = mean over faults of the median ITAE (θ + ψ, true angles, rad·s²) + '
        f"{s['objective.lambda_tv']:g} × the same of the command's total variation (V). "
        f'Constraints: ≥ {100 * s["constraints.min_within"]:g} % of the runs of every fault '
        f'within {s["criterion.bound"]:g} rad from {s["criterion.window_start"]:g} s on '
        f'(measured error for sensor faults, SPEC 7.4), undelayed and delayed; '
        f'mean saturated share ≤ {100 * s["constraints.max_saturation"]:g} %.',
        '',
    ]
    if val:
        rule = (
            "the lower end of the Wilson 95 % interval of every group's share at or above "
            f'{100 * s["constraints.min_within"]:g} %'
            if val.get('rule') == 'interval'
            else f"every group's share at or above {100 * s['constraints.min_within']:g} %"
        )
        lines += [
            f'Validation (`validation.*`): the same constraints on {val["runs"]} other plants '
            f'(seed {val["seed"]}) per fault and delay, {rule}: at most {val.get("allowed")} of '
            f'{val["runs"]} runs out per group. In the search, a candidate that meets the '
            'envelope with a lower J than every candidate screened so far is screened on the '
            f'{s["validation.screen"]} group(s) likeliest to fail (most failures so far, then '
            'closest to the bound on the envelope), and a failure is its fourth constraint; after '
            'it, the candidates meeting the envelope are validated on every group in the order of '
            f'J (at most {s["validation.candidates"]}): **the tuned gains are the first that '
            'passes**.',
            '',
        ]
    lines += [
        '## Envelope figures, default against tuned',
        '',
        '| law | J default → tuned | ITAE | TV (V) | min within % | delayed % | saturated % '
        '| feasible |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for law, d in doc['laws'].items():
        a, b = d['start'], d['best']
        lines.append(
            f'| {law} | {_fmt(a["objective"])} → **{_fmt(b["objective"])}** | '
            f'{_fmt(a["itae"])} → {_fmt(b["itae"])} | {_fmt(a["tv"])} → {_fmt(b["tv"])} | '
            f'{100 * min(a["within"].values()):.0f} → {100 * min(b["within"].values()):.0f} | '
            f'{100 * min(a["within_delayed"].values()):.0f} → '
            f'{100 * min(b["within_delayed"].values()):.0f} | '
            f'{100 * a["saturation"]:.2f} → {100 * b["saturation"]:.2f} | '
            f'{"yes" if a["feasible"] else "no"} → {"**yes**" if b["feasible"] else "**no**"} |'
        )
    lines.append('')
    lines += _shares_section(doc)
    for law, d in doc['laws'].items():
        v = d.get('validation') or {}
        lines += [
            f'## {law}',
            '',
            f'Overlay: `{d["overlay"]}` (trial {d["best"]["number"]}; study in '
            f'`{d["storage"]}`, {d["wall_s"]:.0f} s; {d.get("screened", 0)} candidates screened '
            f'in the search, {len(v.get("validated", []))} validated after it, '
            f'{d.get("screen_s", 0.0) + v.get("seconds", 0.0):.0f} s of validation).',
            '',
            '| parameter | default | tuned | range | scale |',
            '|---|---|---|---|---|',
        ]
        edges = []
        for r in d['ranges']:
            lines.append(
                f'| `{r["name"]}` | {_fmt(d["gains_default"][r["name"]])} | '
                f'**{_fmt(d["gains"][r["name"]])}** | '
                f'{_fmt(list(r["low"]))} – {_fmt(list(r["high"]))} | '
                f'{"log" if r["log"] else "linear"} |'
            )
            for axis in at_edge(d['gains'][r['name']], r['low'], r['high'], r['log']):
                edges.append(f'`{r["name"]}` {("pitch", "yaw")[axis]}')
        if edges:
            lines += [
                '',
                f"**At the edge of its range** (within 5 % of the width, on the search's scale): "
                f'{", ".join(edges)}. The best gains may lie beyond: widen '
                '`heli_tune/config/ranges.yaml` there and tune again.',
            ]
        lines += [
            '',
            'Within the bound per fault (envelope, undelayed / delayed), tuned: '
            + ', '.join(
                f'{f} {100 * d["best"]["within"][f]:.0f}/'
                f'{100 * d["best"]["within_delayed"][f]:.0f} %'
                for f in d['best']['within']
            ),
            '',
        ]
        rec = v.get('record')
        if v.get('validated'):
            lines += [
                'Validated after the search (in the order of J): '
                + ', '.join(
                    f'trial {x["number"]} (J {_fmt(x["objective"])}): '
                    + ('**passes**' if x['passed'] else f'fails on {x["failed"]}')
                    for x in v['validated']
                ),
                '',
            ]
        if rec and rec.get('groups'):
            lines += [
                'Validation set, tuned gains (within the bound per fault, undelayed / delayed, '
                'Wilson 95 %): '
                + ', '.join(
                    f'{f} '
                    + ' / '.join(
                        _share_cell(
                            {
                                'k': rec['groups'][k]['runs'] - rec['groups'][k]['fail'],
                                'n': rec['groups'][k]['runs'],
                            }
                        )
                        if k in rec['groups']
                        else 'not run'
                        for k in (f'{f}@0', f'{f}@{s["constraints.delay"]}')
                    )
                    for f in d['best']['within']
                ),
                '',
            ]
        if d['remarks']:
            lines += [
                "Remarks 1–3 at the paper's magnitudes (ξ of the law: ξ; 1.1 ξ for "
                'paper_super_twisting; z_max for super_twisting; rad/s², [pitch, yaw]):',
                '',
                '| fault | condition | required ξ (nominal) | worst over the Monte-Carlo plants '
                '| default ξ | met | tuned ξ | met (nominal) |',
                '|---|---|---|---|---|---|---|---|',
            ]
            for row in d['remarks']:
                remark = row['remark'].replace('|', '\\|')  # a Markdown cell: escape the pipes
                lines.append(
                    f'| {row["fault"]} | {remark} | {_fmt(row["required"], 3)} | '
                    f'{_fmt(row.get("required_worst"), 3)} | {_fmt(row["default"], 3)} | '
                    f'{_yn(row["default_met"])} | {_fmt(row["tuned"], 3)} | '
                    f'{_yn(row["tuned_met"])} |'
                )
            lines.append('')
    if doc.get('montecarlo'):
        lines += _mc_section(doc)
    if doc.get('verdicts'):
        lines += [
            "## The paper's claims at equal tuning effort (Monte-Carlo, tuned gains)",
            '',
            'A share decides claim (a) only when its whole 95 % interval lies on one side of the '
            'threshold; claims (b) and (c) compare the laws plant by plant (the same plants), '
            'the median difference with a paired bootstrap interval '
            f'({s["montecarlo.bootstrap"]} resamples, seed {s["montecarlo.bootstrap_seed"]}); '
            '"not distinguishable": this sample cannot tell.',
            '',
            '| claim | verdict | numbers |',
            '|---|---|---|',
        ]
        for v in doc['verdicts']:
            lines.append(f'| {v["claim"]} | {_verdict_text(v)} | {v["numbers"]} |')
        lines.append('')
    if doc.get('sensitivity'):
        lines += _sensitivity_section(doc['sensitivity'])
    if figs:
        lines += ['## Figures', ''] + [f'![{k}](plots/{p.name})' for k, p in figs.items()] + ['']
    paths['md'].write_text('\n'.join(lines))
    return paths


def _yn(v) -> str:
    return 'n/a' if v is None else ('yes' if v else '**no**')
