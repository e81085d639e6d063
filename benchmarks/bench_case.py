"""Wall time of the whole command for one 50 s paper case: composed (default) and ``--isolated``.

Each repeat runs ``heli_experiment config/scenarios/paper.yaml --case CASE --out TMP`` (start-up,
graph discovery, 10 000 lockstep steps, recording, scoring, report and plots), interleaving the
variants so load drifts hit both alike; prints the medians and the ratio, and where the time
went in the composed run: start-up (command start to the sim unpaused), loop, and the rest (the
stack's exit, scoring, figures, report) from its stack log; then, measured on their own on the
run's bag in this process, what scoring (reading the bag, the metrics) and the case's figures
cost, and the command's imports (``python -c 'import heli_experiment.cli'``, a process of its
own). Variants: ``composed`` (default: one heli_stack, intra-process delivery), ``dds`` (one
heli_stack, every message through DDS: ``HELI_INTRA_PROCESS=off``), ``isolated``.

Usage: source ./env.sh && python benchmarks/bench_case.py [--repeats 3] [--case NAME]
       [--variants composed,dds,isolated]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_STAMP = re.compile(r'\[(\d+\.\d+)\] \[(\w+)\]: (.*)')


def _phases(case_dir: Path, t_start: float, t_end: float) -> dict[str, float]:
    """Seconds of start-up, loop and the rest, from the stack log's wall stamps."""
    marks = {}
    for line in (case_dir / 'logs' / 'heli_stack.log').read_text().splitlines():
        m = _STAMP.search(line)
        if not m:
            continue
        t, _node, text = float(m.group(1)), m.group(2), m.group(3)
        if 'paused = False' in text:
            marks['unpaused'] = t
        elif 'stop time reached' in text:
            marks['stopped'] = t
    if len(marks) < 2:
        return {}
    return {
        'start-up': marks['unpaused'] - t_start,
        'loop': marks['stopped'] - marks['unpaused'],
        'close, score, report, plots': t_end - marks['stopped'],
    }


def run(case: str, variant: str, tmp: Path) -> tuple[float, dict, Path]:
    isolated = variant == 'isolated'
    out = tmp / f'{variant}_{time.time_ns()}'
    cmd = [
        'heli_experiment',
        str(ROOT / 'config/scenarios/paper.yaml'),
        '--out',
        str(out),
        '--case',
        case,
        *(['--isolated'] if isolated else []),
    ]
    env = dict(os.environ)
    if variant == 'dds':
        env['HELI_INTRA_PROCESS'] = 'off'
    t0 = time.time()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    t1 = time.time()
    if res.returncode != 0:
        raise RuntimeError(res.stdout[-2000:] + res.stderr[-2000:])
    return t1 - t0, ({} if isolated else _phases(out / case, t0, t1)), out / case


def score_and_plot(case_dir: Path, tmp: Path) -> dict[str, float]:
    """Seconds to read and score ``case_dir/bag``, and to draw its figures (warm: the imports
    are a suite's once, measured apart)."""
    from heli_score.bagio import read_run
    from heli_score.plots import plot_run
    from heli_score.score import score_run

    t0 = time.perf_counter()
    run_data = read_run(case_dir / 'bag')
    score_run(run_data, case_dir.name)
    t1 = time.perf_counter()
    plot_run(run_data, tmp / 'plots', case_dir.name)
    t2 = time.perf_counter()
    return {'read + score': t1 - t0, 'figures': t2 - t1}


def import_time() -> float:
    """Seconds for a fresh interpreter to import the command's modules (its start-up)."""
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, '-c', 'import heli_experiment.cli, heli_experiment.runner'], check=True
    )
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--case', default='sensor_additive__super_twisting')
    ap.add_argument('--variants', default='composed,dds,isolated')
    args = ap.parse_args()
    variants = args.variants.split(',')
    walls: dict[str, list[float]] = {v: [] for v in variants}
    phases: dict[str, list[dict]] = {v: [] for v in variants}
    apart: list[dict] = []
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix='bench_case_') as d:
        for r in range(args.repeats):
            for v in variants:
                wall, ph, case_dir = run(args.case, v, Path(d))
                walls[v].append(wall)
                if ph:
                    phases[v].append(ph)
                if v == variants[0]:
                    if r == 0:
                        score_and_plot(case_dir, Path(d))  # warm-up: imports, fonts
                    apart.append({**score_and_plot(case_dir, Path(d)), 'imports': import_time()})
                print(f'  repeat {r + 1} {v}: {wall:.1f} s', flush=True)
    load1 = os.getloadavg()[0]
    print(f'\n{args.case}, 50 s of plant time; loadavg start {load0:.2f}, end {load1:.2f}')
    print('| variant | median s | min | max | x real time |')
    print('|---|---:|---:|---:|---:|')
    for v, w in walls.items():
        med = statistics.median(w)
        print(f'| {v} | {med:.1f} | {min(w):.1f} | {max(w):.1f} | {50.0 / med:.2f} |')
    first = statistics.median(walls[variants[0]])
    for v in variants[1:]:
        print(f'ratio {v}/{variants[0]}: {statistics.median(walls[v]) / first:.2f}')
    for v, ph in phases.items():
        if ph:
            print(
                f'{v} run, median seconds per phase: '
                + ', '.join(f'{k} {statistics.median(p[k] for p in ph):.2f}' for k in ph[0])
            )
    if apart:
        print(
            f'measured apart on the {variants[0]} bags, median seconds: '
            + ', '.join(f'{k} {statistics.median(a[k] for a in apart):.2f}' for k in apart[0])
        )


if __name__ == '__main__':
    main()
