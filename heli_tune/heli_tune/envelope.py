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
  after the fault transient (:func:`heli_robustness.scoring.criterion`; measured error for sensor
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
from heli_robustness.inputs import Setup
from heli_robustness.montecarlo import tile_params
from heli_robustness.perturb import draw_plants
from heli_robustness.scoring import crit_kw, score_group
from heli_robustness.stats import wilson
from heli_smc_controller.core import build_core

__all__ = [
    'Envelope',
    'build_envelope',
    'evaluate',
    'simulate_groups',
    'group_key',
    'allowed_failures',
    'CONSTRAINTS',
    'RULES',
]

#: Names of the constraint values :func:`evaluate` returns, in order.
CONSTRAINTS = ('within', 'within_delayed', 'saturation')


@dataclass
class Envelope:
    """Everything one candidate's evaluation needs (picklable: it travels to Dask workers).

    Attributes:
        setup: plant, controller defaults, rates and faults
            (:func:`heli_robustness.inputs.load_setup`).
        plants: the drawn plants, perturbed fields shape (runs,).
        runs: plants per fault.
        faults: fault names of ``setup.faults``.
        duration: s per run.
        crit: :func:`heli_robustness.scoring.criterion` keywords (bound, window, divergence).
        delay: samples of the delayed copy of the envelope (>= 1).
        lambda_tv: λ, rad·s² per V.
        min_within, max_saturation: constraint limits (shares in [0, 1]).
        rule: how a group's share meets ``min_within`` (:data:`RULES`); the validation set's is
            ``validation.rule``.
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
    rule: str = 'share'

    @property
    def allowed(self) -> int:
        """Runs of a group that may miss the bound under :attr:`rule`
        (:func:`allowed_failures`)."""
        return allowed_failures(self.runs, self.min_within, self.rule)


def build_envelope(
    setup: Setup,
    cfg: Mapping[str, Any],
    *,
    runs: int | None = None,
    seed: int | None = None,
    rule: str = 'share',
) -> Envelope:
    """The envelope of the flattened settings ``cfg`` (tune.yaml with robustness.yaml's
    ``criterion.*``, ``study.spread`` and ``study.perturbed``).

    Args:
        runs, seed: plants and seed of the draw instead of ``envelope.runs``/``envelope.seed``
            (the validation set: ``validation.runs`` plants of ``validation.seed``).
        rule: how a group's share meets ``constraints.min_within`` (:data:`RULES`).

    Raises:
        ValueError: an unknown fault, no plant, a delay below 1, limits outside [0, 1], an
            unknown rule, or too few plants for the ``interval`` rule to ever pass.
    """
    faults = list(cfg['envelope.faults'])
    unknown = [f for f in faults if f not in setup.faults]
    if unknown:
        raise ValueError(
            f'envelope faults {unknown} are not defined in {setup.scenario} '
            f'(defined: {", ".join(sorted(setup.faults))})'
        )
    runs = int(cfg['envelope.runs'] if runs is None else runs)
    plants, _ = draw_plants(
        setup.plant,
        runs,
        float(cfg['study.spread']),
        int(cfg['envelope.seed'] if seed is None else seed),
        list(cfg['study.perturbed']),
    )
    delay = int(cfg['constraints.delay'])
    if delay < 1:
        raise ValueError(f'constraints.delay must be >= 1 sample, got {delay}')
    for key in ('constraints.min_within', 'constraints.max_saturation'):
        if not 0.0 <= float(cfg[key]) <= 1.0:
            raise ValueError(f'{key} must lie in [0, 1], got {cfg[key]}')
    if rule not in RULES:
        raise ValueError(f'validation.rule must be one of {", ".join(RULES)}, got {rule!r}')
    if allowed_failures(runs, float(cfg['constraints.min_within']), rule) < 0:
        need = next(
            n
            for n in range(runs, 100 * runs + 10**6)
            if allowed_failures(n, float(cfg['constraints.min_within']), rule) >= 0
        )
        raise ValueError(
            f'{runs} plants cannot show a share >= {cfg["constraints.min_within"]} with 95 % '
            f'confidence even with none out ({need} needed): give more plants, or the rule share'
        )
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
        rule=rule,
    )


def group_key(fault: str, delay: int) -> str:
    """The name of a (fault, delay) group of runs: ``'actuator_additive@2'``."""
    return f'{fault}@{int(delay)}'


#: How a group of runs meets ``min_within``: ``share``, its share is at least ``min_within``;
#: ``interval``, the lower end of the share's Wilson 95 % interval is
#: (:func:`heli_robustness.stats.wilson`): the sample shows ``min_within`` with 95 %
#: confidence (400 plants and 99 %: no run out; 16 plants: never).
RULES = ('share', 'interval')


def allowed_failures(runs: int, min_within: float, rule: str = 'share') -> int:
    """Runs of a group that may miss the bound while it meets ``min_within`` under ``rule``
    (:data:`RULES`); −1 when not even a group with none out meets it."""
    runs, m = int(runs), float(min_within)
    if rule == 'share':
        return int(np.floor((1.0 - m) * runs + 1e-9))
    f = -1
    while f + 1 <= runs and wilson(runs - (f + 1), runs)[0] >= m - 1e-12:
        f += 1
    return f


def simulate_groups(
    env: Envelope,
    law: str,
    gains: Mapping[str, Sequence[float]],
    keys: Sequence[tuple[str, int]],
) -> dict[str, dict[str, Any]]:
    """The runs of the (fault, delay) groups ``keys`` of ``env`` with ``law`` at ``gains``, in one
    batch (runs on the same plant share their fault-free start, compiled.prefix_plan).

    Returns:
        group key (:func:`group_key`) -> ``{'within' share, 'fail' runs out of the bound,
        'runs', 'worst' (max over the runs of max |e| in the window / bound; inf if one
        diverged), 'itae' and 'tv' (medians over the plants, rad·s² and V; a diverged run's
        ITAE as an error at the divergence limit all along), 'sat' (mean share of samples with a
        saturated command, the larger axis), 'diverged' share}``.
    """
    values = {**env.setup.controller, **{k: [float(v) for v in vals] for k, vals in gains.items()}}
    core = build_core(values, law=law)
    n = env.runs
    b_nom = np.stack(
        [np.broadcast_to(env.plants.b_p, (n,)), np.broadcast_to(env.plants.b_y, (n,))], -1
    )
    groups = [
        FaultGroup(
            group_key(f, d),
            slice(i * n, (i + 1) * n),
            make_fault_set(env.setup.faults[f], n, env.setup.v_max, nominal_damping=b_nom),
        )
        for i, (f, d) in enumerate(keys)
    ]
    s = env.setup
    res = simulate_batch(
        tile_params(env.plants, len(keys)),
        core,
        t_end=env.duration,
        rate_hz=s.rate_hz,
        substeps=s.substeps,
        counts_per_rev=s.counts,
        groups=groups,
        size=len(keys) * n,
        delay=np.repeat([int(d) for _, d in keys], n),
    )
    penalty = 2.0 * env.crit['divergence'] * env.duration**2 / 2.0
    bound = env.crit['bound']
    out = {}
    for g, (f, _) in zip(groups, keys):
        c, cm, m = score_group(res, g.rows, env.crit)
        div = c['diverged'] | res.diverged[g.rows]
        dec = cm if env.sensor[f] else c
        ok = dec['within'] & ~div
        worst = np.where(div, np.inf, np.max(dec['max_window'], axis=-1) / bound)
        out[g.name] = {
            'within': float(np.mean(ok)),
            'fail': int(np.sum(~ok)),
            'runs': int(n),
            'worst': float(np.max(worst)),
            'itae': float(np.median(np.where(div, penalty, m['ITAE'].sum(axis=1)))),
            'tv': float(np.median(m['total_variation'].sum(axis=1))),
            'sat': float(np.mean(np.max(res.saturated[g.rows], axis=1) / res.t.size)),
            'diverged': float(np.mean(div)),
        }
    return out


def evaluate(env: Envelope, law: str, gains: Mapping[str, Sequence[float]]) -> dict[str, Any]:
    """Score ``law`` with ``gains`` (controller parameter -> [pitch, yaw]) on the envelope.

    Returns:
        ``{'objective', 'itae', 'tv', 'constraints' (list in :data:`CONSTRAINTS` order, <= 0 met),
        'feasible', 'within' {fault: share}, 'within_delayed' {fault: share}, 'saturation',
        'diverged', 'itae_per_fault' {fault: median}, 'groups' (:func:`simulate_groups`),
        'seconds'}``. A diverged run (error beyond ``criterion.divergence`` or non-finite) counts
        with the ITAE of an error equal to the divergence limit on both axes for the whole run,
        so failing candidates still rank.
    """
    t0 = time.perf_counter()
    keys = [(f, d) for d in (0, env.delay) for f in env.faults]
    grp = simulate_groups(env, law, gains, keys)
    und = [grp[group_key(f, 0)] for f in env.faults]
    within = {f: grp[group_key(f, 0)]['within'] for f in env.faults}
    within_d = {f: grp[group_key(f, env.delay)]['within'] for f in env.faults}
    itae = {f: g['itae'] for f, g in zip(env.faults, und)}
    j_itae = float(np.mean(list(itae.values())))
    j_tv = float(np.mean([g['tv'] for g in und]))
    objective = j_itae + env.lambda_tv * j_tv
    sat_share = float(np.mean([g['sat'] for g in und]))  # equal runs per group: the run mean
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
        'diverged': float(np.mean([g['diverged'] for g in und])),
        'itae_per_fault': itae,
        'groups': grp,
        'seconds': time.perf_counter() - t0,
    }
