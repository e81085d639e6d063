"""Benchmark of the Monte-Carlo closed loop (heli_robustness.batch.simulate_batch).

Variants (the paper's scenario: 10 000 samples at 200 Hz = 50 s from the origin, reference
[1, 2] rad, fault at 25 s; plant, substeps and encoders from heli_sim_node/config/sim.yaml,
gains from heli_smc_controller/config/controller.yaml):

  update      the nodes' per-message path, one run: ControllerCore.update on shape (2,) and
              heli_model.plant.Plant.step, ``--steps`` samples; CPU microseconds per call
  single      one run: model + law + differentiator + fault + quantisation (batch of 1), the
              NumPy loop (``loop='numpy'``)
  batch-1000  1000 perturbed plants (±20 %) in one batched closed loop, the NumPy loop
  single-compiled, batch-1000-compiled  the same with the compiled loop
              (``loop='compiled'``, heli_robustness.compiled; compiled once before timing, the
              compile time printed); the largest difference from the NumPy loop is printed
  batch-1000-jobs2  the batch split over 2 processes (``simulate_batch(jobs=2)``: 2 x 500 rows,
              forked, the compiled loop; identical results)
  metrics     heli_score.metrics on the 1000 runs (ISE/IAE/ITSE/ITAE per axis, total variation)

Each variant runs ``--repeats`` times; the median wall time is printed (with min and max), and
the CPU time of this process (``time.process_time``: less sensitive to other load, but it does
not count the forked workers of the jobs variant).

Usage:  source ./env.sh && python benchmarks/bench_montecarlo.py [--repeats 3] [--steps 10000]
        [--law super_twisting] [--fault actuator_multiplicative] [--runs 1000] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import time
from pathlib import Path

import numpy as np

# the compile line times a compile, not a load of the machine code from the cache
os.environ.setdefault('HELI_NUMBA_CACHE', 'off')

from heli_model.plant import Plant
from heli_robustness import compiled
from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.inputs import load_config, load_setup
from heli_robustness.perturb import draw_plants
from heli_robustness.scoring import run_metrics
from heli_smc_controller.core import build_core

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn, repeats: int) -> tuple[list[float], object, list[tuple[float, float]]]:
    """Wall times, the last result, and this process's (user, system) CPU seconds per repeat
    (system time is mostly the kernel zeroing the pages of new result arrays)."""
    times, cpu, out = [], [], None
    for _ in range(repeats):
        t0, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
        out = fn()
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        times.append(time.perf_counter() - t0)
        cpu.append((r1.ru_utime - r0.ru_utime, r1.ru_stime - r0.ru_stime))
    return times, out, cpu


def _node_path(setup, law: str, steps: int) -> tuple[float, float]:
    """CPU seconds per ControllerCore.update and per Plant.step call of one run (the nodes' path;
    CPU time: a per-call wall clock on this shared machine mostly measures the other users)."""
    plant = Plant(
        setup.plant,
        rate_hz=setup.rate_hz,
        substeps=setup.substeps,
        counts_per_rev=[int(c) for c in setup.counts],
    )
    core = build_core(setup.controller, law=law)
    clock = time.process_time
    t_core = t_plant = 0.0
    for k in range(steps):
        y = plant.reading()
        t0 = clock()
        out = core.update(k / setup.rate_hz, y)
        t1 = clock()
        plant.step(out.u)
        t_plant += clock() - t1
        t_core += t1 - t0
    return t_core / steps, t_plant / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--steps', type=int, default=10000)
    ap.add_argument('--runs', type=int, default=1000)
    ap.add_argument('--law', default='super_twisting')
    ap.add_argument('--fault', default='actuator_multiplicative')
    ap.add_argument(
        '--jobs', type=int, default=2, help='processes of the split variant (1: skip it)'
    )
    args = ap.parse_args()
    cfg = load_config()
    setup = load_setup(str(ROOT / 'config/scenarios/paper.yaml'))
    t_end = args.steps / setup.rate_hz
    core = build_core(setup.controller, law=args.law)
    fault = setup.faults[args.fault]
    plants, _ = draw_plants(
        setup.plant,
        args.runs,
        float(cfg['study.spread']),
        int(cfg['study.seed']),
        list(cfg['study.perturbed']),
    )
    b_nom = np.stack([plants.b_p, plants.b_y], -1)

    def run(p, n, damp, jobs=1, loop='numpy'):
        g = FaultGroup(args.fault, slice(0, n), make_fault_set(fault, n, setup.v_max, damp))
        kw = {'jobs': jobs} if jobs > 1 else {}  # (the code before the split had no jobs)
        kw['loop'] = loop
        return simulate_batch(
            p,
            core,
            t_end=t_end,
            rate_hz=setup.rate_hz,
            substeps=setup.substeps,
            counts_per_rev=setup.counts,
            groups=[g],
            size=n,
            **kw,
        )

    rows = []
    print(
        f'# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average '
        f'{os.getloadavg()[0]:.1f} at start; Python {platform.python_version()}, '
        f'NumPy {np.__version__}'
    )
    print(
        f'# law {args.law}, fault {args.fault}, {args.steps} steps, substeps {setup.substeps}, '
        f'{args.repeats} repeats',
        flush=True,
    )
    per_call = [_node_path(setup, args.law, args.steps) for _ in range(args.repeats)]
    upd = statistics.median(c for c, _ in per_call) * 1e6
    stp = statistics.median(p for _, p in per_call) * 1e6
    print(
        f'update      ControllerCore.update {upd:.1f} us/call, Plant.step {stp:.1f} us/call '
        f'(CPU time, median of {args.repeats} runs of {args.steps} samples)',
        flush=True,
    )
    ts, _, cpu = _timed(lambda: run(setup.plant, 1, None), args.repeats)
    rows.append(('single', 1, ts, cpu))
    print(f'single      median {statistics.median(ts):7.2f} s', flush=True)
    ts, res, cpu = _timed(lambda: run(plants, args.runs, b_nom), args.repeats)
    rows.append((f'batch-{args.runs}', args.runs, ts, cpu))
    print(f'batch-{args.runs}  median {statistics.median(ts):7.2f} s', flush=True)
    res_c = None
    if compiled.supported(build_core(setup.controller, law=args.law), []) is None:
        c0 = time.process_time()
        run(setup.plant, 1, None, loop='compiled')  # compiles the loop
        print(f'compile     {time.process_time() - c0:7.2f} s CPU (once per process)')
        ts, _, cpu = _timed(lambda: run(setup.plant, 1, None, loop='compiled'), args.repeats)
        rows.append(('single-compiled', 1, ts, cpu))
        print(f'single-compiled  median {statistics.median(ts):7.2f} s', flush=True)
        ts, res_c, cpu = _timed(
            lambda: run(plants, args.runs, b_nom, loop='compiled'), args.repeats
        )
        rows.append((f'batch-{args.runs}-compiled', args.runs, ts, cpu))
        worst = max(
            float(np.nanmax(np.abs(getattr(res, f) - getattr(res_c, f))))
            for f in ('theta', 'y', 'u', 'x_end')
        )
        same = all(np.array_equal(getattr(res, f), getattr(res_c, f)) for f in res._fields)
        print(
            f'batch-{args.runs}-compiled  median {statistics.median(ts):7.2f} s (largest '
            f'difference from the NumPy loop {worst:.3g}; bit for bit: {same})',
            flush=True,
        )
    if args.jobs > 1:
        ts, res2, cpu = _timed(
            lambda: run(plants, args.runs, b_nom, args.jobs, loop='auto'), args.repeats
        )
        res = res if res_c is None else res_c  # the split runs the compiled loop too
        rows.append((f'batch-{args.runs}-jobs{args.jobs}', args.runs, ts, cpu))
        same = all(np.array_equal(getattr(res, f), getattr(res2, f)) for f in res._fields)
        print(
            f'batch-{args.runs}-jobs{args.jobs}  median {statistics.median(ts):7.2f} s '
            f'(results identical to one process: {same})',
            flush=True,
        )
    e = res.r[:, None, :] - res.theta
    ts, _, cpu = _timed(lambda: run_metrics(res.t, e, res.u), args.repeats)
    rows.append(('metrics', args.runs, ts, cpu))
    print(f'metrics     median {statistics.median(ts):7.2f} s', flush=True)
    print(f'# load average {os.getloadavg()[0]:.1f} at the end')
    print(
        '\n| variant | runs | median s | min s | max s | CPU s, user + system (this process) '
        '| run-steps/s | × real time (all runs) |'
    )
    print('|---|---:|---:|---:|---:|---:|---:|---:|')
    for name, n, ts, cpu in rows:
        med = statistics.median(ts)
        rate = n * args.steps / med
        print(
            f'| `{name}` | {n} | {med:.2f} | {min(ts):.2f} | {max(ts):.2f} | '
            f'{statistics.median(u + y for u, y in cpu):.2f} '
            f'({statistics.median(u for u, _ in cpu):.2f} + '
            f'{statistics.median(y for _, y in cpu):.2f}) | '
            f'{rate:,.0f} | {n * t_end / med:,.0f} |'.replace(',', ' ')
        )
    print(
        f'\nControllerCore.update {upd:.1f} us per call, Plant.step {stp:.1f} us per call '
        f'(CPU time, one run, {args.law})'
    )


if __name__ == '__main__':
    main()
