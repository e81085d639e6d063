"""Figures like the paper's Figures 4-12 (matplotlib, Agg backend): angles, voltages, sliding.

``plot_run`` writes three PNGs per bag: ``<name>_angles.png`` (true and measured angle against
the reference, per axis, fault start marked), ``<name>_voltages.png`` (commanded and applied
voltages) and ``<name>_sliding.png`` (sliding variables s = c·e + ė, eq 21). Time in s from the
first reference sample; long series are decimated to ``max_points``.

A suite plots 3 figures for each of its ~80 cases, so their cost counts: each figure is a bare
``Figure`` (no pyplot: no global figure registry, so threads may plot side by side), with fixed
margins instead of ``tight_layout`` (which draws the figure once more to measure it), one legend
above both axes instead of one per axis placed ``'best'`` (which searches every vertex of every
line), and PNG compression level 1: about half the CPU of the per-axis ``'best'`` legends and
tight layout, for the same curves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from heli_score.run import RunData
from heli_score.score import fault_start_ns

__all__ = ['plot_run']

AXES = ('pitch', 'yaw')


def _dec(t: np.ndarray, y: np.ndarray, max_points: int):
    step = max(1, int(np.ceil(t.size / max_points)))
    return t[::step], y[::step]


def plot_run(run: RunData, out_dir: str | Path, name: str, max_points: int = 20000) -> list[Path]:
    """Write the figures of one run into ``out_dir``; returns their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ctrl = run.series.get('controller')
    t0 = (
        ctrl.t[0]
        if ctrl is not None and len(ctrl)
        else (min(s.t[0] for s in run.series.values() if len(s)) if run.series else 0)
    )
    tf = fault_start_ns(run)
    paths = []

    def sec(s):
        return (s.t - t0) / 1e9

    def figure(kind: str, draw, ylabel: str):
        fig = Figure(figsize=(8, 6))
        axs = fig.subplots(2, 1, sharex=True)
        for j, (ax, axis) in enumerate(zip(axs, AXES)):
            draw(ax, j)
            if tf is not None:
                ax.axvline((tf - t0) / 1e9, color='k', ls=':', lw=1, label='fault')
            ax.set_ylabel(f'{axis} {ylabel}')
            ax.grid(True, alpha=0.3)
        axs[-1].set_xlabel('t [s]')
        handles, labels = axs[0].get_legend_handles_labels()
        if handles:  # the same lines on both axes: one legend, between title and axes
            fig.legend(
                handles,
                labels,
                loc='upper center',
                ncol=len(labels),
                fontsize=8,
                frameon=False,
                bbox_to_anchor=(0.5, 0.955),
            )
        fig.suptitle(f'{name}: {kind}')
        fig.subplots_adjust(left=0.1, right=0.97, top=0.9, bottom=0.08, hspace=0.08)
        path = out_dir / f'{name}_{kind}.png'
        fig.savefig(path, dpi=100, pil_kwargs={'compress_level': 1})
        paths.append(path)

    def series_line(ax, role, fname, j, label, **kw):
        s = run.series.get(role)
        if s is not None and len(s) and fname in s.fields:
            ax.plot(*_dec(sec(s), s.fields[fname][:, j], max_points), label=label, **kw)

    figure(
        'angles',
        lambda ax, j: (
            series_line(ax, 'controller', 'setpoint', j, 'setpoint', color='0.5', lw=1, ls=':'),
            series_line(ax, 'controller', 'reference', j, 'reference', color='k', lw=1),
            series_line(ax, 'truth', 'position', j, 'true', lw=1.2),
            series_line(ax, 'measured', 'position', j, 'measured', lw=1, ls='--'),
        ),
        '[rad]',
    )
    figure(
        'voltages',
        lambda ax, j: (
            series_line(ax, 'voltage_cmd', 'voltage', j, 'commanded', lw=0.8),
            series_line(ax, 'motor_voltages', 'voltage', j, 'applied', lw=0.8, ls='--'),
        ),
        '[V]',
    )
    figure(
        'sliding',
        lambda ax, j: series_line(ax, 'controller', 'sliding', j, 's = c·e + ė', lw=0.8),
        '[rad/s]',
    )
    return paths
