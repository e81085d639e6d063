"""heli_montecarlo --out DIR: Monte-Carlo robustness study and fault-magnitude sweeps (no ROS).

For each law and fault of the scenario file, N closed loops on plants drawn within ±p % of
nominal (one batched NumPy closed loop per batch of runs), then the largest magnitude of each
fault each law tolerates on the nominal plant. Writes DIR/report.md, DIR/report.json,
DIR/runs.npz and DIR/plots/*.png. Defaults: heli_robustness/config/robustness.yaml.
"""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ['main']


def _parser(cfg: dict) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='heli_montecarlo',
        description=__doc__.split('\n\n')[0],
        epilog='example: heli_montecarlo --out runs/robustness --runs 200 --laws super_twisting '
        'reaching_law --faults none actuator_additive',
    )
    p.add_argument('--out', default=cfg['out'], help=f'output folder (default {cfg["out"]})')
    p.add_argument(
        '--config',
        help='a params file (heli_montecarlo: ros__parameters: ...) overriding the defaults',
    )
    p.add_argument('--scenario', help=f'scenario file with the faults (default {cfg["scenario"]})')
    p.add_argument(
        '--gains',
        nargs='+',
        metavar='FILE',
        help='params files of heli_smc_controller, as the controller reads them (e.g. '
        'config/gains/reaching_law.yaml): a file that sets `law` gives that law its gains, one '
        'without `law` every law; default: controller.yaml',
    )
    p.add_argument(
        '--tuned',
        action='store_true',
        help="every law at its committed tuned gains (config/gains/<law>.yaml, make tune's "
        'overlays); laws without one keep controller.yaml',
    )
    p.add_argument(
        '--delay',
        type=int,
        help='apply every command this many samples late (default '
        f'{cfg.get("study.delay", 0)}; the delay margin of the laws)',
    )
    p.add_argument(
        '--runs',
        type=int,
        help=f'perturbed plants per law and fault (default {cfg["study.runs"]})',
    )
    p.add_argument(
        '--spread',
        type=float,
        help=f'relative half-width p of the draw (default {cfg["study.spread"]})',
    )
    p.add_argument('--seed', type=int, help=f'seed of the draw (default {cfg["study.seed"]})')
    p.add_argument('--laws', nargs='+', help='laws (default: ' + ' '.join(cfg['study.laws']) + ')')
    p.add_argument(
        '--faults',
        nargs='+',
        help='fault names of the scenario (default: ' + ' '.join(cfg['study.faults']) + ')',
    )
    p.add_argument(
        '--duration', type=float, help=f'plant time per run, s (default {cfg["study.duration"]})'
    )
    p.add_argument(
        '--bound', type=float, help=f'tracking bound, rad (default {cfg["criterion.bound"]})'
    )
    p.add_argument(
        '--window-start',
        type=float,
        help=f'start of the check window, s (default {cfg["criterion.window_start"]})',
    )
    p.add_argument(
        '--sweep-points',
        type=int,
        help=f'grid points per sweep round (default {cfg["sweep.points"]})',
    )
    p.add_argument('--no-sweep', action='store_true', help='skip the fault-magnitude sweeps')
    p.add_argument('--no-montecarlo', action='store_true', help='only the sweeps')
    p.add_argument('--no-plots', action='store_true', help='no PNG figures')
    p.add_argument(
        '--jobs',
        type=int,
        help=f'worker processes (default {cfg["study.jobs"]}), each running one '
        "Monte-Carlo batch or one law's sweeps at a time, on a local Dask cluster; results are "
        'identical for any value (1: everything in this process)',
    )
    p.add_argument(
        '--scheduler',
        metavar='ADDRESS',
        help='an existing Dask scheduler (tcp://HOST:8786) whose workers run the batches '
        'instead of a local cluster (see the README: dask scheduler / dask worker)',
    )
    p.add_argument(
        '--engine',
        choices=('dask', 'pool'),
        default='dask',
        help='dask (default): dask.distributed; pool: the forked process pool of before '
        '(benchmarks); same results',
    )
    return p


def main(argv=None) -> int:
    from heli_common.system.shutdown import interrupt_on_stop

    interrupt_on_stop()  # Ctrl-C, kill -INT and SIGTERM stop it, even as a background job
    from heli_robustness.inputs import load_config

    try:
        cfg = load_config()
    except (OSError, ValueError) as err:
        print(f'heli_montecarlo: {err}', file=sys.stderr)
        return 2
    args = _parser(cfg).parse_args(argv)
    try:
        if args.config:
            from heli_robustness.gains import require_section

            require_section(
                args.config,
                'heli_montecarlo',
                'a controller params file goes with --gains FILE (or --tuned)',
            )
            cfg = load_config(args.config)
        for key, val in (
            ('study.runs', args.runs),
            ('study.spread', args.spread),
            ('study.seed', args.seed),
            ('study.laws', args.laws),
            ('study.faults', args.faults),
            ('study.duration', args.duration),
            ('criterion.bound', args.bound),
            ('criterion.window_start', args.window_start),
            ('sweep.points', args.sweep_points),
            ('scenario', args.scenario),
            ('study.jobs', args.jobs),
            ('study.delay', args.delay),
        ):
            if val is not None:
                cfg[key] = val
        _check(cfg)
        from heli_robustness.inputs import load_setup
        from heli_robustness.montecarlo import run_montecarlo
        from heli_robustness.parallel import run_parallel
        from heli_robustness.report import write_outputs
        from heli_robustness.sweeps import run_sweeps
        from heli_smc_controller.laws import LAWS

        bad = [l for l in cfg['study.laws'] if l not in LAWS]
        if bad:
            raise ValueError(f'unknown laws {bad} (one of {", ".join(LAWS)})')
        setup = load_setup(cfg['scenario'])
        if args.gains or args.tuned:
            from heli_robustness.gains import gains_by_law, tuned_files

            files = list(args.gains or [])
            if args.tuned:
                files = tuned_files(cfg['study.laws']) + files
            found = gains_by_law(files, cfg['study.laws'], setup.controller, strict=not args.tuned)
            if args.tuned and args.gains:  # an explicit file for a law outside --laws
                gains_by_law(args.gains, cfg['study.laws'], setup.controller)
            setup.gains = {law: g['values'] for law, g in found.items()}
            setup.gains_files = {law: g['files'] for law, g in found.items()}
    except (OSError, ValueError, KeyError) as err:
        print(f'heli_montecarlo: {err}', file=sys.stderr)
        return 2

    def progress(msg: str) -> None:
        print(msg, flush=True)

    from heli_campaign.engine import EngineError

    where = {'scheduler': args.scheduler, 'engine': args.engine}
    if args.scheduler and args.engine != 'dask':
        print('heli_montecarlo: --scheduler needs --engine dask', file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    mc = sw = None
    from heli_robustness import compiled

    progress(f'batch loop {compiled.describe()}')
    from heli_robustness.gains import describe_gains

    found = {
        law: {'values': setup.gains[law], 'files': setup.gains_files[law]} for law in setup.gains
    }
    for line in describe_gains(found, cfg['study.laws']):
        progress(f'gains: {line}')
    try:
        if not args.no_montecarlo:
            n, laws, faults = cfg['study.runs'], cfg['study.laws'], cfg['study.faults']
            progress(
                f'Monte-Carlo: {n} plants × {len(laws)} laws × {len(faults)} faults, '
                f'{cfg["study.duration"]:g} s each, ±{100 * cfg["study.spread"]:g} %, '
                f'seed {cfg["study.seed"]}'
            )
            mc = run_parallel(run_montecarlo, setup, cfg, int(cfg['study.jobs']), **where)
        if not args.no_sweep and cfg['sweep.enable']:
            progress('Sweeps: largest tolerated fault magnitude per law on the nominal plant')
            sw = run_parallel(run_sweeps, setup, cfg, int(cfg['study.jobs']), **where)
    except KeyboardInterrupt:
        print(
            'heli_montecarlo: interrupted; nothing written for the unfinished part',
            file=sys.stderr,
        )
        if mc is None and sw is None:
            return 130
    except (ValueError, EngineError) as err:
        print(f'heli_montecarlo: {err}', file=sys.stderr)
        return 2
    if mc is None and sw is None:
        print('heli_montecarlo: nothing to do (--no-montecarlo and no sweep)', file=sys.stderr)
        return 2
    paths = write_outputs(
        args.out,
        mc=mc,
        sw=sw,
        setup=setup,
        cfg=cfg,
        wall_s=time.perf_counter() - t0,
        plots=not args.no_plots and bool(cfg['plots.enable']),
    )
    progress(
        f'done in {time.perf_counter() - t0:.1f} s: ' + ', '.join(str(p) for p in paths.values())
    )
    return 0


def _check(cfg: dict) -> None:
    """Refuse settings that cannot run, with a message naming the value."""
    if int(cfg['study.runs']) < 1:
        raise ValueError(f'--runs must be >= 1, got {cfg["study.runs"]}')
    if not 0.0 <= float(cfg['study.spread']) < 1.0:
        raise ValueError(f'--spread must satisfy 0 <= p < 1, got {cfg["study.spread"]}')
    if not float(cfg['study.duration']) > 0:
        raise ValueError(f'--duration must be > 0 s, got {cfg["study.duration"]}')
    if not float(cfg['criterion.bound']) > 0:
        raise ValueError(f'--bound must be > 0 rad, got {cfg["criterion.bound"]}')
    if int(cfg['study.jobs']) < 1:
        raise ValueError(f'--jobs must be >= 1, got {cfg["study.jobs"]}')
    if int(cfg.get('study.delay', 0)) < 0:
        raise ValueError(f'--delay must be >= 0 samples, got {cfg["study.delay"]}')
    if int(cfg['sweep.points']) < 2:
        raise ValueError(f'--sweep-points must be >= 2, got {cfg["sweep.points"]}')
    if float(cfg['criterion.window_start']) >= float(cfg['study.duration']):
        raise ValueError(
            f'the check window starts at {cfg["criterion.window_start"]} s, after the run '
            f'ends ({cfg["study.duration"]} s): give --window-start below --duration'
        )


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
