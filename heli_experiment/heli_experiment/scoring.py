"""Score a finished case: ``metrics.json`` and its figures, from the case's bag (heli_score)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from heli_campaign.scenario import Case
from heli_common.contract import graph

__all__ = ['IncompleteRun', 'missing_samples', 'score_case', 'write_metrics']

#: the sim's own topics: one message per sample of a lockstep run whatever the faults do
SAMPLE_TOPICS = (graph.JOINT_STATES.name, graph.GROUND_TRUTH.name)


class IncompleteRun(ValueError):
    """A lockstep case's bag lacks samples: its metrics would be wrong."""


def missing_samples(steps: int | None, counts: dict[str, int]) -> str | None:
    """Why the bag of a lockstep run of ``steps`` steps cannot be scored, or None (also for
    ``steps`` None: a realtime run, or no step count reported).

    A lockstep run publishes samples 0..``steps`` once each (sample 0 maybe again while the
    graph connects), and the recorder must get each: one process per node (``--isolated``), a
    recorder that a loaded machine starved long enough loses the oldest samples its writers
    could not keep (keep-last 200; SPEC 2), and nothing else would say so.
    """
    if steps is None:
        return None
    expected = steps + 1
    short = {t: counts.get(t, 0) for t in SAMPLE_TOPICS if counts.get(t, 0) < expected}
    if not short:
        return None
    got = ', '.join(f'{t} {n}' for t, n in short.items())
    return (
        f'the bag misses samples ({got} of {expected}): the recorder fell behind the lockstep '
        'loop (a loaded machine starved it), so the metrics would be wrong; run the case again '
        '(--resume runs the failed cases)'
    )


def score_case(
    case: Case,
    case_dir: Path,
    plots_dir: Path | None = None,
    defer: Callable[[object, Path, str], None] | None = None,
    steps: int | None = None,
) -> dict:
    """Read ``case_dir/bag`` once, write ``case_dir/metrics.json`` and the figures;
    return the dict.

    ``defer``: called with (the run read, ``plots_dir``, the case name) instead of drawing the
    figures here, so that a suite draws them while its next cases run (heli_experiment.cli).
    ``steps``: the steps of a lockstep run (``CaseResult.steps``), to check the bag holds every
    sample (:func:`missing_samples`).

    Raises:
        heli_bag.errors.BagError: the bag is unreadable (BagReadError) or lacks topics
            (BagContentError).
        IncompleteRun: a lockstep case's bag lacks samples (:func:`missing_samples`).
    """
    from heli_score.bagio import read_run
    from heli_score.score import score_run

    run = read_run(case_dir / 'bag')
    metrics = score_run(run, case.name)
    why = missing_samples(steps, metrics.get('topics', {}))
    if why:
        raise IncompleteRun(why)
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
