"""The tuning envelope and one candidate's score on it (pure NumPy, batched closed loop).

A candidate is a law with gains (controller parameter name -> [pitch, yaw]). It is scored on the
**envelope**: ``envelope.runs`` plants drawn within ±p % of nominal
(:func:`heli_robustness.perturb.draw_plants`, a fixed seed, so every candidate meets the same
plants), each under every fault of ``envelope.faults`` (fault-free and the paper's six faults of
the scenario file), on the step reference of controller.yaml, once with the command applied at once
and once with it ``constraints.delay`` samples late. All of these runs are one call of
:func:`heli_robustness.batch.simulate_batch` (per-run delays), the loop the ROS graph runs.

Score (see ``heli_tune/config/tune.yaml``):

* objective ``J = mean_f median_plants(ITAE_θ + ITAE_ψ) + λ · mean_f median_plants(TV_p + TV_y)``
  on the undelayed runs (a diverged run's ITAE: the divergence limit as error all along):
  ITAE = ∫ t |r − θ| dt on the true angles (SPEC 6, seconds form),
  TV = Σ |u_k − u_{k−1}| of the saturated command (chattering);
* constraints (each ``<= 0`` when met): for the undelayed and the delayed runs,
  ``min_within − min_f share within``, the share of runs within ``criterion.bound`` over the window
  after the fault transient (:func:`heli_robustness.study.criterion`; measured error for sensor
  faults, SPEC 7.4); and ``mean saturated share − max_saturation``.

References
----------
The paper (``shared/paper``): eqs 20–32 (laws), 17–18 and 49–50 (faults), Remarks 1–3.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from heli_model.model import HeliParams
from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.perturb import draw_plants
from heli_robustness.study import Setup, crit_kw, score_group, tile_params
from heli_smc_controller.core import build_core

__all__ = ['Envelope', 'build_envelope', 'evaluate', 'CONSTRAINTS']

#: Names of the constraint values :func:`evaluate` returns, in order.
CONSTRAINTS = ('within', 'within_delayed', 'saturation')


@dataclass
class Envelope:
    """Everything one candidate's evaluation needs (picklable: it travels to Dask workers).

    Attributes:
        setup: plant, controller defaults, rates and faults
            (:func:`heli_robustness.study.load_setup`).
        plants: the drawn plants, perturbed fields shape (runs,).
        runs: plants per fault.
        faults: fault names of ``setup.faults``.
        duration: s per run.
        crit: :func:`heli_robustness.study.criterion` keywords (bound, window, divergence).
        delay: samples of the delayed copy of the envelope (>= 1).
        lambda_tv: λ, rad·s² per V.
        min_within, max_saturation: constraint limits (shares in [0, 1]).
    """

    setup: Setup
    plants: HeliParams
    runs: int
    faults: list[str]
    duration: float
    crit: dict[str, float]
    delay: int
    lambda_tv: float
    min_within: float
    max_saturation: float
    sensor: dict[str, bool] = field(default_factory=dict)


def build_envelope(setup: Setup, cfg: Mapping[str, Any]) -> Envelope:
    """The envelope of the flattened settings ``cfg`` (tune.yaml with robustness.yaml's
    ``criterion.*``, ``study.spread`` and ``study.perturbed``).

    Raises:
        ValueError: an unknown fault, no plant, a delay below 1 or limits outside [0, 1].
    """
    faults = list(cfg['envelope.faults'])
    unknown = [f for f in faults if f not in setup.faults]
    if unknown:
        raise ValueError(
            f'envelope faults {unknown} are not defined in {setup.scenario} '
            f'(defined: {", ".join(sorted(setup.faults))})'
        )
    runs = int(cfg['envelope.runs'])
    plants, _ = draw_plants(
        setup.plant,
        runs,
        float(cfg['study.spread']),
        int(cfg['envelope.seed']),
        list(cfg['study.perturbed']),
    )
    delay = int(cfg['constraints.delay'])
    if delay < 1:
        raise ValueError(f'constraints.delay must be >= 1 sample, got {delay}')
    for key in ('constraints.min_within', 'constraints.max_saturation'):
        if not 0.0 <= float(cfg[key]) <= 1.0:
            raise ValueError(f'{key} must lie in [0, 1], got {cfg[key]}')
    duration = float(cfg['envelope.duration'])
    if not duration > float(cfg['criterion.window_start']):
        raise ValueError(
            f'envelope.duration {duration} s ends before the check window starts '
            f'({cfg["criterion.window_start"]} s)'
        )
    return Envelope(
        setup=setup,
        plants=plants,
        runs=runs,
        faults=faults,
        duration=duration,
        crit=crit_kw(cfg),
        delay=delay,
        lambda_tv=float(cfg['objective.lambda_tv']),
        min_within=float(cfg['constraints.min_within']),
        max_saturation=float(cfg['constraints.max_saturation']),
        sensor={f: any(x['target'] == 'sensor' for x in setup.faults[f]) for f in faults},
    )


def evaluate(env: Envelope, law: str, gains: Mapping[str, Sequence[float]]) -> dict[str, Any]:
    """Score ``law`` with ``gains`` (controller parameter -> [pitch, yaw]) on the envelope.

    Returns:
        ``{'objective', 'itae', 'tv', 'constraints' (list in :data:`CONSTRAINTS` order, <= 0 met),
        'feasible', 'within' {fault: share}, 'within_delayed' {fault: share}, 'saturation',
        'diverged', 'itae_per_fault' {fault: median}, 'seconds'}``. A diverged run (error
        beyond ``criterion.divergence`` or non-finite) counts with the ITAE of an error equal to
        the divergence limit on both axes for the whole run, so failing candidates still rank.
    """
    t0 = time.perf_counter()
    values = {**env.setup.controller, **{k: [float(v) for v in vals] for k, vals in gains.items()}}
    core = build_core(values, law=law)
    n, nf = env.runs, len(env.faults)
    b_nom = np.stack(
        [np.broadcast_to(env.plants.b_p, (n,)), np.broadcast_to(env.plants.b_y, (n,))], -1
    )
    groups = []
    for d in range(2):  # rows: [undelayed: fault 0 .. fault nf-1][delayed: the same]
        for i, f in enumerate(env.faults):
            lo = (d * nf + i) * n
            groups.append(
                FaultGroup(
                    f'{f}@{d}',
                    slice(lo, lo + n),
                    make_fault_set(env.setup.faults[f], n, env.setup.v_max, nominal_damping=b_nom),
                )
            )
    delays = np.repeat([0, env.delay], nf * n)
    s = env.setup
    res = simulate_batch(
        tile_params(env.plants, 2 * nf),
        core,
        t_end=env.duration,
        rate_hz=s.rate_hz,
        substeps=s.substeps,
        counts_per_rev=s.counts,
        groups=groups,
        size=2 * nf * n,
        delay=delays,
    )
    # a diverged run's ITAE: as if |e| were the divergence limit on both axes all along
    # (finite, above any run that stayed near the reference, so failing candidates still rank)
    penalty = 2.0 * env.crit['divergence'] * env.duration**2 / 2.0
    within: dict[str, float] = {}
    within_d: dict[str, float] = {}
    itae, tv, sat, diverged = {}, {}, [], 0.0
    for g in groups:
        f, d = g.name.rsplit('@', 1)
        c, cm, m = score_group(res, g.rows, env.crit)
        div = c['diverged'] | res.diverged[g.rows]
        ok = (cm if env.sensor[f] else c)['within'] & ~div
        if d == '0':
            within[f] = float(np.mean(ok))
            itae[f] = float(np.median(np.where(div, penalty, m['ITAE'].sum(axis=1))))
            tv[f] = float(np.median(m['total_variation'].sum(axis=1)))
            sat.append(np.max(res.saturated[g.rows], axis=1) / res.t.size)
            diverged += float(np.mean(div)) / nf
        else:
            within_d[f] = float(np.mean(ok))
    j_itae = float(np.mean(list(itae.values())))
    j_tv = float(np.mean(list(tv.values())))
    objective = j_itae + env.lambda_tv * j_tv
    sat_share = float(np.mean(np.concatenate(sat)))
    cons = [
        env.min_within - min(within.values()),
        env.min_within - min(within_d.values()),
        sat_share - env.max_saturation,
    ]
    return {
        'objective': objective,
        'itae': j_itae,
        'tv': j_tv,
        'constraints': cons,
        'feasible': all(c <= 0 for c in cons),
        'within': within,
        'within_delayed': within_d,
        'saturation': sat_share,
        'diverged': diverged,
        'itae_per_fault': itae,
        'seconds': time.perf_counter() - t0,
    }
