"""Benchmark of the Monte-Carlo closed loop (heli_robustness.batch.simulate_batch).

Variants (the paper's scenario: 10 000 samples at 200 Hz = 50 s from the origin, reference
[1, 2] rad, fault at 25 s; plant, substeps and encoders from heli_sim_node/config/sim.yaml,
gains from heli_smc_controller/config/controller.yaml):

  single      one run: model + law + differentiator + fault + quantisation (batch of 1)
  batch-1000  1000 perturbed plants (±20 %) in one batched closed loop: the issue's goal is
              under 10 s for one law/fault batch
  metrics     heli_score.metrics on the 1000 runs (ISE/IAE/ITSE/ITAE per axis, total variation)

Each variant runs ``--repeats`` times; the median wall time is printed (with min and max).

Usage:  source ./env.sh && python benchmarks/bench_montecarlo.py [--repeats 3] [--steps 10000]
        [--law super_twisting] [--fault actuator_multiplicative] [--runs 1000]
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.perturb import draw_plants
from heli_robustness.study import load_config, load_setup, run_metrics
from heli_smc_controller.core import build_core

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn, repeats: int) -> tuple[list[float], object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--steps', type=int, default=10000)
    ap.add_argument('--runs', type=int, default=1000)
    ap.add_argument('--law', default='super_twisting')
    ap.add_argument('--fault', default='actuator_multiplicative')
    args = ap.parse_args()
    cfg = load_config()
    setup = load_setup(str(ROOT / 'config/scenarios/paper.yaml'))
    t_end = args.steps / setup.rate_hz
    core = build_core(setup.controller, law=args.law)
    fault = setup.faults[args.fault]
    plants, _ = draw_plants(setup.plant, args.runs, float(cfg['study.spread']), int(cfg['study.seed']),
                            list(cfg['study.perturbed']))
    b_nom = np.stack([plants.b_p, plants.b_y], -1)

    def run(p, n, damp):
        g = FaultGroup(args.fault, slice(0, n), make_fault_set(fault, n, setup.v_max, damp))
        return simulate_batch(p, core, t_end=t_end, rate_hz=setup.rate_hz, substeps=setup.substeps,
                              counts_per_rev=setup.counts, groups=[g], size=n)

    rows = []
    print(f'# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average '
          f'{os.getloadavg()[0]:.1f} at start; Python {platform.python_version()}, NumPy {np.__version__}')
    print(f'# law {args.law}, fault {args.fault}, {args.steps} steps, substeps {setup.substeps}, '
          f'{args.repeats} repeats', flush=True)
    ts, _ = _timed(lambda: run(setup.plant, 1, None), args.repeats)
    rows.append(('single', 1, ts))
    print(f'single      median {statistics.median(ts):7.2f} s', flush=True)
    ts, res = _timed(lambda: run(plants, args.runs, b_nom), args.repeats)
    rows.append((f'batch-{args.runs}', args.runs, ts))
    print(f'batch-{args.runs}  median {statistics.median(ts):7.2f} s', flush=True)
    e = res.r[:, None, :] - res.theta
    ts, _ = _timed(lambda: run_metrics(res.t, e, res.u), args.repeats)
    rows.append(('metrics', args.runs, ts))
    print(f'metrics     median {statistics.median(ts):7.2f} s', flush=True)
    print(f'# load average {os.getloadavg()[0]:.1f} at the end')
    print('\n| variant | runs | median s | min s | max s | run-steps/s | × real time per run |')
    print('|---|---:|---:|---:|---:|---:|---:|')
    for name, n, ts in rows:
        med = statistics.median(ts)
        rate = n * args.steps / med
        print(f'| `{name}` | {n} | {med:.2f} | {min(ts):.2f} | {max(ts):.2f} | {rate:,.0f} | '
              f'{n * t_end / med:,.0f} |'.replace(',', ' '))


if __name__ == '__main__':
    main()
