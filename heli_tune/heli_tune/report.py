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

from heli_common import atomic
from heli_experiment.equal_effort import pair_verdict
from heli_robustness.study import Setup, fault_coefficients, xi_equivalent

__all__ = [
    'write_overlay',
    'overlay_values',
    'remark_rows',
    'pareto_front',
    'write_report',
    'mc_shares',
    'mc_medians',
    'verdicts',
]

#: The paper's two sliding-mode laws (section 3) and the law its name promises (SPEC 5, 7.2).
PAPER_SMC = ('reaching_law', 'paper_super_twisting')
SUPER_TWISTING = ('paper_super_twisting', 'super_twisting')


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

    Required ``ξ_i = m_i · a_i`` (:func:`heli_robustness.study.fault_coefficients`, at rest on
    the reference); for the multiplicative actuator fault also the corrected
    ``m/(1 − m) · a_i`` (docs/gains.md §4). ``ξ`` of the law: :func:`heli_robustness.study.
    xi_equivalent` (z_max for super_twisting, 1.1 ξ for paper_super_twisting, None for pid).
    With ``plants`` (HeliParams, fields scalars or shape (n,)), ``required_worst`` is the largest
    ``m · a_i`` over those plants (each plant's own K, J, q in place of the nominal model's): a law
    must dominate the term of the plant it actually drives.
    """
    ref = np.asarray(setup.controller['reference.offset'], dtype=float) + np.asarray(
        setup.controller['reference.amplitude'], dtype=float
    )
    xi_d = xi_equivalent(law, default)
    xi_t = xi_equivalent(law, tuned)
    rows = []
    for f in faults:
        for spec in setup.faults.get(f, []):
            a, remark = fault_coefficients(spec, setup, ref)
            if a is None:
                continue
            m = np.asarray(spec['magnitude'], dtype=float)
            needs = [(remark, m * a)]
            if (spec['target'], spec['model']) == ('actuator', 'multiplicative'):
                needs.append(('corrected: ξ > l/(1 − l)·|q/J|', m / (1.0 - m) * a))
            worst = _worst(spec, setup, ref, plants, m) if plants is not None else None
            for j, (text, req) in enumerate(needs):
                w = None
                if worst is not None:
                    w = (
                        worst if j == 0 else m / (1.0 - m) * worst / np.where(m > 0, m, 1.0)
                    ).tolist()
                rows.append(
                    {
                        'fault': f,
                        'remark': text,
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
    """max over ``plants`` of ``m · a_i`` (:func:`heli_robustness.study.fault_coefficients` with
    each plant as the model), shape (2,)."""
    from dataclasses import replace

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
        a, _ = fault_coefficients(spec, replace(setup, controller=values), ref)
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


def mc_shares(result: Mapping[str, Any], law: str, sensor: Mapping[str, bool]) -> dict[str, float]:
    """Fault -> share of Monte-Carlo runs within the bound (measured error for sensor faults)."""
    cells = result['cells'][law]
    return {f: cells[f]['within_measured' if sensor[f] else 'within_truth'] for f in cells}


def mc_medians(result: Mapping[str, Any], law: str) -> dict[str, dict[str, float | None]]:
    """Fault -> median over the Monte-Carlo runs of ITAE θ + ψ (rad·s²) and TV p + y (V)."""
    out = {}
    for f, cell in result['cells'][law].items():
        ax = cell['axes']
        med = {
            k: [ax[a][k]['median'] for a in ('pitch', 'yaw')] for k in ('ITAE', 'total_variation')
        }
        out[f] = {k: (None if None in v else float(sum(v))) for k, v in med.items()}
    return out


def verdicts(mc: Mapping[str, Any], min_within: float) -> list[dict[str, Any]]:
    """The paper's claims at equal tuning effort, from the Monte-Carlo study with tuned gains.

    (a) both SMC laws tolerate all six faults: every fault's share within the bound >= min_within;
    (b) super-twisting chatters less than the reaching law: median TV lower under every fault;
    (c) super-twisting tracks better: median ITAE lower under every fault. (b) and (c) are judged
    for the paper's law (eq 30) and Levant's; "holds only if" names the one for which it holds.

    Returns:
        ``[{'claim', 'verdict', 'numbers'}]``.
    """
    faults = [f for f in mc['faults'] if f != 'none']
    shares, med = mc['tuned'], mc['medians']['tuned']
    laws = [l for l in PAPER_SMC if l in shares]
    out = []
    if laws:
        judged = [
            l for l in ('reaching_law', 'paper_super_twisting', 'super_twisting') if l in shares
        ]
        bad = {l: {f: shares[l][f] for f in faults if shares[l][f] < min_within} for l in judged}
        numbers = '; '.join(
            f'{l}: min {100 * min(shares[l][f] for f in faults):.1f} %'
            + (
                f' (below: {", ".join(f"{f} {100 * v:.1f} %" for f, v in bad[l].items())})'
                if bad[l]
                else ''
            )
            for l in judged
        )
        verdict = pair_verdict({l: not bad[l] for l in judged})
        out.append(
            {
                'claim': '(a) both SMC laws tolerate all six faults '
                f'(≥ {100 * min_within:g} % of the plants within the bound)',
                'verdict': verdict,
                'numbers': numbers,
            }
        )
    if 'reaching_law' in med:
        for key, claim in (
            ('total_variation', '(b) super-twisting chatters less than the reaching law'),
            ('ITAE', '(c) super-twisting tracks better than the reaching law'),
        ):
            holds, parts = [], []
            for law in SUPER_TWISTING:
                if law not in med:
                    continue
                lower = [
                    f
                    for f in mc['faults']
                    if None not in (med[law][f][key], med['reaching_law'][f][key])
                    and med[law][f][key] < med['reaching_law'][f][key]
                ]
                parts.append(
                    f'{law} lower under {len(lower)}/{len(mc["faults"])} faults ('
                    + ', '.join(
                        f'{f} {_fmt(med[law][f][key], 3)} vs '
                        f'{_fmt(med["reaching_law"][f][key], 3)}'
                        for f in mc['faults']
                    )
                    + ')'
                )
                if len(lower) == len(mc['faults']):
                    holds.append(law)
            if len(holds) == 2:
                verdict = 'holds'
            elif holds:
                verdict = f'holds only if "super-twisting" is {holds[0]}'
            else:
                verdict = 'does not hold'
            out.append(
                {
                    'claim': claim
                    + f' (median {"TV p+y, V" if key != "ITAE" else "ITAE θ+ψ, rad·s²"})',
                    'verdict': verdict,
                    'numbers': '; '.join(parts),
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


def write_report(
    out: Path, doc: Mapping[str, Any], *, plots: bool = True, dpi: int = 110
) -> dict[str, Path]:
    """Write ``out/report.md``, ``out/tune.json`` and (``plots``) ``out/plots/*.png``.

    Args:
        doc: ``{'settings', 'laws': {law: {'ranges', 'start', 'best', 'gains_default', 'gains',
            'overlay', 'remarks', 'curve', 'trials', 'storage', 'wall_s'}}, 'montecarlo'}``.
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
    for law, d in doc['laws'].items():
        lines += [
            f'## {law}',
            '',
            f'Overlay: `{d["overlay"]}` (trial {d["best"]["number"]}; study in '
            f'`{d["storage"]}`, {d["wall_s"]:.0f} s).',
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
    mc = doc.get('montecarlo')
    if mc:
        faults = mc['faults']
        lines += [
            f'## Monte-Carlo: share of {mc["runs"]} plants within the bound, default → tuned',
            '',
            f"Plants drawn with the Monte-Carlo study's seed {mc['seed']} (not the envelope's), "
            f'±{100 * s["study.spread"]:g} %; measured error for sensor faults.',
            '',
            '| law | ' + ' | '.join(faults) + ' |',
            '|---' * (len(faults) + 1) + '|',
        ]
        for law in mc['default']:
            cells = [
                f'{100 * mc["default"][law][f]:.1f} → **{100 * mc["tuned"][law][f]:.1f}**'
                for f in faults
            ]
            lines.append(f'| {law} | ' + ' | '.join(cells) + ' |')
        lines.append('')
        if 'medians' in mc:
            lines += [
                "## The paper's claims at equal tuning effort (Monte-Carlo, tuned gains)",
                '',
                '| claim | verdict | numbers |',
                '|---|---|---|',
            ]
            for v in verdicts(mc, float(s['constraints.min_within'])):
                lines.append(f'| {v["claim"]} | **{v["verdict"]}** | {v["numbers"]} |')
            lines.append('')
    if figs:
        lines += ['## Figures', ''] + [f'![{k}](plots/{p.name})' for k, p in figs.items()] + ['']
    paths['md'].write_text('\n'.join(lines))
    return paths


def _yn(v) -> str:
    return 'n/a' if v is None else ('yes' if v else '**no**')
