"""CPU of the three nodes against a bare rclpy chain carrying the same traffic (issue 21 item 5).

Alternating phases in one run, each on a leased ROS domain of its own:

  graph  heli_sim_node, heli_fault_injector, heli_smc_controller (realtime, default
         parameters) and heli_record, as the README starts them
  bare   benchmarks/bare_traffic.py sim, relay, ctrl (the graph's eight topics a period,
         pre-serialized, EventsExecutor, the same threads at realtime priority) and its raw
         recorder

Each phase waits ``--warmup`` s, then reads every process's CPU time (/proc/<pid>/stat) over
``--seconds`` s. Printed per round and as medians over ``--rounds``: % of one core of each
process, the three loop processes together, and the ratio graph / bare of those sums.
Goal (issue 21): the three nodes within 1.25x of the bare chain.

Usage:  source ./env.sh && python benchmarks/bench_cpu.py [--rounds 3] [--seconds 60]
        [--warmup 10] [--out benchmarks/out/cpu.txt]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from heli_common.system.procs import NodeProcess
from heli_common.system.rosenv import lease_domain, ros_environment

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / 'test'))
TCK = os.sysconf('SC_CLK_TCK')


def _cpu(pid: int) -> float:
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    return (int(fields[11]) + int(fields[12])) / TCK


def phase(kind: str, seconds: float, warmup: float, tmp: Path) -> dict[str, float]:
    """% of one core per process over the window."""
    from graphwatch import StealWindow  # test/'s: the steal share the tests judge by

    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp / f'{kind}-log')
        if kind == 'graph':
            names = ['sim', 'injector', 'controller', 'recorder']
            procs = [
                NodeProcess(exe, env=env, log_path=tmp / f'{exe}.log')
                for exe in ('heli_sim_node', 'heli_fault_injector', 'heli_smc_controller')
            ]
            procs.append(
                NodeProcess(
                    'heli_record',
                    ['-o', str(tmp / f'bag-{time.monotonic_ns()}')],
                    env=env,
                    log_path=tmp / 'rec.log',
                )
            )
        else:
            names = ['sim', 'relay', 'ctrl', 'recorder']
            script = str(HERE / 'bare_traffic.py')
            procs = [
                NodeProcess(
                    sys.executable,
                    [script, role],
                    env=env,
                    log_path=tmp / f'bare-{role}.log',
                    hold_signals=True,
                )
                for role in ('sim', 'relay', 'ctrl', 'rec')
            ]
        try:
            time.sleep(warmup)
            c0 = [_cpu(p.pid) for p in procs]
            steal_w, t0 = StealWindow(), time.monotonic()
            time.sleep(seconds)
            dt = time.monotonic() - t0
            c1 = [_cpu(p.pid) for p in procs]
            steal = steal_w.share()
        finally:
            for p in procs:
                p.stop()
        shares = {n: 100 * (b - a) / dt for n, a, b in zip(names, c0, c1)}
        shares['loop'] = sum(shares[n] for n in names[:3])
        shares['steal'] = 100 * steal
        return shares


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--warmup', type=float, default=10.0)
    ap.add_argument('--out', type=Path)
    args = ap.parse_args()
    lines = [
        f'date: {time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}; loadavg '
        f'{Path("/proc/loadavg").read_text().split()[:3]}; {args.rounds} rounds of '
        f'{args.seconds:g} s per phase after {args.warmup:g} s'
    ]
    print(lines[0], flush=True)
    ratios, graphs, bares = [], [], []
    with tempfile.TemporaryDirectory(prefix='heli-cpu-') as tmp:
        for r in range(args.rounds):
            g = phase('graph', args.seconds, args.warmup, Path(tmp))
            b = phase('bare', args.seconds, args.warmup, Path(tmp))
            graphs.append(g)
            bares.append(b)
            ratios.append(g['loop'] / b['loop'])
            for kind, res in (('graph', g), ('bare', b)):
                line = f'round {r + 1} {kind:>5}: ' + ', '.join(
                    f'{k} {v:.1f}' for k, v in res.items()
                )
                print(line, flush=True)
                lines.append(line)
    med = statistics.median
    summary = [
        f'median % of one core: graph loop {med(x["loop"] for x in graphs):.1f} (sim '
        f'{med(x["sim"] for x in graphs):.1f}, injector {med(x["injector"] for x in graphs):.1f},'
        f' controller {med(x["controller"] for x in graphs):.1f}; heli_record '
        f'{med(x["recorder"] for x in graphs):.1f}); bare loop {med(x["loop"] for x in bares):.1f}'
        f' (raw recorder {med(x["recorder"] for x in bares):.1f})',
        'ratio graph / bare (three loop processes), per round: '
        + ', '.join(f'{x:.2f}' for x in ratios)
        + f'; median {med(ratios):.2f} (goal <= 1.25)',
    ]
    print('\n'.join(summary))
    if args.out:
        args.out.write_text('\n'.join(lines + summary) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
