"""heli_experiment SCENARIO.yaml --out DIR: the main job (SPEC 8).

For every case of the scenario: start the node graph from the entry points (no launch files),
record a bag, inject the faults through the injector's service, stop, score; then write
``DIR/report.md`` and ``DIR/plots/*.png``. Ctrl-C stops every process it started, keeps the
finished cases and says which case was cut short.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from heli_campaign.scenario import ScenarioError, load_scenario
from heli_common.system.shutdown import install as install_stop_handlers
from heli_experiment.case import Plotter, run_one

__all__ = ['main']


class _Progress:
    """One line per event; on a terminal, a live status line per running case."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0
        self.lock = threading.Lock()
        self.tty = sys.stdout.isatty()
        self._last: dict[str, float] = {}

    def event(self, text: str) -> None:
        with self.lock:
            print(('\r\033[K' if self.tty else '') + text, flush=True)

    def status(self, name: str, text: str) -> None:
        now = time.monotonic()
        with self.lock:
            if self.tty:
                print(
                    f'\r\033[K  [{self.done}/{self.total} done] {name}: {text}', end='', flush=True
                )
            elif now - self._last.get(name, 0.0) >= 10.0:
                self._last[name] = now
                print(f'  {name}: {text}', flush=True)


def _finished(progress: _Progress, total: int, r: dict, where: str = '') -> None:
    """The progress line of a finished case."""
    progress.done += 1
    line = f'[{progress.done}/{total}] {r["name"]}: {r["status"]} in {r["wall_time"]:.1f} s'
    if where:
        line += f' on {where}'
    if r['status'] == 'ok':
        ise = r['metrics']['axes']
        line += (
            f'  ISE truth pitch {ise["pitch"]["truth"]["ISE"]:.4g}'
            f' yaw {ise["yaw"]["truth"]["ISE"]:.4g}'
        )
    elif r.get('message'):
        line += '  ' + r['message'].splitlines()[0]
    if r.get('warning'):
        line += f'  WARNING: {r["warning"]}'
    progress.event(line)


def _interrupted(out: Path, results: list[dict]) -> None:
    cut = [r['name'] for r in results if r['status'] == 'interrupted']
    print(
        f'heli_experiment: cut short: {", ".join(cut) or "none"}; finished cases kept in {out}/',
        file=sys.stderr,
    )


def _run_cluster(args, todo, out: Path, progress: _Progress, stop, results: list) -> int | None:
    """The cases on a Dask cluster; an exit status if it could not be reached, else None."""
    from heli_campaign.engine import EngineError
    from heli_experiment.remote import run_on_cluster

    try:
        run_on_cluster(
            args.scheduler,
            todo,
            out,
            args,
            stop,
            lambda r, host: (results.append(r), _finished(progress, len(todo), r, host)),
        )
    except EngineError as err:
        print(f'heli_experiment: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        progress.event("heli_experiment: interrupted; the cluster's cases were told to stop")
        _interrupted(out, results)
    return None


def _run_local(args, todo, out: Path, progress: _Progress, stop, results: list) -> None:
    """The cases in threads of this process, ``--jobs`` at a time; their figures in one more."""
    pool = ThreadPoolExecutor(max_workers=args.jobs)
    plotter = Plotter()
    futures = {pool.submit(run_one, c, out, progress, stop, args, plotter): c for c in todo}
    try:
        pending = set(futures)
        while pending:
            try:
                for fut in as_completed(pending, timeout=0.2):
                    pending.discard(fut)
                    r = fut.result()
                    results.append(r)
                    _finished(progress, len(todo), r)
                if stop.is_set():
                    raise KeyboardInterrupt
            except TimeoutError:
                if stop.is_set():
                    raise KeyboardInterrupt
    except KeyboardInterrupt:
        stop.set()
        progress.event('heli_experiment: interrupted; stopping every process it started ...')
        for fut in futures:
            fut.cancel()
        pool.shutdown(wait=True)
        for fut, c in futures.items():
            if fut.done() and not fut.cancelled() and fut.result() not in results:
                results.append(fut.result())
        _interrupted(out, results)
    finally:
        pool.shutdown(wait=True)
        plotter.wait(cancel=stop.is_set())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='heli_experiment',
        description=__doc__.split('\n\n')[0],
        epilog='example: heli_experiment config/scenarios/paper.yaml --out runs/paper --jobs 2',
    )
    parser.add_argument('scenario', help='scenario YAML (see config/scenarios/)')
    parser.add_argument('--out', required=True, help='output folder (created)')
    parser.add_argument('--case', nargs='+', metavar='NAME', help='run only these cases')
    parser.add_argument(
        '--jobs', type=int, default=1, help='cases run in parallel (each on its own domain id)'
    )
    parser.add_argument(
        '--scheduler',
        metavar='ADDRESS',
        help='run the cases on the workers of this Dask scheduler (tcp://HOST:8786); '
        'each worker leases its own domain ids; --jobs is then ignored',
    )
    parser.add_argument('--storage', choices=['mcap', 'sqlite3'], default='mcap')
    parser.add_argument(
        '--resume', action='store_true', help='skip cases that already have metrics.json'
    )
    parser.add_argument('--no-plots', action='store_true', help='no per-case figures')
    parser.add_argument(
        '--isolated',
        action='store_true',
        help='one process per node in lockstep cases too (default: the nodes of a '
        'lockstep case share one heli_stack process; same results, faster)',
    )
    parser.add_argument('--list', action='store_true', help='list the cases and exit')
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error('--jobs must be >= 1')
    try:
        doc, cases = load_scenario(args.scenario)
    except ScenarioError as err:
        print(f'heli_experiment: {err}', file=sys.stderr)
        return 2
    if args.case:
        names = {c.name for c in cases}
        unknown = [n for n in args.case if n not in names]
        if unknown:
            print(
                f'heli_experiment: unknown case(s) {", ".join(unknown)}; '
                f'--list shows the {len(cases)} cases',
                file=sys.stderr,
            )
            return 2
        cases = [c for c in cases if c.name in args.case]
    if args.list:
        for c in cases:
            print(
                f'{c.name:50s} law={c.law} fault={c.fault} mode={c.mode} duration={c.duration:g}s'
            )
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    todo = [c for c in cases if not (args.resume and (out / c.name / 'metrics.json').is_file())]
    progress = _Progress(len(todo))
    progress.event(
        f'heli_experiment: {len(todo)} case(s) of {args.scenario} -> {out}/ '
        + (f'(scheduler {args.scheduler})' if args.scheduler else f'(jobs={args.jobs})')
    )
    stop = threading.Event()
    install_stop_handlers().add_callback(stop.set)  # Ctrl-C and SIGTERM alike
    results: list[dict] = []
    t0 = time.monotonic()
    if args.scheduler:
        status = _run_cluster(args, todo, out, progress, stop, results)
        if status is not None:
            return status
    else:
        _run_local(args, todo, out, progress, stop, results)
    from heli_experiment.report import write_report

    report = write_report(out, doc, cases, results, args.scenario)
    ok = sum(r['status'] == 'ok' for r in results)
    progress.event(
        f'heli_experiment: {ok}/{len(todo)} case(s) ok in {time.monotonic() - t0:.0f} s; '
        f'report: {report}'
    )
    (out / 'summary.json').write_text(
        json.dumps([{k: v for k, v in r.items() if k != 'metrics'} for r in results], indent=2)
    )
    if stop.is_set():
        return 130
    return 0 if ok == len(todo) else 1


if __name__ == '__main__':
    sys.exit(main())
