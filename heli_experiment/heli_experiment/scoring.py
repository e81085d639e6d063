"""Score a finished case: ``metrics.json`` and its figures, from the case's bag (heli_score)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from heli_campaign.scenario import Case

__all__ = ['score_case', 'write_metrics']


def score_case(
    case: Case,
    case_dir: Path,
    plots_dir: Path | None = None,
    defer: Callable[[object, Path, str], None] | None = None,
) -> dict:
    """Read ``case_dir/bag`` once, write ``case_dir/metrics.json`` and the figures;
    return the dict.

    ``defer``: called with (the run read, ``plots_dir``, the case name) instead of drawing the
    figures here, so that a suite draws them while its next cases run (heli_experiment.cli).

    Raises:
        heli_bag.errors.BagError: the bag is unreadable (BagReadError) or lacks topics
            (BagContentError).
    """
    from heli_score.bagio import read_run
    from heli_score.score import score_run

    run = read_run(case_dir / 'bag')
    metrics = score_run(run, case.name)
    metrics['scenario_fault'] = case.fault
    metrics['scenario_faults'] = case.faults
    metrics['mode'] = case.mode
    metrics['params'] = case.params
    write_metrics(case_dir, metrics)
    if plots_dir is not None:
        if defer is not None:
            defer(run, plots_dir, case.name)
        else:
            from heli_score.plots import plot_run

            plot_run(run, plots_dir, case.name)
    return metrics


def write_metrics(case_dir: Path, metrics: dict) -> None:
    """``case_dir/metrics.json`` (strict JSON: a NaN is an error, not a silent ``NaN``)."""
    (case_dir / 'metrics.json').write_text(json.dumps(metrics, indent=2, allow_nan=False))
