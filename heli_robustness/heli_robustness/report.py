"""Output of a study: ``report.json``, ``runs.npz``, ``report.md`` and ``plots/*.png``.

Tables in the style of heli_score / heli_experiment (Markdown, 4 significant digits, ``–`` for
undefined, best cell in **bold**); figures with matplotlib's Agg backend.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import platform
from pathlib import Path
from typing import Any

import numpy as np

from heli_common.contract.jsonsafe import json_safe
from heli_common.system import atomic
from heli_robustness.stats import fmt_share

__all__ = ['write_outputs', 'most_robust', 'fmt']

AXES = ('pitch', 'yaw')
SYMBOL = {'pitch': 'θ', 'yaw': 'ψ'}


def fmt(v: Any) -> str:
    """A number for a table cell: 4 significant digits, ``–`` for None/NaN, ``∞`` for inf."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return '–'
    if isinstance(v, float) and math.isinf(v):
        return '∞'
    a = abs(v)
    if a != 0 and (a >= 1e4 or a < 1e-2):
        return f'{v:.3g}'
    return f'{v:.4g}' if a < 100 else f'{v:.0f}'


def _pct(v: float | None) -> str:
    return '–' if v is None else f'{100.0 * v:.1f} %'


def _share(v: float | None, n: int) -> str:
    """A share of ``n`` runs with its Wilson 95 % interval (:mod:`heli_robustness.stats`)."""
    if v is None:
        return '–'
    return fmt_share(int(round(v * n)), n)


def _jsonable(obj: Any) -> Any:
    return json_safe(obj, inf_as_text=True)


def _sensor(fault: str, setup_faults: dict) -> bool:
    lst = setup_faults.get(fault) or []
    return bool(lst) and lst[0]['target'] == 'sensor'


def most_robust(
    cells: dict, fault: str, laws: list[str], sensor: bool
) -> tuple[str, float, float]:
    """The law with the largest within-bound share for ``fault`` (measured error for sensor
    faults, truth otherwise); ties broken by the smaller median ISE summed over both axes.

    Returns:
        (law, share, median ISE θ + ψ).
    """
    key = 'within_measured' if sensor else 'within_truth'
    best = None
    for law in laws:
        c = cells[law][fault]
        ise = sum((c['axes'][ax]['ISE']['median'] or math.inf) for ax in AXES)
        rank = (-c[key], ise)
        if best is None or rank < best[0]:
            best = (rank, law, c[key], ise)
    return best[1], best[2], best[3]


def _mc_tables(mc: dict, setup_faults: dict) -> list[str]:
    s = mc['settings']
    laws, faults, cells = s['laws'], s['faults'], mc['cells']
    win = (
        f'[{s["window_start"]:g} s, '
        f'{"end" if s["window_end"] <= 0 else str(s["window_end"]) + " s"}]'
    )
    lines = [
        '## Which law is most robust to which fault',
        '',
        f'Share of the {s["runs"]} perturbed plants (±{100 * s["spread"]:g} % on '
        f'{", ".join(s["perturbed"])}) whose error stays below {s["bound"]:g} rad on both axes '
        f'over {win}. For sensor faults the measured error decides (no law can reject a sensor '
        'bias: the true error *is* the bias, SPEC 7.4; the truth share is shown beside it). '
        'Ties: smaller median ISE (θ + ψ). Every share carries its Wilson 95 % interval '
        f'over the {s["runs"]} plants (heli_robustness.stats): two laws whose intervals '
        'overlap are not distinguished by this sample.',
        '',
        '| fault | most robust law | share within [95 % interval] | median ISE θ+ψ, rad²·s |',
        '|---|---|---|---|',
    ]
    for f in faults:
        law, share, ise = most_robust(cells, f, laws, _sensor(f, setup_faults))
        lines.append(f'| {f} | `{law}` | {_share(share, s["runs"])} | {fmt(ise)} |')
    lines += [
        '',
        '### Share of runs within the bound [Wilson 95 % interval]',
        '',
        'The deciding share (measured error for sensor faults, true error otherwise) first, the '
        'other in brackets where it differs.',
        '',
        '| fault | ' + ' | '.join(f'`{l}`' for l in laws) + ' |',
        '|---|' + '---|' * len(laws),
    ]
    for f in faults:
        sensor = _sensor(f, setup_faults)
        key = 'within_measured' if sensor else 'within_truth'
        other = 'within_truth' if sensor else 'within_measured'
        top = max(cells[l][f][key] for l in laws)
        row = []
        for l in laws:
            c = cells[l][f]
            n = int(c.get('runs', s['runs']))
            text = _share(c[key], n)
            text = f'**{text}**' if c[key] == top else text
            if c[other] != c[key]:  # the other error's share, where it differs
                text += f' ({"truth" if sensor else "measured"} {_share(c[other], n)})'
            if c['diverged'] > 0:
                text += f', {_share(c["diverged"], n)} diverged'
            row.append(text)
        lines.append(f'| {f} | ' + ' | '.join(row) + ' |')
    lines += [
        '',
        '### Metric distributions on the true angles (median / p95 over the runs)',
        '',
        'ISE, IAE, ITSE, ITAE as integrals in seconds over the whole run (heli_score.metrics); '
        'TV = total variation Σ|u_k − u_{k−1}| of the commanded voltage (chattering), V; '
        'sat. = share of samples with the raw command beyond its limit.',
        '',
    ]
    head = ['fault', 'law']
    for m in ('ISE', 'IAE', 'ITSE', 'ITAE'):
        head += [f'{m} θ', f'{m} ψ']
    head += ['TV V_p', 'TV V_y', 'sat. θ', 'sat. ψ']
    lines += ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for f in faults:
        for l in laws:
            ax = cells[l][f]['axes']
            row = [f, f'`{l}`']
            for m in ('ISE', 'IAE', 'ITSE', 'ITAE', 'total_variation', 'saturated_fraction'):
                for a in AXES:
                    d = ax[a][m]
                    row.append(f'{fmt(d["median"])} / {fmt(d["p95"])}')
            lines.append('| ' + ' | '.join(row) + ' |')
    return lines


def _sweep_table(sw: dict) -> list[str]:
    s = sw['settings']
    laws, faults = s['laws'], s['faults']
    lines = [
        '## Fault-magnitude sweeps: the largest magnitude each law tolerates',
        '',
        f'Nominal plant, {s["duration"]:g} s runs, fault magnitude [m, m] switched on at the '
        f"scenario's start time, {s['points']} grid points from 0 to the range"
        + (
            ', then a refinement grid between the last pass and the first failure'
            if s['refine']
            else ''
        )
        + f'. **Tolerates m** = not diverged and |e| < {s["bound"]:g} rad on both axes over '
        f'[{s["window_start"]:g} s, end], for every grid magnitude ≤ m; e on the truth, '
        'except sensor faults (measured error, SPEC 7.4). “≥ x”: tolerated over the whole range '
        "x. In brackets: the bound the paper's Remarks 1–3 predict for the gains in use "
        '(`predicted_tolerance`; ∞ = the Remark puts no bound, – = the law has no ξ).',
        '',
        '| fault | remark | ' + ' | '.join(f'`{l}`' for l in laws) + ' |',
        '|---|---|' + '---|' * len(laws),
    ]
    for f in faults:
        cells, remark = [], ''
        tols = [sw['laws'][l][f]['tolerated'] for l in laws]
        top = max((t for t in tols if t is not None), default=None)
        for l in laws:
            r = sw['laws'][l][f]
            remark = remark or r['predicted']['remark']
            tol = r['tolerated']
            text = (
                '–' if tol is None else (f'≥ {fmt(tol)}' if r['first_fail'] is None else fmt(tol))
            )
            if not r['monotone']:
                text += ' (non-monotone)'
            text += f' ({fmt(r["predicted"]["bound"])})'
            cells.append(f'**{text}**' if tol is not None and tol == top else text)
        lines.append(f'| {f} | {remark} | ' + ' | '.join(cells) + ' |')
    return lines


def _plots(out: Path, mc: dict | None, sw: dict | None, dpi: int) -> list[str]:
    try:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - matplotlib is in requirements
        return []
    plots = out / 'plots'
    plots.mkdir(parents=True, exist_ok=True)
    written = []
    if mc and mc.get('runs'):
        laws, faults = mc['settings']['laws'], mc['settings']['faults']
        for metric, label, log in (
            ('ISE', 'ISE on the true angle, rad²·s', True),
            ('total_variation', 'total variation of the command, V', True),
        ):
            fig, axs = plt.subplots(
                2, 1, figsize=(max(8, 1.6 * len(faults) * max(1, len(laws)) / 3), 7.5), sharex=True
            )
            width = 0.8 / max(len(laws), 1)
            for j, (ax, axis) in enumerate(zip(axs, AXES)):
                for li, law in enumerate(laws):
                    data = [np.asarray(mc['runs'][law][f][metric])[:, j] for f in faults]
                    data = [d[np.isfinite(d)] for d in data]
                    pos = np.arange(len(faults)) + (li - len(laws) / 2 + 0.5) * width
                    bp = ax.boxplot(
                        data,
                        positions=pos,
                        widths=width * 0.9,
                        patch_artist=True,
                        showfliers=True,
                        flierprops={'markersize': 2, 'alpha': 0.4},
                    )
                    color = f'C{li}'
                    for box in bp['boxes']:
                        box.set_facecolor(color)
                        box.set_alpha(0.6)
                    ax.plot([], [], color=color, lw=6, alpha=0.6, label=law)
                if log:
                    ax.set_yscale('log')
                ax.set_ylabel(f'{axis}: {label}', fontsize=8)
                ax.grid(True, axis='y', alpha=0.3)
            axs[0].legend(fontsize=7, ncol=min(5, len(laws)), loc='best')
            axs[-1].set_xticks(
                np.arange(len(faults)), [f.replace('_', '\n') for f in faults], fontsize=7
            )
            fig.suptitle(
                f'{metric} over {mc["settings"]["runs"]} plants '
                f'(±{100 * mc["settings"]["spread"]:g} %)'
            )
            fig.tight_layout()
            path = plots / f'box_{metric.lower()}.png'
            fig.savefig(path, dpi=dpi)
            plt.close(fig)
            written.append(str(path.relative_to(out)))
    if sw:
        laws, faults = sw['settings']['laws'], sw['settings']['faults']
        ncol = min(3, max(1, len(faults)))
        nrow = int(math.ceil(len(faults) / ncol))
        fig, axs = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.6 * nrow), squeeze=False)
        for k, f in enumerate(faults):
            ax = axs[k // ncol][k % ncol]
            for li, law in enumerate(laws):
                r = sw['laws'][law][f]
                grid = np.asarray(r['grid'])
                mx = np.max(np.asarray(r['max_error'], dtype=float), axis=-1)
                ax.plot(grid, mx, '.-', color=f'C{li}', lw=1, ms=3, label=law)
                pb = r['predicted']['bound']
                if pb is not None and math.isfinite(pb) and pb <= grid[-1]:
                    ax.axvline(pb, color=f'C{li}', ls='--', lw=0.8)
            ax.axhline(sw['settings']['bound'], color='k', ls=':', lw=1, label='bound')
            ax.set_yscale('log')
            crit = sw['laws'][laws[0]][f]['criterion_error'] if laws else 'truth'
            ax.set_title(f'{f} ({crit} error)', fontsize=9)
            ax.set_xlabel('magnitude m ([m, m])', fontsize=8)
            ax.set_ylabel('max |e| after the transient, rad', fontsize=8)
            ax.grid(True, alpha=0.3)
        for k in range(len(faults), nrow * ncol):
            axs[k // ncol][k % ncol].axis('off')
        axs[0][0].legend(fontsize=7, loc='best')
        fig.suptitle('Tolerance curves (dashed: Remarks 1–3 bound for the gains in use)')
        fig.tight_layout()
        path = plots / 'tolerance.png'
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        written.append(str(path.relative_to(out)))
    return written


def write_outputs(
    out: str | Path,
    *,
    mc: dict | None,
    sw: dict | None,
    setup,
    cfg: dict,
    wall_s: float,
    plots: bool = True,
) -> dict[str, Path]:
    """Write the study's files into ``out``; returns their paths by kind."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    if mc and mc.get('runs'):
        arrays = {}
        for law, d in mc['runs'].items():
            for f, r in d.items():
                for k, v in r.items():
                    arrays[f'{law}/{f}/{k}'] = np.asarray(v)
        arrays['factors'] = np.asarray(mc['factors'])
        paths['runs'] = out / 'runs.npz'
        with atomic.replacing(paths['runs']) as tmp, open(tmp, 'wb') as f:
            np.savez_compressed(f, **arrays)
    laws = (mc or sw)['settings']['laws']
    gains = {
        k: v
        for k, v in setup.controller.items()
        if k.split('.')[0] in set(laws) | {'surface', 'differentiator', 'reference'}
    }
    doc = {
        'written': _dt.datetime.now().isoformat(timespec='seconds'),
        'machine': {
            'node': platform.node(),
            'machine': platform.machine(),
            'processor': platform.processor(),
            'python': platform.python_version(),
            'numpy': np.__version__,
        },
        'wall_s': wall_s,
        'scenario': setup.scenario,
        'plant': {
            'nominal': setup.plant.as_dict(),
            'rate_hz': setup.rate_hz,
            'substeps': setup.substeps,
            'encoder_counts': list(setup.counts),
        },
        'controller': gains,
        'gains': {
            law: {'files': setup.gains_files.get(law, []), 'values': setup.gains[law]}
            for law in getattr(setup, 'gains', {})
        },
        'faults': {f: setup.faults[f] for f in (mc or sw)['settings']['faults']},
        'montecarlo': None
        if mc is None
        else {k: v for k, v in mc.items() if k not in ('runs', 'factors')},
        'sweeps': sw,
    }
    paths['json'] = out / 'report.json'
    paths['json'].write_text(json.dumps(_jsonable(doc), indent=1))
    figs = _plots(out, mc, sw, int(cfg.get('plots.dpi', 110))) if plots else []
    lines = [
        '# heli-ftc robustness report (heli_montecarlo)',
        '',
        f'Written {doc["written"]} on {platform.node()} ({platform.machine()}, Python '
        f'{platform.python_version()}, NumPy {np.__version__}); wall time {wall_s:.1f} s. '
        f'Scenario `{setup.scenario}`; plant from heli_sim_node/config/sim.yaml '
        f'({setup.rate_hz:g} Hz, {setup.substeps} RK4 substeps, encoders {setup.counts[0]:g}/'
        f'{setup.counts[1]:g} counts/rev).',
        '',
        'Gains (heli_smc_controller/config/controller.yaml, then the params files given with '
        '`--gains`/`--tuned`):',
        '',
    ]
    from heli_robustness.gains import describe_gains

    found = {
        law: {'values': setup.gains[law], 'files': setup.gains_files.get(law, [])}
        for law in setup.gains
    }
    lines += [f'* {line}' for line in describe_gains(found, laws)] + ['']
    if mc is not None:
        s = mc['settings']
        lines += [
            f'Monte-Carlo: {s["runs"]} plants × {len(s["laws"])} laws × '
            f'{len(s["faults"])} faults, '
            f'{s["duration"]:g} s each from rest at the origin, seed {s["seed"]}'
            + (f', every command {s["delay"]} samples late' if s.get('delay') else '')
            + '; closed loops '
            f'batched {mc["timing"][0]["runs"] if mc["timing"] else 0} runs at a time; '
            f'{mc["wall_s"]:.1f} s.',
            '',
        ]
        lines += _mc_tables(mc, setup.faults)
        lines.append('')
    if sw is not None:
        lines += _sweep_table(sw)
        lines += ['', f'Sweeps: {sw["wall_s"]:.1f} s.', '']
    if figs:
        lines += ['## Figures', ''] + [f'![{Path(p).stem}]({p})' for p in figs] + ['']
    lines += [
        'Files: `report.json` (everything above, machine-readable), `runs.npz` (per-run arrays, '
        'keys `<law>/<fault>/<metric>`, shape (runs, 2) [pitch, yaw]; `factors`: the drawn '
        'parameter factors, shape (runs, perturbed)).',
        '',
    ]
    paths['md'] = out / 'report.md'
    paths['md'].write_text('\n'.join(lines))
    paths.update({Path(p).stem: out / p for p in figs})
    return paths
