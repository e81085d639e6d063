"""Viewers that come and go beside the realtime graph, per transport (issue 21 item 3).

For each transport (``HELI_DDS_TRANSPORT``: ``udp``, the default, UDP on loopback; ``fastdds``,
Fast DDS's own shared memory plus UDP), in a process of its own: the three nodes and heli_record
in realtime with default parameters, then the phases of ``test/reliability/churn.py`` (quiet;
viewers joining and leaving, a second recorder killed with -9, ``heli_fault list`` calls; after)
with the sim's own counters, its longest tick gap, the bag's longest ground-truth gap, the band
and every node thread's CPU share per phase.

Goals (issue 21): band held; late answers < 0.5 % of the steps while viewers churn, < 0.1 %
without; no tick gap over 15 ms from churn; no thread over its CPU budget; nothing spinning after.

Usage:  source ./env.sh && python benchmarks/bench_churn.py [--transports udp,fastdds]
        [--quiet 60] [--cycles 20] [--fault-lists 50] [--after 30] [--repeats 1]
        [--out benchmarks/out/churn.txt]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent / 'test' / 'reliability'), str(HERE.parent / 'test')]


def one_run(
    transport: str, viewers: str, quiet: float, cycles: int, lists: int, after: float
) -> dict:
    from churn import ChurnRun

    from heli_common.system.rosenv import lease_domain, ros_environment

    with lease_domain() as lease, tempfile.TemporaryDirectory(prefix='heli-churn-') as tmp:
        env = ros_environment(lease.domain_id, Path(tmp) / 'roslog')
        run = ChurnRun(env, Path(tmp), transport=transport, viewers=viewers)
        if not run.wait_settled():
            return {'error': 'the graph did not settle', 'sim': run.sim_log()[-2000:]}
        failures: list[str] = []
        run.phase('quiet', quiet)
        run.phase('churn', action=lambda: failures.extend(run.churn(cycles, lists)))
        run.phase('after', after)
        phases = run.finish()
        return {
            'transport': transport,
            'viewers': viewers,
            'phases': [
                {
                    'name': p.name,
                    'seconds': p.t1 - p.t0,
                    'steps': p.steps,
                    'seen': p.seen,
                    'late': p.late,
                    'missed': p.missed,
                    'sim_gap_ms': p.sim_gap_ms,
                    'floor_ms': p.floor_ms,
                    'bag_gap_ms': p.bag_gap_ms,
                    'worst': p.worst,
                    'cpu': p.cpu,
                    'steal': p.steal,
                    'over_budget': p.over_budget,
                    'line': p.line(),
                }
                for p in phases
            ],
            'failures': failures,
            'codes': run.codes,
            'sim_last_line': run.sim_log().strip().splitlines()[-1],
        }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--transports', default='udp,fastdds')
    ap.add_argument(
        '--viewers',
        default='same',
        help="same,rmw: viewers with the nodes' DDS set-up and/or rmw's own defaults",
    )
    ap.add_argument('--quiet', type=float, default=60.0)
    ap.add_argument('--cycles', type=int, default=20)
    ap.add_argument('--fault-lists', type=int, default=50)
    ap.add_argument('--after', type=float, default=30.0)
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--out', type=Path)
    ap.add_argument('--one', help=argparse.SUPPRESS)  # internal: one run, JSON on stdout
    args = ap.parse_args()
    if args.one:
        transport, viewers = args.one.split(':')
        res = one_run(transport, viewers, args.quiet, args.cycles, args.fault_lists, args.after)
        print('RESULT ' + json.dumps(res))
        return 0
    lines = [
        f'date: {time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}; '
        f'loadavg at start: {Path("/proc/loadavg").read_text().split()[:3]}',
        f'phases: quiet {args.quiet:g} s; churn: {args.cycles} viewers (every loop topic, 1 s '
        f'each after their first sample, every other one kill -9), a second heli_record killed '
        f'with -9, {args.fault_lists} heli_fault list in parallel; after {args.after:g} s',
    ]
    print('\n'.join(lines), flush=True)
    for rep in range(args.repeats):
        variants = [(t, v) for t in args.transports.split(',') for v in args.viewers.split(',')]
        for transport, viewers in variants:
            out = subprocess.run(
                [
                    sys.executable,
                    __file__,
                    '--one',
                    f'{transport}:{viewers}',
                    '--quiet',
                    str(args.quiet),
                    '--cycles',
                    str(args.cycles),
                    '--fault-lists',
                    str(args.fault_lists),
                    '--after',
                    str(args.after),
                ],
                capture_output=True,
                text=True,
            )
            res = next(
                (json.loads(x[7:]) for x in out.stdout.splitlines() if x.startswith('RESULT ')),
                {'error': out.stderr[-2000:]},
            )
            head = f'-- transport {transport}, viewers {viewers} (run {rep + 1})'
            if 'error' in res:
                block = [head, 'ERROR: ' + res['error'], res.get('sim', '')]
            else:
                block = [head, *[p['line'] for p in res['phases']]]
                over = [o for p in res['phases'] for o in p['over_budget']]
                block.append(f'threads over budget: {over or "none"}')
                block.append(
                    f'viewer failures: {res["failures"] or "none"}; exit codes {res["codes"]}'
                )
                block.append(f'sim: {res["sim_last_line"]}')
            print('\n'.join(block), flush=True)
            lines += block
    lines.append(f'loadavg at end: {Path("/proc/loadavg").read_text().split()[:3]}')
    if args.out:
        args.out.write_text('\n'.join(lines) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
