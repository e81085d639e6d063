"""Report pieces: the Pareto front, the verdicts on the paper's claims, overlays, Remarks rows."""

import numpy as np
import pytest

from heli_common.params import load_params_file
from heli_robustness.study import load_setup
from heli_tune.report import at_edge, pareto_front, remark_rows, verdicts, write_overlay

FAULTS = ['none', 'sensor_additive', 'actuator_additive']


def test_pareto_front_is_the_non_dominated_set():
    pts = np.array([[1.0, 9.0], [2.0, 4.0], [3.0, 5.0], [4.0, 1.0], [2.5, 4.0], [5.0, 0.5]])
    assert pareto_front(pts).tolist() == [0, 1, 3, 5]


def _mc(shares, itae, tv):
    laws = list(shares)
    return {
        'faults': FAULTS,
        'tuned': {l: dict(zip(FAULTS, shares[l])) for l in laws},
        'medians': {
            'tuned': {
                l: {
                    f: {'ITAE': itae[l][i], 'total_variation': tv[l][i]}
                    for i, f in enumerate(FAULTS)
                }
                for l in laws
            }
        },
    }


def test_verdicts_name_the_law_a_claim_holds_for():
    mc = _mc(
        {
            'reaching_law': [1.0, 1.0, 1.0],
            'paper_super_twisting': [1.0, 1.0, 0.95],
            'super_twisting': [1.0, 1.0, 1.0],
        },
        itae={
            'reaching_law': [5, 5, 5],
            'paper_super_twisting': [6, 6, 6],
            'super_twisting': [4, 4, 4],
        },
        tv={
            'reaching_law': [9, 9, 9],
            'paper_super_twisting': [8, 8, 8],
            'super_twisting': [1, 1, 1],
        },
    )
    a, b, c = verdicts(mc, 0.99)
    assert a['verdict'].startswith('holds only if') and 'super_twisting' in a['verdict']
    assert 'actuator_additive 95.0 %' in a['numbers']
    assert b['verdict'] == 'holds'
    assert c['verdict'] == 'holds only if "super-twisting" is super_twisting'
    mc['tuned']['paper_super_twisting']['actuator_additive'] = 0.99
    assert verdicts(mc, 0.99)[0]['verdict'] == 'holds'
    mc['tuned']['reaching_law']['actuator_additive'] = 0.4  # whatever super-twisting does
    assert verdicts(mc, 0.99)[0]['verdict'] == 'does not hold (the reaching law fails)'
    mc['medians']['tuned']['super_twisting']['none']['ITAE'] = 7
    assert verdicts(mc, 0.99)[2]['verdict'] == 'does not hold'


def test_overlay_is_a_params_file_of_the_controller(tmp_path):
    p = write_overlay(
        tmp_path / 'g' / 'boundary_layer.yaml',
        'boundary_layer',
        {'surface.c': [4.5, 3.25], 'boundary_layer.phi': [0.1, 0.3]},
        'a comment\nsecond line',
    )
    assert p.read_text().startswith('# a comment\n# second line\nheli_smc_controller:')
    values = load_params_file(p, 'heli_smc_controller')
    assert values == {
        'law': 'boundary_layer',
        'surface.c': [4.5, 3.25],
        'boundary_layer.phi': [0.1, 0.3],
    }


def test_remark_rows_give_the_gains_md_bounds():
    """docs/gains.md §4: actuator ×0.7 at θ = 1 rad needs ξ_θ > 4.75 (Remark 2) and 6.78
    (corrected); the additive actuator fault 0.3·V_max needs ξ_θ > 17.4."""
    setup = load_setup('config/scenarios/paper.yaml')
    tuned = {**setup.controller, 'reaching_law.xi': [20.0, 9.0]}
    from heli_robustness.perturb import draw_plants

    plants, _ = draw_plants(setup.plant, 50, 0.2, 1, ['k_pp', 'j_eq_p'])
    rows = {
        (r['fault'], r['remark'][:9]): r
        for r in remark_rows(
            'reaching_law',
            setup,
            setup.controller,
            tuned,
            ['actuator_multiplicative', 'actuator_additive'],
            plants=plants,
        )
    }
    mult = rows[('actuator_multiplicative', 'Remark 2:')]
    assert mult['required'][0] == pytest.approx(4.75, abs=0.01)
    assert rows[('actuator_multiplicative', 'corrected')]['required'][0] == pytest.approx(
        6.78, abs=0.01
    )
    add = rows[('actuator_additive', 'Remark 2 ')]
    assert add['required'][0] == pytest.approx(17.4, abs=0.1)
    assert add['default_met'] is False and add['tuned_met'] is True
    # a plant with more thrust gain and less inertia than nominal meets a larger term (K V_max / J)
    assert 17.4 < add['required_worst'][0] < 17.4 * 1.2 / 0.8
    nominal_only = remark_rows(
        'reaching_law', setup, setup.controller, tuned, ['actuator_additive'], plants=setup.plant
    )[0]
    assert nominal_only['required_worst'] == pytest.approx(nominal_only['required'], rel=1e-12)


def test_gains_at_the_edge_of_their_range_are_named():
    # log scale: 9.73 of [1, 10] is 1.2 % of the log-width from the top; 3 of [1, 8] is inside
    assert at_edge([9.73, 3.0], [1.0, 1.0], [10.0, 8.0], log=True) == [0]
    assert at_edge([1.05, 7.9], [1.0, 1.0], [10.0, 8.0], log=True) == [0, 1]  # low end too
    # linear: 79.69 of [10, 80] is 0.4 % from the top; 26.55 of [5, 60] is not near either end
    assert at_edge([79.69, 26.55], [10.0, 5.0], [80.0, 60.0], log=False) == [0]
    assert at_edge([5.0, 5.0], [1.0, 1.0], [10.0, 8.0], log=True) == []
    # the same value is at the edge on one scale and not the other: 1.4 of [1, 10]
    assert at_edge([1.4, 5.0], [1.0, 1.0], [10.0, 10.0], log=False) == [0]
    assert at_edge([1.4, 5.0], [1.0, 1.0], [10.0, 10.0], log=True) == []
