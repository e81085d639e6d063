"""heli_score: score bags offline (SPEC 8). One line on stderr per bag that cannot be scored."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

__all__ = ['main']


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='heli_score',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Score heli-ftc bags (MCAP or sqlite3, also from `ros2 bag record`): '
        'ISE/IAE/ITSE/ITAE on true and measured angles (whole run and after the first '
        'fault), step metrics, chattering.',
        epilog='Without --json/--csv/--markdown a Markdown table goes to stdout.\n'
        'Exit status: 0 if every bag was scored, 1 if any could not be (one line each on '
        'stderr), 2 on usage errors.',
    )
    p.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 folder(s)')
    p.add_argument(
        '--json',
        action='store_true',
        help='print one metrics object (metrics.json form) per bag, one per line',
    )
    p.add_argument('--csv', metavar='FILE', help='write a CSV table (one row per bag and axis)')
    p.add_argument('--markdown', metavar='FILE', help='write a Markdown table')
    p.add_argument('--plots', metavar='DIR', help='write PNG figures (angles, voltages, sliding)')
    p.add_argument(
        '--convention',
        choices=('seconds', 'samples'),
        default='seconds',
        help="error integrals shown in tables: in seconds (default) or the paper's "
        'sample sums (JSON has both)',
    )
    p.add_argument(
        '--case', metavar='NAME', help='case name (single bag only; default: the bag folder name)'
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    if args.case and len(args.bags) > 1:
        parser.error('--case needs exactly one BAG')
    from heli_bag.errors import BagError
    from heli_score.bagio import read_run
    from heli_score.report import csv_table, markdown_table
    from heli_score.score import load_config, score_run

    try:
        cfg = load_config()
    except ValueError as err:
        print(f'heli_score: {err}', file=sys.stderr)
        return 2
    results, failed = [], 0
    for bag in args.bags:
        try:
            run = read_run(bag)
            res = score_run(run, args.case if args.case else _case_name(bag), args.convention, cfg)
            if args.plots:
                from heli_score.plots import plot_run

                plot_run(run, args.plots, res['case'], int(cfg['plot_max_points']))
        except Exception as err:  # noqa: BLE001 - one line per bad bag, never a traceback
            why = str(err) if isinstance(err, BagError) else f'{type(err).__name__}: {err}'
            why = why.splitlines()[0] if why else type(err).__name__
            # a BagError's message names the bag already
            where = (
                '' if isinstance(err, BagError) and why.startswith(str(Path(bag))) else f'{bag}: '
            )
            print(f'heli_score: {where}{why}', file=sys.stderr)
            failed += 1
            continue
        results.append(res)
        if args.json:
            print(json.dumps(res), flush=True)
    if args.csv:
        Path(args.csv).write_text(csv_table(results, args.convention))
    if args.markdown:
        Path(args.markdown).write_text(markdown_table(results, args.convention))
    if not (args.json or args.csv or args.markdown) and results:
        sys.stdout.write(markdown_table(results, args.convention))
    return 1 if failed else 0


def _case_name(bag: str) -> str:
    p = Path(bag).resolve()
    return p.parent.name if p.name == 'bag' else p.name


if __name__ == '__main__':
    sys.exit(main())
