"""The compiled batch loop of another checkout against this one's, in one process (A/B).

Loads the other checkout's ``heli_robustness/compiled.py`` (with its own ``heli_model/model.py``
under another name, the rest of this checkout's packages shared) beside this checkout's, then
runs both on the same batch, alternating which goes first, and prints the median wall and user
CPU time of each, their ratio, and whether every output is bit for bit the same. A same-run
ratio on the shared machine: both see the same load. Scenario of ``bench_montecarlo.py``:
``--runs`` perturbed plants (±20 %), ``--steps`` samples at 200 Hz, one fault from 25 s.

Compile times are not compared here (the second compile in a process reuses numba's first
work); time them in fresh processes (``bench_montecarlo.py`` prints its ``compile`` line).

Usage:  source ./env.sh && python benchmarks/bench_compiled_ab.py --other /work/main
        [--runs 1000] [--steps 10000] [--repeats 8] [--law super_twisting]
        [--fault actuator_multiplicative]
"""

from __future__ import annotations

import argparse
import importlib.util
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from heli_robustness import compiled
from heli_robustness.batch import FaultGroup, broadcast_params, make_fault_set
from heli_robustness.perturb import draw_plants
from heli_robustness.study import load_config, load_setup
from heli_smc_controller.core import build_core

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str, path: Path, replace: tuple[str, str] | None = None):
    """The module at ``path`` as ``name`` (its source edited by ``replace`` first)."""
    src = path.read_text()
    if replace is not None:
        if replace[0] not in src:
            sys.exit(f'{path}: no {replace[0]!r} to redirect; compare by hand')
        src = src.replace(*replace)
    mod = importlib.util.module_from_spec(importlib.util.spec_from_loader(name, loader=None))
    mod.__file__ = str(path)
    sys.modules[name] = mod
    exec(compile(src, str(path), 'exec'), mod.__dict__)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--other', required=True, help='the other checkout (e.g. a worktree of main)')
    ap.add_argument('--runs', type=int, default=1000)
    ap.add_argument('--steps', type=int, default=10000)
    ap.add_argument('--repeats', type=int, default=8)
    ap.add_argument('--law', default='super_twisting')
    ap.add_argument('--fault', default='actuator_multiplicative')
    args = ap.parse_args()
    other = Path(args.other)
    _load('other_heli_model_model', other / 'heli_model/heli_model/model.py')
    loops = {
        'other': _load(
            'other_compiled',
            other / 'heli_robustness/heli_robustness/compiled.py',
            ('from heli_model import model as _m\n', 'import other_heli_model_model as _m\n'),
        ),
        'this': compiled,
    }
    cfg = load_config()
    setup = load_setup(str(ROOT / 'config/scenarios/paper.yaml'))
    plants, _ = draw_plants(
        setup.plant,
        args.runs,
        float(cfg['study.spread']),
        int(cfg['study.seed']),
        list(cfg['study.perturbed']),
    )
    damping = np.stack([plants.b_p, plants.b_y], -1)
    period_ns = int(round(1e9 / setup.rate_hz))

    def run(mod, b, p):
        core = build_core(setup.controller, law=args.law)
        fs = make_fault_set(setup.faults[args.fault], b, setup.v_max, damping[:b])
        series = tuple(np.empty((b, args.steps, 2)).transpose(1, 0, 2) for _ in range(3))
        out = mod.run(
            p,
            core,
            period_ns,
            args.steps,
            setup.substeps,
            setup.counts,
            [FaultGroup(args.fault, slice(0, b), fs)],
            np.zeros((b, 4)),
            series,
        )
        return series + tuple(out)

    for mod in loops.values():  # compile both first
        run(mod, 1, broadcast_params(setup.plant, 1))
    p0 = broadcast_params(plants, args.runs)
    wall = {name: [] for name in loops}
    cpu = {name: [] for name in loops}
    same = True
    order = list(loops)
    for rep in range(args.repeats):
        outs = {}
        for name in order if rep % 2 == 0 else order[::-1]:
            t0, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
            outs[name] = run(loops[name], args.runs, p0)
            r1 = resource.getrusage(resource.RUSAGE_SELF)
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(r1.ru_utime - r0.ru_utime)
        same &= all(
            np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind == 'f')
            for a, b in zip(outs['other'], outs['this'])
        )
        del outs
    print(f'# {args.runs} runs x {args.steps} samples, {args.law}, {args.fault}, {args.repeats} '
          f'repeats alternating; other = {other}')  # fmt: skip
    for name in loops:
        print(
            f'{name:6s} wall median {statistics.median(wall[name]):6.3f} s '
            f'(min {min(wall[name]):.3f}), user CPU median {statistics.median(cpu[name]):6.3f} s '
            f'(min {min(cpu[name]):.3f})'
        )
    print(
        f'this/other, ratio of medians: wall '
        f'{statistics.median(wall["this"]) / statistics.median(wall["other"]):.3f}, user CPU '
        f'{statistics.median(cpu["this"]) / statistics.median(cpu["other"]):.3f}; outputs bit '
        f'for bit the same: {same}'
    )


if __name__ == '__main__':
    main()
