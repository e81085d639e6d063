"""A tuned overlay (``config/gains/<law>.yaml``, written by heli_tune) loads into the real
controller node with ``--params-file``, and the lockstep graph with it reproduces the pure core
run with the same gains (the loop heli_tune scored): true angles to half an encoder count and
the error integrals to 1 % (as test_graph_agreement.py for the default gains). Held out: the
same on plants of the Monte-Carlo study (seed 1, never tuned on), given to the sim as a params
file of its own (its ``model.*`` and ``damping.*``), against the batch loop on those plants."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_graph_agreement import _core_run, assert_graph_matches_core, lockstep_truth, smoke_case  # noqa: F401

from heli_common.contract.params import load_params_file
from heli_model.model import HeliParams
from heli_robustness.inputs import load_config, load_setup
from heli_robustness.perturb import draw_plants

GAINS = Path(__file__).resolve().parents[2] / 'config' / 'gains'


@pytest.mark.ros
@pytest.mark.parametrize('law', ['super_twisting', 'reaching_law'])
def test_tuned_overlay_runs_in_the_node_and_the_graph_matches_the_core(
    graph, probe, smoke_case, law
):
    overlay = GAINS / f'{law}.yaml'
    values = load_params_file(overlay, 'heli_smc_controller')
    assert values['law'] == law
    case = replace(smoke_case, law=law)
    setup, res = _core_run(case, controller=values)
    _, default = _core_run(case)
    assert not np.array_equal(res.theta, default.theta), 'the overlay changes nothing'
    stamps, pos = lockstep_truth(
        graph, probe, case, controller_args=('--ros-args', '--params-file', str(overlay))
    )
    assert_graph_matches_core(setup, res, stamps, pos)


def _mc_plant(index: int):
    """Plant ``index`` of the Monte-Carlo study's draw (robustness.yaml: seed 1, ±20 %)."""
    cfg = load_config()
    setup = load_setup('config/scenarios/smoke.yaml')
    plants, _ = draw_plants(
        setup.plant,
        400,
        float(cfg['study.spread']),
        int(cfg['study.seed']),
        list(cfg['study.perturbed']),
    )
    values = {k: (float(v[index]) if np.ndim(v) else v) for k, v in plants.as_dict().items()}
    return HeliParams(**values), plants


def _sim_overlay(path: Path, plant: HeliParams) -> Path:
    """The plant as a params file of heli_sim_node: model.* (eqs 9–15), damping.* (B_p, B_y)."""
    model = {
        k: float(getattr(plant, k))
        for k in ('k_pp', 'k_yy', 'k_py', 'k_yp', 'm_heli', 'l_cm', 'j_eq_p', 'j_eq_y')
    }
    doc = {
        'heli_sim_node': {
            'ros__parameters': {
                'model': model,
                'damping': {'pitch': float(plant.b_p), 'yaw': float(plant.b_y)},
            }
        }
    }
    path.write_text(yaml.safe_dump(doc))
    return path


def _hardest():
    """The Monte-Carlo plant with the largest thrust per inertia on pitch (K_pp / J_eq,p), the
    plant the additive actuator fault and Remark 2 are hardest on."""
    _, plants = _mc_plant(0)
    return int(np.argmax(np.asarray(plants.k_pp) / np.asarray(plants.j_eq_p)))


@pytest.mark.ros
@pytest.mark.parametrize(
    'law, index',
    [('reaching_law', 'hardest'), ('super_twisting', 0), ('paper_super_twisting', 7)],
)
def test_tuned_gains_on_held_out_monte_carlo_plants_match_the_batch_loop(
    graph, probe, smoke_case, tmp_path, law, index
):
    index = _hardest() if index == 'hardest' else index
    plant, _ = _mc_plant(index)
    overlay = GAINS / f'{law}.yaml'
    values = load_params_file(overlay, 'heli_smc_controller')
    case = replace(smoke_case, law=law)
    setup, res = _core_run(case, controller=values, plant=plant)
    _, nominal = _core_run(case, controller=values)
    count = 2 * np.pi / np.asarray(setup.counts)  # rad per encoder count
    assert np.any(np.abs(res.theta - nominal.theta).max(axis=(0, 1)) > 3 * count), (
        'the plant changes too little for the test to see it'
    )
    sim_file = _sim_overlay(tmp_path / 'plant.yaml', plant)
    stamps, pos = lockstep_truth(
        graph,
        probe,
        case,
        controller_args=('--ros-args', '--params-file', str(overlay)),
        sim_args=('--ros-args', '--params-file', str(sim_file)),
    )
    assert_graph_matches_core(setup, res, stamps, pos)
