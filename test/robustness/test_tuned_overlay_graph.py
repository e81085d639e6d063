"""A tuned overlay (``config/gains/<law>.yaml``, written by heli_tune) loads into the real
controller node with ``--params-file``, and the lockstep graph with it reproduces the pure core
run with the same gains (the loop heli_tune scored): true angles to half an encoder count and
the error integrals to 1 % (as test_graph_agreement.py for the default gains)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_graph_agreement import _core_run, assert_graph_matches_core, lockstep_truth, smoke_case  # noqa: F401

from heli_common.params import load_params_file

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
