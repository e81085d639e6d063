"""Benchmark of the tuning engine: candidates per second, Dask against the process pool, scaling.

Sections (plant, gains, faults and envelope from the config files, as heli_tune runs them):

  candidates  one candidate on the default envelope (heli_tune/config/tune.yaml: 16 plants x 7
              faults x 2 delays = 224 runs of 50 s) in this process, then ``--candidates``
              candidates on a LocalCluster of ``--workers`` workers: candidates per second
  study       the default Monte-Carlo study (heli_montecarlo without sweeps: ``--runs`` plants x
              5 laws x 7 faults) with ``--workers`` workers, on the forked process pool (the
              engine before Dask) and on a Dask LocalCluster, in the same run; checks that the
              two results are identical
  scaling     wall time of one law's seven faults against runs (``--scale-runs``) and workers
              (1 = this process, 2 = LocalCluster; the laws' batches as units)

Usage:  source ./env.sh && nice -n 19 python benchmarks/bench_tune.py [--runs 1000] [--workers 2]
        [--candidates 6] [--sections candidates,study,scaling] [--scale-runs 100,200,400]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np


def _machine() -> str:
    return (
        f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores, '
        f'loadavg {" ".join(open("/proc/loadavg").read().split()[:3])}'
    )


def candidates(workers: int, n: int) -> None:
    from heli_campaign.engine import open_engine
    from heli_robustness.inputs import load_setup
    from heli_tune.envelope import build_envelope
    from heli_tune.search import _score_unit, load_settings

    cfg = load_settings()
    env = build_envelope(load_setup(cfg['scenario']), cfg)
    runs = 2 * env.runs * len(env.faults)
    t0 = time.perf_counter()
    _score_unit(env, 'super_twisting', {})  # the first one compiles the batch loop
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    one = _score_unit(env, 'super_twisting', {})
    t1 = time.perf_counter() - t0
    print(
        f'candidates: one candidate ({runs} runs of {env.duration:g} s) in this process: '
        f'{t1:.2f} s '
        f'({1 / t1:.3f} candidates/s, {runs * env.duration / t1:.0f} plant-seconds/s; '
        f'the first one, which compiles the loop: {cold:.2f} s)'
    )
    laws = ['reaching_law', 'super_twisting', 'boundary_layer', 'pid', 'paper_super_twisting']
    with open_engine(workers) as eng:
        eng.map(_score_unit, [(env, laws[i % len(laws)], {}) for i in range(eng.workers)])
        t0 = time.perf_counter()
        out = eng.map(_score_unit, [(env, laws[i % len(laws)], {}) for i in range(n)])
        tw = time.perf_counter() - t0
    same = out[1]['objective'] == one['objective']
    print(
        f'candidates: {n} candidates on {eng.kind} x {eng.workers}: {tw:.2f} s '
        f'({n / tw:.3f} candidates/s; '
        f"incl. cluster start-up and the workers' first candidates: no); same score as in "
        f'this process: {same}'
    )


def _study_cfg(runs: int, laws=None, faults=None):
    from heli_robustness.inputs import load_config

    cfg = load_config()
    cfg['study.runs'] = runs
    if laws:
        cfg['study.laws'] = laws
    if faults:
        cfg['study.faults'] = faults
    return cfg


def study(runs: int, workers: int, engines=('pool', 'dask')) -> None:
    from heli_robustness.inputs import load_setup
    from heli_robustness.montecarlo import run_montecarlo
    from heli_robustness.parallel import run_parallel

    cfg = _study_cfg(runs)
    setup = load_setup(cfg['scenario'])
    results, times = {}, {}
    for engine in engines:
        t0 = time.perf_counter()
        results[engine] = run_parallel(run_montecarlo, setup, cfg, workers, engine=engine)
        times[engine] = time.perf_counter() - t0
        print(
            f'study: {runs} plants x {len(cfg["study.laws"])} laws x '
            f'{len(cfg["study.faults"])} faults, '
            f'{engine} x {workers}: {times[engine]:.1f} s',
            flush=True,
        )
    a, b = results['pool'], results['dask']
    same = (
        all(
            np.array_equal(a['runs'][law][f][k], b['runs'][law][f][k])
            for law in a['runs']
            for f in a['runs'][law]
            for k in a['runs'][law][f]
        )
        and a['cells'] == b['cells']
    )
    print(
        f'study: dask / pool wall time = {times["dask"] / times["pool"]:.3f}; '
        f'identical results: {same}'
    )


def scaling(runs_list: list[int], workers_list: list[int]) -> None:
    from heli_robustness.inputs import load_setup
    from heli_robustness.montecarlo import run_montecarlo
    from heli_robustness.parallel import run_parallel

    for runs in runs_list:
        for w in workers_list:
            cfg = _study_cfg(runs, laws=['super_twisting', 'reaching_law'])
            cfg['study.max_batch_runs'] = runs * 4  # two batches per law: 4 units
            setup = load_setup(cfg['scenario'])
            t0 = time.perf_counter()
            run_parallel(run_montecarlo, setup, cfg, w)
            dt = time.perf_counter() - t0
            total = runs * 2 * len(cfg['study.faults'])
            print(
                f'scaling: {total} runs (2 laws x 7 faults x {runs}) on {w} worker(s): {dt:.1f} s '
                f'({total * 50 / dt:.0f} plant-seconds/s)',
                flush=True,
            )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--runs', type=int, default=1000)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--candidates', type=int, default=6)
    p.add_argument('--sections', default='candidates,study,scaling')
    p.add_argument('--scale-runs', default='100,200,400')
    p.add_argument(
        '--engines', default='pool,dask', help='order of the study section (e.g. dask,pool)'
    )
    p.add_argument('--scale-workers', default='1,2')
    a = p.parse_args()
    print(
        f'# bench_tune on {_machine()}; {time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}',
        flush=True,
    )
    sections = a.sections.split(',')
    if 'candidates' in sections:
        candidates(a.workers, a.candidates)
    if 'study' in sections:
        study(a.runs, a.workers, a.engines.split(','))
    if 'scaling' in sections:
        scaling(
            [int(x) for x in a.scale_runs.split(',')], [int(x) for x in a.scale_workers.split(',')]
        )
    print(f'# done; loadavg {" ".join(open("/proc/loadavg").read().split()[:3])}')


if __name__ == '__main__':
    main()
