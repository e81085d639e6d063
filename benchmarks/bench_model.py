"""Benchmark of the pure plant model: steps per second for one 10 000-step scenario.

The scenario is the paper's run length (10 000 samples at 200 Hz = 50 s of plant time) from the
origin with the voltages that hold θ = 1 rad plus a small square-wave perturbation, manufacturer's
parameters from ``heli_sim_node/config/sim.yaml``. Each variant runs ``--repeats`` times; the
median wall time is reported.

Variants:
  plant       heli_model.plant.Plant.step, default substeps (what the node does per sample)
  rk4-scalar  model.rk4_step on one state (pure-Python fast path), same substeps
  rk4-numpy   model.rk4_step on a batch of one state (the vectorised NumPy path)
  batch-1000  model.rk4_step on 1000 states at once (Monte-Carlo throughput, state-steps/s)

Usage:  source ./env.sh && python benchmarks/bench_model.py [--repeats 5] [--steps 10000]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from heli_common.contract.params import load_params_file
from heli_model import model
from heli_model.plant import Plant, plant_params

ROOT = Path(__file__).resolve().parents[1]


def scenario_voltages(p, steps: int) -> np.ndarray:
    """(steps, 2) voltages: hold θ = 1 rad, ±0.5 V square wave every 2 s on both motors."""
    u0 = model.equilibrium_voltages(p, 1.0)
    k = np.arange(steps)
    sq = np.where((k // 400) % 2 == 0, 0.5, -0.5)
    return u0 + sq[:, None]


def run_plant(p, u, substeps):
    plant = Plant(p, rate_hz=200.0, substeps=substeps, x0=[1.0, 0.0, 0.0, 0.0])
    for uk in u:
        plant.step(uk)
    return plant.x


def run_rk4(p, u, substeps, batch=None):
    x = np.array([1.0, 0.0, 0.0, 0.0])
    if batch is not None:
        x = np.tile(x, (batch, 1))
    for uk in u:
        uu = uk if batch is None else np.broadcast_to(uk, (batch, 2))
        x = model.rk4_step(p, x, uu, 0.005, substeps=substeps)
    return x


def timed(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), max(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--steps', type=int, default=10_000)
    args = ap.parse_args()
    values = load_params_file(ROOT / 'heli_sim_node' / 'config' / 'sim.yaml', 'heli_sim_node')
    p = plant_params(values)
    substeps = int(values['substeps'])
    u = scenario_voltages(p, args.steps)
    print(
        f'machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, '
        f'Python {platform.python_version()}, NumPy {np.__version__}, {platform.platform()}'
    )
    print(
        f'scenario: {args.steps} steps at 200 Hz, {substeps} RK4 substeps/step, '
        f'median of {args.repeats} runs'
    )
    variants = {
        'plant': lambda: run_plant(p, u, substeps),
        'rk4-scalar': lambda: run_rk4(p, u, substeps),
        'rk4-numpy': lambda: run_rk4(p, u, substeps, batch=1),
        'batch-1000': lambda: run_rk4(p, u[: args.steps // 10], substeps, batch=1000),
    }
    print(
        f'{"variant":<12} {"median s":>9} {"min s":>8} {"max s":>8} {"steps/s":>12} '
        f'{"x realtime":>10}'
    )
    for name, fn in variants.items():
        med, lo, hi = timed(fn, args.repeats)
        steps = args.steps // 10 * 1000 if name == 'batch-1000' else args.steps
        rate = steps / med
        print(f'{name:<12} {med:9.3f} {lo:8.3f} {hi:8.3f} {rate:12.0f} {rate / 200.0:10.1f}')
    print('(batch-1000: state-steps/s over 1000 states x steps/10 steps)')


if __name__ == '__main__':
    main()
