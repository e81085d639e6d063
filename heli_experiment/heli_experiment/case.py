"""One case of a scenario, wherever it runs: its graph, then its score (``--jobs`` threads of
``heli_experiment`` and the workers of ``--scheduler`` alike)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

__all__ = ['run_one']


def run_one(case, out: Path, progress, stop: threading.Event, args) -> dict:
    """Run and score one case into ``out/<case>``; the result line of summary.json.

    Args:
        case: a :class:`heli_campaign.scenario.Case`; its folder ``out/<case>`` exists.
        progress: ``progress.status(case name, text)`` takes the live status lines.
        stop: set to stop the case's graph (Ctrl-C, SIGTERM, a cluster's stop flag): the case
            comes back ``interrupted``, its folder kept and marked ``INTERRUPTED``.
        args: ``heli_experiment``'s options (``storage``, ``isolated``, ``no_plots``).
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
            case, out / case.name, plots_dir=None if args.no_plots else out / 'plots'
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
