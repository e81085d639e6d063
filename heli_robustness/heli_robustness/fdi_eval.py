"""``heli_fdi_eval``: FDI and compensation on the pure core -> Markdown table + JSON.

For each fault of the scenario file (default ``config/scenarios/active.yaml``: the paper's six
faults plus a drift) and each reference (the paper's step; a square wave), runs the closed loop of
:mod:`heli_robustness.fdi_loop` twice, passive (FDI on, compensation off) and active (compensation
on), and reports detection delay, isolation (and whether it is right), the estimate, and the true
tracking error after the fault. Fault-free batches with sensor noise give the false alarms per
hour. ``--calibrate`` instead prints the ``fdi.sigma.*`` values for ``config/fdi.yaml``.

No rclpy; everything is deterministic (seeded IMU noise, fixed-step RK4).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from heli_fdi.fdi import CHANNELS
from heli_fdi.metrics import (
    count_alarms,
    detection_delay,
    false_alarms_per_hour,
    isolation_correct,
    tracking_after_fault,
    true_fault,
)
from heli_robustness.fdi_loop import build_fdi, build_imu, fdi_defaults, run_loop
from heli_smc_controller.core import controller_defaults

__all__ = ['main', 'evaluate_fault', 'false_alarm_runs', 'calibrate', 'REFERENCES']

#: Reference profiles evaluated: name -> controller parameter overrides.
REFERENCES = {'step': {}, 'square': {'reference.profile': 'square'}}


def default_scenario() -> Path:
    root = os.environ.get('HELI_FTC_ROOT')
    for base in ([Path(root)] if root else []) + [Path.cwd()]:
        p = base / 'config' / 'scenarios' / 'active.yaml'
        if p.is_file():
            return p
    return Path('config/scenarios/active.yaml')


def load_faults(path: Path) -> dict[str, list[dict[str, Any]]]:
    """The ``faults:`` section of a scenario file (fault name -> list of faults)."""
    doc = yaml.safe_load(Path(path).read_text())
    faults = dict(doc.get('faults') or {})
    faults.pop('none', None)
    return faults


#: Controller parameters over controller.yaml's for every run (``--gains``/``--tuned``).
_GAINS: dict[str, Any] = {}


def _controller(reference: str) -> dict[str, Any]:
    v = dict(controller_defaults())
    v.update(_GAINS)
    v.update(REFERENCES[reference])
    return v


def controller_gains(
    gains: list[str] | None, tuned: bool, folder: str | os.PathLike | None = None
) -> tuple[dict[str, Any], list[str]]:
    """The controller's parameters of ``--gains FILE...`` (merged in their order, as repeated
    ``--params-file`` arguments), then for ``--tuned`` the committed overlay of the law they
    leave (controller.yaml's ``law`` by default) under them: (values, files used).

    Raises:
        heli_robustness.gains.GainsError: a file without a ``heli_smc_controller`` section, a
            parameter the controller does not have, or no overlay for the law.
    """
    from heli_robustness.gains import GainsError, load_gains_file, tuned_dir

    defaults = controller_defaults()
    values: dict[str, Any] = {}
    files: list[str] = []
    for p in gains or []:
        values.update(load_gains_file(p, defaults))
        files.append(str(p))
    if tuned:
        law = str(values.get('law', defaults['law']))
        path = Path(folder or tuned_dir()) / f'{law}.yaml'
        if not path.is_file():
            raise GainsError(f'--tuned: no overlay {path} for law {law} (make tune writes it)')
        over = load_gains_file(path, defaults)
        if str(over.get('law', law)) != law:
            raise GainsError(f'{path} sets law {over["law"]}, not {law}')
        values = {**over, **values}
        files.insert(0, str(path))
    return values, files


def gains_text(values: dict[str, Any], files: list[str]) -> str:
    """What the runs' controller is: the law and where its gains come from."""
    law = values.get('law', controller_defaults()['law'])
    if not files:
        return f"law {law} at controller.yaml's gains"
    vals = ', '.join(f'{k} {v}' for k, v in values.items() if k != 'law')
    return f'law {law} with {" + ".join(files)} over controller.yaml ({vals})'


def _isolation(out) -> dict[str, Any]:
    return out.element()['fault']


def evaluate_fault(
    name: str,
    faults: list[dict[str, Any]],
    reference: str,
    *,
    after: float = 10.0,
    settle: float = 3.0,
    fault_time: float | None = None,
) -> dict[str, Any]:
    """Passive and active runs of one fault; the metrics as a dict.

    ``fault_time`` (s) moves every fault's start there (shorter runs); None keeps the file's.
    """
    if fault_time is not None:
        faults = [{**f, 'start': float(fault_time)} for f in faults]
    t_fault = min(float(f.get('start', 0.0)) for f in faults)
    t_end = t_fault + after
    truth = true_fault(faults)
    row: dict[str, Any] = {
        'fault': name,
        'reference': reference,
        'faults': faults,
        'truth': truth,
        'truth_time': t_fault,
    }
    for mode, comp in (('passive', False), ('active', True)):
        res = run_loop(
            t_end, faults=faults, compensate=comp, controller_values=_controller(reference)
        )
        iso = _isolation(res.final)
        track = tracking_after_fault(res.t, res.r, res.x[:, :2], t_fault, settle=settle)
        d = detection_delay(float(res.t_detect), t_fault)
        # isolation time: first sample with the isolation decision and the final location
        iso_t = math.nan
        if res.isolated.any():
            iso_t = float(res.t[np.argmax(res.isolated)]) - t_fault
        row[mode] = {
            'detection_delay': d,
            'isolation_delay': iso_t,
            'isolated': iso,
            'isolation_correct': isolation_correct(iso, truth),
            'tracking': track,
        }
    return row


def false_alarm_runs(
    reference: str, *, batch: int, duration: float, seed0: int = 1
) -> dict[str, Any]:
    """``batch`` fault-free loops of ``duration`` s with seeded IMU noise; alarms counted."""
    fdi = build_fdi(shape=(batch,))
    imu = build_imu(seed=seed0)
    x0 = np.zeros((batch, 4))
    res = run_loop(
        duration, controller_values=_controller(reference), fdi=fdi, imu=imu, x0=x0, record_every=1
    )
    n = int(np.sum(count_alarms(res.alarm)))
    stat = res.statistic
    return {
        'reference': reference,
        'loops': batch,
        'duration_s': duration * batch,
        'alarms': n,
        'false_alarms_per_hour': false_alarms_per_hour(n, duration * batch),
        'max_statistic': dict(zip(CHANNELS, np.max(stat, axis=(0, 1)).tolist())),
        'threshold': float(fdi.h),
    }


def calibrate(*, batch: int, duration: float, seed0: int = 1000) -> dict[str, float]:
    """Suggested ``fdi.sigma.*``: per channel max(std, max|m|/(h/2))
    of the fault-free window means.

    The runs use seeds distinct from :func:`false_alarm_runs` (out-of-sample check).
    """
    v = dict(fdi_defaults())
    cfg_sigma = np.array([float(v[f'fdi.sigma.{c}']) for c in CHANNELS])
    margin = float(v['fdi.sigma_margin'])
    arm = float(v['fdi.arm_time'])
    means = []
    h = None
    for k, ref in enumerate(REFERENCES):
        fdi = build_fdi(shape=(batch,))
        h = fdi.h
        res = run_loop(
            duration,
            controller_values=_controller(ref),
            fdi=fdi,
            imu=build_imu(seed=seed0 + k),
            x0=np.zeros((batch, 4)),
        )
        keep = res.t >= arm
        means.append((res.statistic[keep] * cfg_sigma * margin).reshape(-1, len(CHANNELS)))
    m = np.concatenate(means, axis=0)
    std = m.std(axis=0)
    mx = np.max(np.abs(m), axis=0)
    sig = np.maximum(std, mx / (0.5 * h))
    return {c: float(f'{s:.3g}') for c, s in zip(CHANNELS, sig)}


def _fmt(v: float, nd: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '—'
    return f'{v:.{nd}f}'


def _estimate_text(iso: dict[str, Any]) -> str:
    est = iso['estimate']
    loc = iso['location']
    if loc in ('sensor', 'imu'):
        key = {'additive': 'additive', 'multiplicative': 'multiplicative', 'drift': 'drift_rate'}[
            iso['model']
        ]
        return f'{key} = [{", ".join(f"{v:.3f}" for v in est[key])}]'
    if loc == 'actuator':
        return f'l = [{", ".join(f"{v:.3f}" for v in est["loss"])}]'
    if loc == 'component':
        return f'ΔB = [{", ".join(f"{v:.3f}" for v in est["damping_delta"])}]'
    return '—'


def summary(rows: list[dict[str, Any]], fa: list[dict[str, Any]]) -> dict[str, Any]:
    """The shares and rates of the table with their 95 % intervals: faults detected and
    isolated right (active runs; Wilson, :func:`heli_robustness.stats.wilson`) and false
    alarms per hour (exact Poisson, :func:`heli_robustness.stats.poisson_interval`)."""
    from heli_robustness.stats import poisson_interval, wilson

    n = len(rows)
    det = sum(math.isfinite(r['active']['detection_delay']) for r in rows)
    right = sum(bool(r['active']['isolation_correct']) for r in rows)
    out: dict[str, Any] = {'cases': n}
    if n:
        out['detected'] = {'k': det, 'n': n, 'interval': list(wilson(det, n))}
        out['isolated_right'] = {'k': right, 'n': n, 'interval': list(wilson(right, n))}
    alarms = sum(int(f['alarms']) for f in fa)
    hours = sum(float(f['duration_s']) for f in fa) / 3600.0
    if hours > 0:
        out['false_alarms'] = {
            'alarms': alarms,
            'hours': hours,
            'per_hour': alarms / hours,
            'interval': list(poisson_interval(alarms, hours)),
        }
    return out


def markdown(
    rows: list[dict[str, Any]],
    fa: list[dict[str, Any]],
    h: float,
    seconds: float,
    controller: str = "law super_twisting at controller.yaml's gains",
) -> str:
    from heli_robustness.stats import fmt_share

    lines = [
        '# heli_fdi: detection, isolation and compensation on the pure core',
        '',
        f'Closed loop of heli_robustness.fdi_loop '
        f'(plant eqs 7-15, RK4, encoders, seeded IMU noise), '
        f'{controller}, faults at {rows[0]["truth_time"]:g} s, '
        f'threshold h = {h:.2f} (union bound, fdi.false_alarms_per_hour). '
        f'Generated by heli_fdi_eval in {seconds:.0f} s.',
        '',
        '## Detection, isolation, estimation, true tracking error after the fault',
        '',
        '| fault | ref | delay (s) | isolated as | right | estimate | steady \\|e_θ\\| passive | '
        'active | steady \\|e_ψ\\| passive | active | recovery θ active (s) |',
        '|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for r in rows:
        a, p = r['active'], r['passive']
        iso = a['isolated']
        where = (
            f'{iso["location"]} {iso["model"]} {"+".join(iso["axes"]) or "-"}'
            if iso['location'] != 'none'
            else 'not detected'
        )
        lines.append(
            f'| {r["fault"]} | {r["reference"]} | {_fmt(a["detection_delay"])} | {where} | '
            f'{"yes" if a["isolation_correct"] else "no"} | {_estimate_text(iso)} | '
            f'{_fmt(p["tracking"]["pitch"]["steady_abs"], 4)} | '
            f'{_fmt(a["tracking"]["pitch"]["steady_abs"], 4)} | '
            f'{_fmt(p["tracking"]["yaw"]["steady_abs"], 4)} | '
            f'{_fmt(a["tracking"]["yaw"]["steady_abs"], 4)} | '
            f'{_fmt(a["tracking"]["pitch"]["recovery_time"], 2)} |'
        )
    lines += [
        '',
        'steady |e| = mean true |r − θ| from 3 s after the fault to the end (rad); '
        'recovery = time after the fault from which |e_θ| ≤ 0.02 rad holds; '
        '"right" = location and axes as injected (the model is not judged: at a constant '
        'set-point additive and multiplicative faults are the same signal).',
        '',
        '## False alarms on fault-free runs with sensor noise',
        '',
        '| reference | loops × duration | alarms | false alarms / h | largest statistic / h |',
        '|---|---|---|---|---|',
    ]
    for f in fa:
        worst = max(f['max_statistic'].values())
        lines.append(
            f'| {f["reference"]} | {f["loops"]} × {f["duration_s"] / f["loops"]:.0f} s | '
            f'{f["alarms"]} | {f["false_alarms_per_hour"]:.3g} | '
            f'{worst / f["threshold"]:.2f} |'
        )
    sm = summary(rows, fa)
    lines += ['', '## Shares and rates with their 95 % intervals', '']
    if 'detected' in sm:
        for key, text in (('detected', 'detected'), ('isolated_right', 'isolated right')):
            d = sm[key]
            lines.append(
                f'* {text}: {d["k"]} of {d["n"]} faulted runs, {fmt_share(d["k"], d["n"])} '
                '(Wilson)'
            )
    if 'false_alarms' in sm:
        d = sm['false_alarms']
        lines.append(
            f'* false alarms: {d["alarms"]} in {d["hours"]:.3g} h of fault-free runs, '
            f'{d["per_hour"]:.3g} per hour [{d["interval"][0]:.3g}, {d["interval"][1]:.3g}] '
            '(exact Poisson): a run this short bounds the rate only to the upper end'
        )
    lines += [
        '',
        'Each row above is one deterministic run (seeded noise); the intervals say what these '
        f'{sm["cases"]} runs can tell about another plant, fault time or noise seed, not more.',
    ]
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    from heli_common.system.shutdown import interrupt_on_stop

    interrupt_on_stop()  # Ctrl-C, kill -INT and SIGTERM stop it, even as a background job
    parser = argparse.ArgumentParser(
        prog='heli_fdi_eval',
        description='Evaluate fault detection, isolation and compensation (heli_fdi) on the pure '
        "core: the paper's faults plus drift, passive vs active; writes "
        'fdi_eval.md and fdi_eval.json.',
    )
    parser.add_argument('--out', default='runs/fdi', help='output folder (default runs/fdi)')
    parser.add_argument(
        '--scenario',
        type=Path,
        default=None,
        help='scenario file with the faults (default config/scenarios/active.yaml)',
    )
    parser.add_argument('--fault', nargs='*', default=None, help='only these fault names')
    parser.add_argument(
        '--reference', nargs='*', default=list(REFERENCES), choices=list(REFERENCES)
    )
    parser.add_argument('--after', type=float, default=10.0, help='s simulated after the fault')
    parser.add_argument(
        '--fault-time',
        type=float,
        default=None,
        help="move every fault start to this time, s (default: the file's, 25 s)",
    )
    parser.add_argument('--fa-loops', type=int, default=10, help='fault-free loops per reference')
    parser.add_argument('--fa-duration', type=float, default=60.0, help='s per fault-free loop')
    parser.add_argument(
        '--gains',
        nargs='+',
        metavar='FILE',
        help='params files of heli_smc_controller, as the controller reads them (merged in '
        'order, like repeated --params-file; `law` picks the law): e.g. '
        'config/gains/super_twisting.yaml; default: controller.yaml',
    )
    parser.add_argument(
        '--tuned',
        action='store_true',
        help="the law's committed tuned gains (config/gains/<law>.yaml), under --gains",
    )
    parser.add_argument(
        '--calibrate',
        action='store_true',
        help='print suggested fdi.sigma.* from fault-free runs and exit',
    )
    args = parser.parse_args(argv)
    from heli_robustness.gains import GainsError

    try:
        values, files = controller_gains(args.gains, args.tuned)
    except GainsError as err:
        print(f'heli_fdi_eval: {err}', file=sys.stderr)
        return 2
    _GAINS.clear()
    _GAINS.update(values)
    controller = gains_text(values, files)
    print(f'heli_fdi_eval: {controller}', flush=True)
    if args.calibrate:
        sig = calibrate(batch=args.fa_loops, duration=args.fa_duration)
        print(yaml.safe_dump({'sigma': sig}, sort_keys=False), end='')
        return 0
    path = args.scenario or default_scenario()
    try:
        faults = load_faults(path)
    except (OSError, yaml.YAMLError) as err:
        print(f'heli_fdi_eval: cannot read {path}: {err}', file=sys.stderr)
        return 2
    names = args.fault or list(faults)
    unknown = [n for n in names if n not in faults]
    if unknown:
        print(f'heli_fdi_eval: unknown fault(s) {unknown}; known: {list(faults)}', file=sys.stderr)
        return 2
    t0 = time.monotonic()
    rows = []
    for ref in args.reference:
        for name in names:
            row = evaluate_fault(
                name, faults[name], ref, after=args.after, fault_time=args.fault_time
            )
            rows.append(row)
            a = row['active']
            print(
                f'{name:26s} {ref:7s} delay {_fmt(a["detection_delay"])} s  '
                f'{a["isolated"]["location"]:9s} {"+".join(a["isolated"]["axes"]):9s} '
                f'right={a["isolation_correct"]}',
                flush=True,
            )
    fa = []
    if args.fa_loops > 0:
        for ref in args.reference:
            fa.append(false_alarm_runs(ref, batch=args.fa_loops, duration=args.fa_duration))
            print(
                f'fault-free {ref}: {fa[-1]["alarms"]} alarms in {fa[-1]["duration_s"]:.0f} s',
                flush=True,
            )
    h = float(build_fdi().h)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seconds = time.monotonic() - t0
    (out / 'fdi_eval.md').write_text(markdown(rows, fa, h, seconds, controller))
    (out / 'fdi_eval.json').write_text(
        json.dumps(
            {
                'threshold': h,
                'controller': {'text': controller, 'values': values, 'files': files},
                'cases': rows,
                'false_alarms': fa,
                'summary': summary(rows, fa),
                'seconds': seconds,
            },
            indent=1,
            default=float,
        )
    )
    print(f'wrote {out / "fdi_eval.md"} and {out / "fdi_eval.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
