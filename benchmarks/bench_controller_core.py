"""Benchmark of the controller core's per-sample cost (issue 22): microseconds per call of
``ControllerCore.update(t, y)`` with ``y`` of shape (2,) (what the node calls per sample), of
``overflowed(out)`` and of ``state_fields(out, out.u_raw, out.u)``, per law / differentiator /
reference, median of ``--repeats`` runs of ``--steps`` samples each.

Paths (``--path``):
  fast   the one-state path on Python floats (``ControllerCore._one_state = True``, the default)
  numpy  the NumPy path the core ran before it (``_one_state = False``): "before"
  both   the two, one after the other per case (default)

On a tree without the switch (before issue 22) every path is the NumPy one; the script runs
there too, so ``before`` can also be measured on the old commit itself.

Usage:  source ./env.sh && python benchmarks/bench_controller_core.py [--repeats 7]
        [--steps 20000] [--path both] [--case super_twisting ...]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from heli_smc_controller.core import build_core, controller_defaults, overflowed, state_fields

#: the process's CPU time, not wall time: on a machine shared with other work, the time this
#: process waits for a core is left out (the medians still vary with the load: caches, clocks)
_clock = time.process_time

#: name -> parameter overrides of controller_defaults() (law super_twisting, filtered_difference,
#: step reference with the prefilter on: the defaults of config/controller.yaml)
CASES = {
    'super_twisting': {'law': 'super_twisting'},
    'reaching_law': {'law': 'reaching_law'},
    'paper_super_twisting': {'law': 'paper_super_twisting'},
    'boundary_layer': {'law': 'boundary_layer'},
    'pid': {'law': 'pid'},
    'pid_no_ff': {'law': 'pid', 'pid.gravity_ff': False},
    'st_levant2': {'law': 'super_twisting', 'differentiator.type': 'levant'},
    'st_levant1': {
        'law': 'super_twisting',
        'differentiator.type': 'levant',
        'differentiator.order': 1,
    },
    'st_step_plain': {'law': 'super_twisting', 'reference.prefilter_omega': [0.0, 0.0]},
    'st_sine': {'law': 'super_twisting', 'reference.profile': 'sine'},
    # the default period (20 s) and prefilter keep the last 4 edges (one np.exp each)
    'st_square': {'law': 'super_twisting', 'reference.profile': 'square'},
    'st_topic': {'law': 'super_twisting', 'reference.profile': 'topic'},
}


def _core(case: str, fast: bool):
    values = dict(controller_defaults())
    values.update(CASES[case])
    core = build_core(values)
    if hasattr(core, '_one_state'):
        core._one_state = fast
    return core


def run(case: str, fast: bool, steps: int) -> tuple[float, float, float]:
    """(update, overflowed, state_fields) in µs per call, one run."""
    core = _core(case, fast)
    # a slowly moving measurement (the law away from s = 0, the differentiator busy)
    ys = [np.array([0.01 + 1e-4 * (k % 97), 0.02 - 1e-4 * (k % 89)]) for k in range(steps)]
    # stamps as the node computes them (stamp_ns * 1e-9), every 5 ms: dt repeats bit for bit
    # now and then (the filtered difference forms α = exp(−ω_c dt) again only when it changes)
    ts = [(k + 1) * 5_000_000 * 1e-9 for k in range(steps)]
    core.update(0.0, ys[0])
    update = core.update
    t0 = _clock()
    for t, y in zip(ts, ys):
        update(t, y)
    t_update = (_clock() - t0) / steps * 1e6
    out = core.last
    n = steps
    t0 = _clock()
    for _ in range(n):
        overflowed(out)
    t_over = (_clock() - t0) / n * 1e6
    t0 = _clock()
    for _ in range(n):
        state_fields(out, out.u_raw, out.u)
    t_fields = (_clock() - t0) / n * 1e6
    return t_update, t_over, t_fields


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--steps', type=int, default=20000)
    ap.add_argument('--path', choices=('fast', 'numpy', 'both'), default='both')
    ap.add_argument('--case', nargs='*', choices=sorted(CASES), default=list(CASES))
    args = ap.parse_args()
    has_switch = hasattr(_core('super_twisting', True), '_one_state')
    paths = {'fast': [True], 'numpy': [False], 'both': [False, True]}[args.path]
    if not has_switch:
        paths = [False]
    print(
        f'# bench_controller_core: {platform.python_version()}, numpy {np.__version__}, '
        f'{os.cpu_count()} cpus, load {os.getloadavg()[0]:.2f}; medians of {args.repeats} runs '
        f'x {args.steps} samples; CPU us per call'
        + ('' if has_switch else ' (no one-state path in this tree: NumPy path only)')
    )
    print(f'{"case":22s} {"path":6s} {"update":>8s} {"overflowed":>11s} {"state_fields":>13s}')
    for case in args.case:
        for fast in paths:
            runs = [run(case, fast, args.steps) for _ in range(args.repeats)]
            med = [statistics.median(r[i] for r in runs) for i in range(3)]
            name = 'fast' if fast else 'numpy'
            print(f'{case:22s} {name:6s} {med[0]:8.2f} {med[1]:11.2f} {med[2]:13.2f}', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
