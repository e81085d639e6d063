"""``report.md`` of an experiment: our Table 2 beside the paper's, winners, the paper's errors.

Works on the metrics dicts of SPEC 8 (``metrics.json`` of each case); pure Python + matplotlib.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import platform
from pathlib import Path

import yaml

from heli_campaign.equal_effort import equal_effort_rows

__all__ = ['write_report', 'table2_rows', 'PAPER_TABLE2']

METRICS = ('ISE', 'IAE', 'ITSE', 'ITAE')
AXES = ('pitch', 'yaw')
TABLE2_FAULTS = (
    'sensor_additive',
    'actuator_additive',
    'component_additive',
    'sensor_multiplicative',
    'actuator_multiplicative',
    'component_multiplicative',
)


def _find_table2() -> Path | None:
    """The paper's printed Table 2 (``heli_experiment/config/paper_table2.yaml``)."""
    from heli_common.contract.params import ParamsFileError, package_config_path

    try:
        return package_config_path('heli_experiment', 'paper_table2.yaml')
    except ParamsFileError:
        return None


def _load_table2() -> dict:
    """{law: {fault: {metric: [θ, ψ]}}} as floats (YAML 1.1 reads ``2.56e3`` as a string)."""
    p = _find_table2()
    doc = yaml.safe_load(p.read_text()) if p else {}
    return {
        law: {
            fault: {m: [float(x) for x in v] for m, v in cells.items()}
            for fault, cells in faults.items()
        }
        for law, faults in (doc or {}).items()
    }


PAPER_TABLE2 = _load_table2()


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '–'
    a = abs(v)
    if a != 0 and (a >= 1e4 or a < 1e-2):
        return f'{v:.3g}'
    return f'{v:.4g}' if a < 100 else f'{v:.0f}'


def _metric(m: dict | None, axis: str, kind: str, name: str):
    try:
        return m['axes'][axis][kind][name]
    except (KeyError, TypeError):
        return None


def table2_rows(by_case: dict[tuple[str, str], dict], laws: list[str]) -> list[str]:
    """Markdown rows: per (fault, metric, axis), the paper's value and ours, winner marked."""
    paper_laws = [l for l in ('reaching_law', 'paper_super_twisting') if l in PAPER_TABLE2]
    head = (
        ['fault', 'metric', 'axis']
        + [f'paper {l}' for l in paper_laws]
        + [f'ours {l}' for l in laws]
        + ['our winner', 'paper winner']
    )
    rows = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for fault in TABLE2_FAULTS:
        for name in METRICS:
            for i, axis in enumerate(AXES):
                pv = [
                    PAPER_TABLE2.get(l, {}).get(fault, {}).get(name, [None, None])[i]
                    for l in paper_laws
                ]
                ov = [_metric(by_case.get((fault, l)), axis, 'truth_samples', name) for l in laws]
                finite = [(v, l) for v, l in zip(ov, laws) if v is not None and math.isfinite(v)]
                ours = min(finite)[1] if finite else '–'
                pfin = [(v, l) for v, l in zip(pv, paper_laws) if v is not None]
                paper = min(pfin)[1] if pfin else '–'
                cells = [fault, name, 'θ' if axis == 'pitch' else 'ψ'] + [_fmt(v) for v in pv]
                cells += [f'**{_fmt(v)}**' if l == ours else _fmt(v) for v, l in zip(ov, laws)]
                rows.append('| ' + ' | '.join(cells + [ours, paper]) + ' |')
    return rows


def _wins(by_case, laws) -> dict[str, int]:
    wins = {l: 0 for l in laws}
    for fault in TABLE2_FAULTS:
        for name in METRICS:
            for axis in AXES:
                vals = [
                    (_metric(by_case.get((fault, l)), axis, 'truth_samples', name), l)
                    for l in laws
                ]
                vals = [(v, l) for v, l in vals if v is not None and math.isfinite(v)]
                if vals:
                    wins[min(vals)[1]] += 1
    return wins


def _summary_plot(out: Path, by_case, laws, faults) -> str | None:
    try:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        import numpy as np
    except ImportError:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5), sharey=False)
    width = 0.8 / max(len(laws), 1)
    x = np.arange(len(faults))
    for ax, axis in zip(axes, AXES):
        for j, law in enumerate(laws):
            vals = [_metric(by_case.get((f, law)), axis, 'truth', 'ISE') for f in faults]
            vals = [np.nan if v is None else v for v in vals]
            ax.bar(x + (j - len(laws) / 2 + 0.5) * width, vals, width, label=law)
        ax.set_xticks(x, [f.replace('_', '\n') for f in faults], fontsize=7)
        ax.set_yscale('log')
        ax.set_ylabel(f'ISE on the true {axis} angle, rad²·s')
        ax.set_title(f'{axis}: ISE (truth, whole run)')
        ax.grid(True, axis='y', alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    plots = out / 'plots'
    plots.mkdir(parents=True, exist_ok=True)
    path = plots / 'summary_ise.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path.relative_to(out))


EXPLANATIONS = """\
## Why our numbers differ from the paper's

1. **K_yy (SPEC 7.1).** Table 1 prints K_yy = 0.0072 N·m/V; the manufacturer's value, used here, is
   0.072. With 0.0072 holding θ = 1 rad needs V_y ≈ −22.7 V, beyond the ±15 V limit, so the paper's
   own setpoint cannot be held in yaw. All our runs use 0.072 (overlay:
   `heli_sim_node/config/paper_table1_kyy.yaml` reproduces the failure).
2. **The paper's "super-twisting" (SPEC 7.2)** (eq 30) has no integral state: it is the reaching
   law with a larger gain, still discontinuous. It is our `paper_super_twisting`, and it chatters
   *more* than `reaching_law` (total variation columns below). Levant's algorithm is
   `super_twisting`.
3. **Sensor fault model (SPEC 7.3).** Eqs 41–42 put the drift into the dynamics, contradicting
   eq 17; here the sensor fault is eq 17 (the measurement is biased), as the paper's section 2.2
   defines it.
4. **An additive sensor bias cannot be rejected (SPEC 7.4).** Every output-feedback law tracks the
   biased reading, so after the fault the *true* error settles at the bias (0.2 rad) while the
   *measured* error goes to zero. The table above is on the true angle; the full table gives both.
5. **Damping faults at rest (SPEC 7.5).** Damping acts on velocity, so halving it while the
   helicopter holds still changes nothing: the component-fault rows of Table 2 equal the
   fault-free run. The `moving__*` cases repeat them on a square-wave reference, where the fault
   does act.
6. **Magnitudes.** Table 2 fits the sample-sum form (Σe², Σ|e|, Σk·e², Σk·|e| over the sample index
   k), which is what the comparison uses; `metrics.json` also holds the integrals in seconds.
   The paper does not give its gains, differentiator, or initial transient handling, so only the
   ordering of the laws, not the digits, can be compared.
"""


def _ftc(case, m: dict | None) -> str:
    """``passive`` or ``active``: the controller's fdi.mode
    (monitor/disabled = the passive law)."""
    mode = (m or {}).get('fdi', {}).get('mode') or case.params.get('heli_smc_controller', {}).get(
        'fdi.mode', 'disabled'
    )
    return 'active' if mode == 'active' else 'passive'


def active_rows(cases, metrics: dict[str, dict]) -> list[str]:
    """Markdown of the passive vs active comparison (cases with an ``fdi`` metrics section).

    Cases pair up by (reference profile, fault, law); a pair's passive side is the law alone
    (fdi.mode monitor or disabled), its active side fdi.mode active. Detection and isolation come
    from the active case (the same detector runs in both until it compensates). Errors are the true
    angle against the setpoint after the fault (heli_fdi.metrics.tracking_after_fault):
    ``steady`` the mean |e| from 3 s after the fault on, ``recovery`` the time after the fault
    from which |e| <= 0.02 rad holds.
    """
    pairs: dict[tuple, dict[str, dict]] = {}
    for c in cases:
        m = metrics.get(c.name)
        if m is None:
            continue
        ref = c.tags.get('reference') or c.params.get('heli_smc_controller', {}).get(
            'reference.profile', 'step'
        )
        pairs.setdefault((ref, c.fault, c.law), {})[_ftc(c, m)] = m
    rows = []
    for (ref, fault, law), sides in pairs.items():
        if not any('fdi' in m for m in sides.values()):
            continue
        a, p = sides.get('active', {}), sides.get('passive', {})
        f = (a or p).get('fdi', {})

        def trk(m, axis, key):
            return m.get('fdi', {}).get('tracking_after_fault', {}).get(axis, {}).get(key)

        iso = f.get('isolated', {})
        where = (
            f'{iso.get("location")} {"+".join(iso.get("axes", []))}'.strip()
            if f.get('detected')
            else 'none'
        )
        fa = sum(int(m.get('fdi', {}).get('false_alarms') or 0) for m in sides.values())
        rows.append(
            '| '
            + ' | '.join(
                [
                    ref,
                    fault,
                    law,
                    _fmt(f.get('detection_delay')),
                    _fmt(f.get('isolation_delay')),
                    where,
                    {True: 'yes', False: 'no', None: '–'}[f.get('isolation_correct')],
                    str(fa),
                    _fmt(trk(p, 'pitch', 'steady_abs')),
                    _fmt(trk(a, 'pitch', 'steady_abs')),
                    _fmt(trk(p, 'yaw', 'steady_abs')),
                    _fmt(trk(a, 'yaw', 'steady_abs')),
                    _fmt(trk(p, 'pitch', 'recovery_time')),
                    _fmt(trk(a, 'pitch', 'recovery_time')),
                ]
            )
            + ' |'
        )
    if not rows:
        return []
    return [
        '## Passive vs active fault-tolerant control (heli_fdi)',
        '',
        'Passive: the law alone (controller `fdi.mode` monitor: the detector runs and is '
        'recorded, nothing is compensated). Active: `fdi.mode active`, the isolated fault is '
        'compensated (docs/fdi.md). Delays in s after the fault; steady = mean |e| of the true '
        'angle from 3 s after the fault on, rad; recovery = s after the fault from which '
        '|e| <= 0.02 rad holds (– never).',
        '',
        '| reference | fault | law | detection s | isolation s | isolated as | correct | '
        'false alarms | steady θ passive | steady θ active | steady ψ passive | '
        'steady ψ active | recovery θ passive | recovery θ active |',
        '|' + '---|' * 14,
        *rows,
        '',
    ]


def write_report(out: Path, doc: dict, cases, results: list[dict], scenario_path: str) -> Path:
    """Write ``out/report.md`` (and ``out/plots/summary_ise.png``); returns the report path."""
    out = Path(out)
    metrics: dict[str, dict] = {}
    for c in cases:
        p = out / c.name / 'metrics.json'
        if p.is_file():
            try:
                metrics[c.name] = json.loads(p.read_text())
            except ValueError:
                pass
    by_case = {}
    for c in cases:
        if (
            c.name in metrics
            and not c.name.startswith('moving__')
            and _ftc(c, metrics[c.name]) != 'active'
        ):  # Table 2 is the passive laws'
            by_case[(c.fault, c.law)] = metrics[c.name]
    laws = list(dict.fromkeys(c.law for c in cases))
    faults = list(dict.fromkeys(c.fault for c in cases))
    status = {r['name']: r for r in results}
    lines = [
        f'# heli-ftc experiment report: {doc.get("name", Path(scenario_path).stem)}',
        '',
        f'Scenario `{scenario_path}`, {len(cases)} cases, {len(metrics)} scored. '
        f'Written {_dt.datetime.now().isoformat(timespec="seconds")} on {platform.node()} '
        f'({platform.machine()}, Python {platform.python_version()}).',
        '',
    ]
    if doc.get('description'):
        lines += [doc['description'], '']
    if any(f in TABLE2_FAULTS for f in faults):
        lines += [
            "## Table 2: ours beside the paper's (sample-sum form, true angles)",
            '',
            'Values are Σe², Σ|e|, Σk·e², Σk·|e| over the 10 000 samples (k = sample index) '
            'on the',
            "true angle, as the paper's magnitudes imply; **bold** is our best law in the row.",
            '',
        ]
        lines += table2_rows(by_case, laws)
        wins = _wins(by_case, laws)
        lines += [
            '',
            'Cells won (lowest value, 48 cells: 6 faults × 4 metrics × 2 axes): '
            + ', '.join(f'`{l}` {n}' for l, n in sorted(wins.items(), key=lambda kv: -kv[1]))
            + '.',
            '',
        ]
        lines += equal_effort_rows(cases, metrics, wins)
    lines += active_rows(cases, metrics)
    lines += [
        '## Every case',
        '',
        '| case | status | ISE θ truth | ISE ψ truth | ISE θ meas. | ISE ψ meas. | '
        'ISE θ post-fault | TV V_p | TV V_y | sat. share | settling θ s | settling ψ s |',
        '|' + '---|' * 12,
    ]
    for c in cases:
        m = metrics.get(c.name)
        st = status.get(c.name, {}).get('status', 'ok' if m else 'not run')
        if m is None:
            lines.append(f'| {c.name} | {st} |' + ' – |' * 10)
            continue
        ctl = m.get('control', {})
        pf = _metric(m, 'pitch', 'truth_post_fault', 'ISE')
        sat = max(
            ctl.get('pitch', {}).get('saturated_fraction', 0.0) or 0.0,
            ctl.get('yaw', {}).get('saturated_fraction', 0.0) or 0.0,
        )
        lines.append(
            '| '
            + ' | '.join(
                [
                    c.name,
                    st,
                    _fmt(_metric(m, 'pitch', 'truth', 'ISE')),
                    _fmt(_metric(m, 'yaw', 'truth', 'ISE')),
                    _fmt(_metric(m, 'pitch', 'measured', 'ISE')),
                    _fmt(_metric(m, 'yaw', 'measured', 'ISE')),
                    _fmt(pf),
                    _fmt(ctl.get('pitch', {}).get('total_variation')),
                    _fmt(ctl.get('yaw', {}).get('total_variation')),
                    _fmt(sat),
                    _fmt(m['axes']['pitch'].get('step', {}).get('settling_time')),
                    _fmt(m['axes']['yaw'].get('step', {}).get('settling_time')),
                ]
            )
            + ' |'
        )
    lines += [
        '',
        'ISE in rad²·s (integral form); TV = total variation Σ|u_k − u_{k−1}| of the voltage, V; '
        'settling = 2 % band on the true angle before the fault.',
        '',
    ]
    bad = [r for r in results if r['status'] != 'ok']
    if bad:
        lines += ['## Cases that did not finish', '']
        lines += [
            f'- `{r["name"]}`: {r["status"]}'
            + (f': {r.get("message", "").splitlines()[0]}' if r.get('message') else '')
            for r in bad
        ]
        lines.append('')
    warned = [r for r in results if r.get('warning')]
    if warned:
        lines += ['## Cases to repeat', '']
        lines += [f'- `{r["name"]}`: {r["warning"]}' for r in warned]
        lines.append('')
    lines.append(EXPLANATIONS)
    summary = (
        _summary_plot(out, {k: v for k, v in by_case.items()}, laws, faults) if by_case else None
    )
    figs = (
        sorted(p.name for p in (out / 'plots').glob('*.png')) if (out / 'plots').is_dir() else []
    )
    if figs:
        lines += ['## Figures', '']
        if summary:
            lines += [f'![ISE per law and fault]({summary})', '']
        lines += [f'- [{name}](plots/{name})' for name in figs if name != 'summary_ise.png']
        lines.append('')
    path = out / 'report.md'
    path.write_text('\n'.join(lines))
    return path
