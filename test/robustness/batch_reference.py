"""Reference cases of the batched closed loop and of the single-run core (pure, no rclpy).

``cases()`` runs a small batch for every law (two differentiators), every batchable fault model
and per-run magnitudes, plus single runs through :class:`ControllerCore` and
:class:`heli_model.plant.Plant` (the ROS nodes' per-message path); ``python
test/robustness/batch_reference.py`` writes their results to ``data/batch_reference.json``.
The committed file was written by the code before the speed-up of the Monte-Carlo loop (commit
2bc6c71), so ``test_batch_reference.py`` fails on any change of the results beyond rounding.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from heli_model.plant import Plant, plant_params
from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.perturb import draw_plants
from heli_robustness.scoring import run_metrics
from heli_sim_node.defaults import sim_defaults
from heli_smc_controller.core import build_core, controller_defaults
from heli_smc_controller.laws import LAWS

DATA = Path(__file__).resolve().parent / 'data' / 'batch_reference.json'
COUNTS = (4096, 8192)
V_MAX = [24.0, 15.0]
PERTURBED = ['k_pp', 'k_yy', 'k_py', 'k_yp', 'b_p', 'b_y', 'm_heli', 'l_cm', 'j_eq_p', 'j_eq_y']
T_END = 3.0


def _f(target, model, mag, start=1.0, duration=0.0):
    return {
        'target': target,
        'model': model,
        'magnitude': mag,
        'start': start,
        'duration': duration,
    }


#: (name, fault list, rows); rows 10-11 get per-run magnitudes.
GROUPS = [
    ('sensor_additive', [_f('sensor', 'additive', [0.2, 0.1])], 1),
    ('sensor_multiplicative', [_f('sensor', 'multiplicative', [0.1, 0.2])], 1),
    ('sensor_drift', [_f('sensor', 'drift', [0.05, -0.05])], 1),
    ('sensor_frozen', [_f('sensor', 'frozen', [1.0, 0.0], 1.5, 0.5)], 1),
    ('actuator_additive', [_f('actuator', 'additive', [0.1, 0.05])], 1),
    ('actuator_multiplicative', [_f('actuator', 'multiplicative', [0.3, 0.3])], 1),
    ('actuator_stuck', [_f('actuator', 'stuck', [0.0, 1.0], 1.2, 1.0)], 1),
    ('component_additive', [_f('component', 'additive', [0.5, 0.2])], 1),
    ('component_multiplicative', [_f('component', 'multiplicative', [0.5, 0.5], 1.0, 1.0)], 1),
    (
        'two_faults',
        [
            _f('sensor', 'additive', [0.1, 0.1], 0.8),
            _f('actuator', 'multiplicative', [0.2, 0.2], 1.4),
        ],
        2,
    ),
]
SIZE = 1 + sum(n for _, _, n in GROUPS)  # row 0: no fault


def _variants(values):
    """(name, controller values, law) of every reference batch."""
    out = [(law, values, law) for law in LAWS]
    lev2 = {
        **values,
        'differentiator.type': 'levant',
        'differentiator.order': 2,
        'differentiator.substeps': 2,
    }
    lev1 = {**values, 'differentiator.type': 'levant', 'differentiator.order': 1}
    square = {**values, 'reference.profile': 'square', 'reference.period': 1.0}
    out += [
        ('super_twisting+levant2', lev2, 'super_twisting'),
        ('pid+levant1', lev1, 'pid'),
        ('boundary_layer+square', square, 'boundary_layer'),
    ]
    return out


def run_batch(values, law):
    nominal = plant_params(sim_defaults())
    plants, _ = draw_plants(nominal, SIZE, 0.2, 5, PERTURBED)
    b_nom = np.stack([plants.b_p, plants.b_y], -1)
    groups, start = [], 1
    for name, faults, n in GROUPS:
        rows = slice(start, start + n)
        mags = None
        if n > 1:
            mags = np.array([[0.1, 0.2], [0.3, 0.1]])[:n] if name == 'two_faults' else None
        fs = make_fault_set(
            faults if mags is None else faults[:1], n, V_MAX, b_nom[rows], magnitudes=mags
        )
        if mags is not None:
            for f in faults[1:]:
                fs.add(make_fault_set([f], n, V_MAX).faults[0].spec, require_nominal=False)
        groups.append(FaultGroup(name, rows, fs))
        start += n
    core = build_core(values, law=law)
    return simulate_batch(
        plants,
        core,
        t_end=T_END,
        rate_hz=200.0,
        substeps=2,
        counts_per_rev=COUNTS,
        groups=groups,
        size=SIZE,
    )


def _summary(res):
    e = res.r[:, None, :] - res.theta
    m = run_metrics(res.t, e, res.u)
    return {
        'x_end': res.x_end.tolist(),
        'u_end': res.u[-1].tolist(),
        'y_end': res.y[-1].tolist(),
        'saturated': res.saturated.tolist(),
        'diverged': res.diverged.tolist(),
        'ISE': m['ISE'].tolist(),
        'IAE': m['IAE'].tolist(),
        'ITAE': m['ITAE'].tolist(),
        'total_variation': m['total_variation'].tolist(),
        'r_end': res.r[-1].tolist(),
        'r_tracked_end': res.r_tracked[-1].tolist(),
    }


def run_single(values, law, steps=600):
    """One run through ControllerCore.update (shape (2,)) and Plant.step: the nodes' path."""
    plant = Plant(plant_params(sim_defaults()), rate_hz=200.0, substeps=2, counts_per_rev=COUNTS)
    core = build_core(values, law=law)
    us, ys = [], []
    for k in range(steps):
        y = plant.reading()
        out = core.update(k * 0.005, y)
        plant.step(out.u * (0.7 if k >= 300 else 1.0))
        us.append(out.u)
        ys.append(out.y_dot)
    return {
        'x_end': plant.x.tolist(),
        'u_sum': np.sum(us, axis=0).tolist(),
        'u_end': us[-1].tolist(),
        'y_dot_end': ys[-1].tolist(),
        'abs_u_sum': np.sum(np.abs(us), axis=0).tolist(),
    }


def cases():
    values = controller_defaults()
    out = {'batch': {}, 'single': {}}
    for name, vals, law in _variants(values):
        out['batch'][name] = _summary(run_batch(vals, law))
        out['single'][name] = run_single(vals, law)
    return out


if __name__ == '__main__':
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(cases(), indent=1) + '\n')
    print(f'wrote {DATA}', file=sys.stderr)
