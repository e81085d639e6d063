"""Figures like the paper's Figures 4-12 (matplotlib, Agg backend): angles, voltages, sliding.

``plot_run`` writes three PNGs per bag: ``<name>_angles.png`` (true and measured angle against
the reference, per axis, fault start marked), ``<name>_voltages.png`` (commanded and applied
voltages) and ``<name>_sliding.png`` (sliding variables s = c·e + ė, eq 21). Time in s from the
first reference sample; long series are decimated to ``max_points``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from heli_score.run import RunData  # noqa: E402
from heli_score.score import fault_start_ns  # noqa: E402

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
        fig, axs = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
        for j, (ax, axis) in enumerate(zip(axs, AXES)):
            draw(ax, j)
            if tf is not None:
                ax.axvline((tf - t0) / 1e9, color='k', ls=':', lw=1, label='fault')
            ax.set_ylabel(f'{axis} {ylabel}')
            ax.grid(True, alpha=0.3)
            ax.legend(loc='best', fontsize=8)
        axs[-1].set_xlabel('t [s]')
        fig.suptitle(f'{name}: {kind}')
        fig.tight_layout()
        path = out_dir / f'{name}_{kind}.png'
        fig.savefig(path, dpi=100)
        plt.close(fig)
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
