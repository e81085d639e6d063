"""heli_tune: robust gains for every law (Optuna) on an envelope of plants and faults (no ROS).

For each law, a seeded TPE search over the ranges of ranges.yaml minimises the envelope's
objective under its constraints (heli_tune/config/tune.yaml), evaluated on the batched pure
closed loop through a Dask cluster. Writes config/gains/<law>.yaml (params-file overlays for
heli_smc_controller), DIR/report.md, DIR/tune.json and DIR/plots/*.png.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ['main']

PROG = 'heli_tune'


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        print(f'{PROG}: {message} (see {PROG} --help)', file=sys.stderr)
        raise SystemExit(2)


def _parser(cfg: dict) -> argparse.ArgumentParser:
    p = _Parser(
        prog=PROG,
        description=__doc__.split('\n\n')[0],
        epilog='example: heli_tune --laws reaching_law --budget 20 --out runs/tune-quick',
    )
    p.add_argument(
        '--laws', nargs='+', help='laws to tune (default: ' + ' '.join(cfg['laws']) + ')'
    )
    p.add_argument(
        '--budget',
        type=int,
        help=f'candidates per law, the start included (default {cfg["search.budget"]})',
    )
    p.add_argument(
        '--seed', type=int, help=f'seed of the TPE sampler (default {cfg["search.seed"]})'
    )
    p.add_argument('--out', help=f'report, plots and study storage (default {cfg["out"]})')
    p.add_argument(
        '--gains-dir', help=f'where the overlays <law>.yaml go (default {cfg["gains_dir"]})'
    )
    p.add_argument(
        '--tuned-scenario',
        help=f'where the scenario at the tuned gains goes (default '
        f'{cfg["tuned_scenario"]}; "" = none)',
    )
    p.add_argument(
        '--storage',
        help='Optuna storage: an SQLAlchemy URL (sqlite:///tune.db, postgresql://...); '
        'default: a journal file OUT/<law>/study.journal',
    )
    p.add_argument(
        '--workers',
        type=int,
        help=f'local Dask worker processes (default {cfg["search.workers"]}; '
        '1: this process); results are the same for any value',
    )
    p.add_argument(
        '--scheduler', metavar='ADDRESS', help='an existing Dask scheduler (tcp://HOST:8786)'
    )
    p.add_argument(
        '--runs',
        type=int,
        help=f'plants per fault in the envelope (default {cfg["envelope.runs"]})',
    )
    p.add_argument(
        '--duration', type=float, help=f'seconds per run (default {cfg["envelope.duration"]})'
    )
    p.add_argument(
        '--faults',
        nargs='+',
        help='envelope faults (default: ' + ' '.join(cfg['envelope.faults']) + ')',
    )
    p.add_argument('--scenario', help=f'scenario file with the faults (default {cfg["scenario"]})')
    p.add_argument(
        '--lambda-tv',
        type=float,
        help=f'weight λ of the total variation, rad·s²/V (default {cfg["objective.lambda_tv"]})',
    )
    p.add_argument(
        '--start',
        help='params file for heli_smc_controller whose gains are the first candidate '
        '(default: controller.yaml)',
    )
    p.add_argument(
        '--mc-runs',
        type=int,
        help=f'plants of the default-vs-tuned Monte-Carlo shares '
        f'(default {cfg["montecarlo.runs"]}; 0: skip)',
    )
    p.add_argument(
        '--validation-runs',
        type=int,
        help=f'plants per fault of the validation set (default {cfg["validation.runs"]}; '
        '0: no validation)',
    )
    p.add_argument(
        '--no-sensitivity',
        action='store_true',
        help='skip the sensitivity study of the verdicts (other budgets, envelope sizes, delay)',
    )
    p.add_argument(
        '--config', help='a params file (heli_tune: ros__parameters: ...) over tune.yaml'
    )
    p.add_argument('--ranges', help='a ranges file instead of heli_tune/config/ranges.yaml')
    p.add_argument('--no-plots', action='store_true', help='no PNG figures')
    return p


def _settings(argv):
    from heli_tune.search import load_settings

    cfg = load_settings()
    args = _parser(cfg).parse_args(argv)
    from heli_robustness.gains import require_section

    if args.config:
        require_section(
            args.config,
            'heli_tune',
            'a controller params file (the first candidate) goes with --start',
        )
        cfg = load_settings(args.config)
    if args.start:
        require_section(args.start, 'heli_smc_controller', 'heli_tune settings go with --config')
    if args.no_sensitivity:
        cfg['sensitivity.enable'] = False
    for key, val in (
        ('laws', args.laws),
        ('search.budget', args.budget),
        ('search.seed', args.seed),
        ('out', args.out),
        ('gains_dir', args.gains_dir),
        ('search.storage', args.storage),
        ('tuned_scenario', args.tuned_scenario),
        ('search.workers', args.workers),
        ('envelope.runs', args.runs),
        ('envelope.duration', args.duration),
        ('envelope.faults', args.faults),
        ('scenario', args.scenario),
        ('objective.lambda_tv', args.lambda_tv),
        ('montecarlo.runs', args.mc_runs),
        ('validation.runs', args.validation_runs),
    ):
        if val is not None:
            cfg[key] = val
    for key, low in (
        ('search.budget', 1),
        ('search.workers', 1),
        ('envelope.runs', 1),
        ('montecarlo.runs', 0),
        ('search.parallel', 1),
        ('validation.runs', 0),
        ('validation.screen', 1),
        ('validation.candidates', 1),
        ('montecarlo.bootstrap', 100),
    ):
        if int(cfg[key]) < low:
            raise ValueError(f'{key} must be >= {low}, got {cfg[key]}')
    for key in ('sensitivity.budgets', 'sensitivity.envelope_runs'):
        bad = [v for v in cfg[key] if int(v) < 1]
        if bad:
            raise ValueError(f'{key} must be >= 1, got {bad}')

    if not float(cfg['objective.lambda_tv']) >= 0:
        raise ValueError(f'objective.lambda_tv must be >= 0, got {cfg["objective.lambda_tv"]}')
    return args, cfg


def main(argv=None) -> int:
    from heli_common.system.shutdown import interrupt_on_stop

    interrupt_on_stop()  # Ctrl-C, kill -INT and SIGTERM stop it, even as a background job
    try:
        args, cfg = _settings(argv)
        from heli_robustness.inputs import load_setup
        from heli_smc_controller.laws import LAWS
        from heli_tune.envelope import build_envelope
        from heli_tune.search import law_ranges, load_ranges, start_gains

        bad = [law for law in cfg['laws'] if law not in LAWS]
        if bad:
            raise ValueError(f'unknown laws {bad} (one of {", ".join(LAWS)})')
        setup = load_setup(cfg['scenario'])
        env = build_envelope(setup, cfg)
        from heli_tune.run import validation_envelope

        venv = validation_envelope(env, cfg)
        ranges = load_ranges(args.ranges)
        plan = {}
        for law in cfg['laws']:
            rngs = law_ranges(ranges, law, setup.controller)
            plan[law] = (rngs, start_gains(rngs, setup.controller, args.start))
    except (OSError, ValueError, KeyError) as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    from heli_campaign.engine import EngineError, open_engine
    from heli_robustness import compiled
    from heli_tune.run import finish, tune_all

    out = Path(cfg['out'])
    t0 = time.perf_counter()
    print(
        f'{PROG}: {len(plan)} laws × {cfg["search.budget"]} candidates; '
        f'envelope {env.runs} plants × {len(env.faults)} faults × 2 delays = '
        f'{2 * env.runs * len(env.faults)} runs of {env.duration:g} s per candidate'
        + (
            f'; validation set {venv.runs} plants × {len(venv.faults)} faults × 2 delays'
            if venv is not None
            else '; no validation set'
        ),
        flush=True,
    )
    over = [int(v) for v in cfg['sensitivity.budgets'] if int(v) >= int(cfg['search.budget'])]
    if over and cfg['sensitivity.enable']:
        print(
            f'{PROG}: sensitivity: budgets {over} are not below the search budget '
            f'{cfg["search.budget"]} (they are its first candidates): left out',
            flush=True,
        )
    try:
        with open_engine(int(cfg['search.workers']), scheduler=args.scheduler) as eng:
            print(
                f'{PROG}: engine {eng.kind} with {eng.workers} worker(s)'
                + (f' at {eng.address}' if eng.address else '')
                + f'; batch loop {compiled.describe()}',
                flush=True,
            )
            results = tune_all(plan, env, cfg, eng, out=out, venv=venv)
            paths = finish(
                results, plan, env, cfg, eng, out=out, plots=not args.no_plots, venv=venv
            )
    except KeyboardInterrupt:
        where = cfg['search.storage'] or f'{out}/<law>/study.journal'
        print(
            f'{PROG}: interrupted; finished candidates are kept in {where}; run again to resume',
            file=sys.stderr,
        )
        return 130
    except (EngineError, ValueError) as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    print(
        f'{PROG}: done in {time.perf_counter() - t0:.0f} s: ' + ', '.join(str(p) for p in paths),
        flush=True,
    )
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
