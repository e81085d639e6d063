"""Wall time of the whole command for one 50 s paper case: composed (default) and ``--isolated``.

Each repeat runs ``heli_experiment config/scenarios/paper.yaml --case CASE --out TMP`` (start-up,
graph discovery, 10 000 lockstep steps, recording, scoring, report and plots), interleaving the
variants so load drifts hit both alike; prints the medians and the ratio, and where the time
went in the composed run (start-up, loop, close, score + plots) from its stack log.

Usage: source ./env.sh && python benchmarks/bench_case.py [--repeats 3] [--case NAME]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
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


def run(case: str, isolated: bool, tmp: Path) -> tuple[float, dict]:
    out = tmp / f'{"iso" if isolated else "comp"}_{time.time_ns()}'
    cmd = [
        'heli_experiment',
        str(ROOT / 'config/scenarios/paper.yaml'),
        '--out',
        str(out),
        '--case',
        case,
        *(['--isolated'] if isolated else []),
    ]
    t0 = time.time()
    res = subprocess.run(cmd, capture_output=True, text=True)
    t1 = time.time()
    if res.returncode != 0:
        raise RuntimeError(res.stdout[-2000:] + res.stderr[-2000:])
    return t1 - t0, ({} if isolated else _phases(out / case, t0, t1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--case', default='sensor_additive__super_twisting')
    ap.add_argument('--variants', default='composed,isolated')
    args = ap.parse_args()
    variants = args.variants.split(',')
    walls: dict[str, list[float]] = {v: [] for v in variants}
    phases: list[dict] = []
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix='bench_case_') as d:
        for r in range(args.repeats):
            for v in variants:
                wall, ph = run(args.case, v == 'isolated', Path(d))
                walls[v].append(wall)
                if ph:
                    phases.append(ph)
                print(f'  repeat {r + 1} {v}: {wall:.1f} s', flush=True)
    load1 = os.getloadavg()[0]
    print(f'\n{args.case}, 50 s of plant time; loadavg start {load0:.2f}, end {load1:.2f}')
    print('| variant | median s | min | max | x real time |')
    print('|---|---:|---:|---:|---:|')
    for v, w in walls.items():
        med = statistics.median(w)
        print(f'| {v} | {med:.1f} | {min(w):.1f} | {max(w):.1f} | {50.0 / med:.2f} |')
    if len(walls) == 2 and all(walls.values()):
        a, b = (statistics.median(w) for w in walls.values())
        print(f'ratio {variants[1]}/{variants[0]}: {b / a:.2f}')
    if phases:
        print(
            'composed run, median seconds per phase: '
            + ', '.join(f'{k} {statistics.median(p[k] for p in phases):.1f}' for k in phases[0])
        )


if __name__ == '__main__':
    main()
