"""One case of a scenario, wherever it runs: its graph, then its score (``--jobs`` threads of
``heli_experiment`` and the workers of ``--scheduler`` alike)."""

from __future__ import annotations

import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

__all__ = ['Plotter', 'run_one']


class Plotter:
    """Draws the cases' figures in a thread of its own, off the cases' critical path.

    A case's three figures cost about as much CPU as 10 % of its loop, and a job slot that drew
    them would start its next case that much later; here they are drawn while the next cases
    start up and run (matplotlib imported once per suite). :meth:`wait` before the report, which
    lists them. Figures are bare ``Figure`` objects (heli_score.plots): no pyplot state shared
    with other threads.
    """

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix='heli_plots')
        self._jobs: list[tuple[str, object]] = []

    def submit(self, run, plots_dir: Path, name: str) -> None:
        self._jobs.append((name, self._pool.submit(_plot, run, plots_dir, name)))

    def wait(self, cancel: bool = False) -> None:
        """Every figure drawn (``cancel``: those not started are dropped); failures reported."""
        self._pool.shutdown(wait=True, cancel_futures=cancel)
        for name, fut in self._jobs:
            if fut.cancelled():
                continue
            err = fut.exception()
            if err is not None:
                print(f'heli_experiment: figures of {name} failed: {err}', file=sys.stderr)


def _plot(run, plots_dir: Path, name: str) -> None:
    from heli_score.plots import plot_run  # matplotlib: imported by the plotting thread

    plot_run(run, plots_dir, name)


def run_one(
    case, out: Path, progress, stop: threading.Event, args, plotter: Plotter | None = None
) -> dict:
    """Run and score one case into ``out/<case>``; the result line of summary.json.

    Args:
        case: a :class:`heli_campaign.scenario.Case`; its folder ``out/<case>`` exists.
        progress: ``progress.status(case name, text)`` takes the live status lines.
        stop: set to stop the case's graph (Ctrl-C, SIGTERM, a cluster's stop flag): the case
            comes back ``interrupted``, its folder kept and marked ``INTERRUPTED``.
        args: ``heli_experiment``'s options (``storage``, ``isolated``, ``no_plots``).
        plotter: draws the figures later, off this case's path; None: drawn here.
    """
    from heli_bag.errors import BagError
    from heli_experiment.runner import CaseFailed, run_case
    from heli_experiment.scoring import score_case

    t0 = time.monotonic()
    try:
        run = run_case(
            case,
            out,
            progress=lambda m: progress.status(case.name, m),
            stop_event=stop,
            storage=args.storage,
            isolated=args.isolated,
        )
        metrics = score_case(
            case,
            out / case.name,
            plots_dir=None if args.no_plots else out / 'plots',
            defer=None if plotter is None else plotter.submit,
            steps=run.steps,
        )
        result = {
            'name': case.name,
            'status': 'ok',
            'wall_time': time.monotonic() - t0,
            'metrics': metrics,
        }
        if run.message:
            result['warning'] = run.message
        return result
    except KeyboardInterrupt:
        (out / case.name / 'INTERRUPTED').write_text('cut short by Ctrl-C/SIGTERM\n')
        return {'name': case.name, 'status': 'interrupted', 'wall_time': time.monotonic() - t0}
    except (CaseFailed, BagError, OSError, ValueError, RuntimeError) as err:
        (out / case.name / 'FAILED').write_text(f'{err}\n')
        return {
            'name': case.name,
            'status': 'failed',
            'wall_time': time.monotonic() - t0,
            'message': str(err),
        }
