"""Report pieces: the Pareto front, the verdicts on the paper's claims with their uncertainty,
overlays, Remarks rows."""

import numpy as np
import pytest

from heli_common.contract.params import load_params_file
from heli_robustness.inputs import load_setup
from heli_tune.report import at_edge, claim_verdicts, pareto_front, remark_rows, write_overlay

FAULTS = ['none', 'sensor_additive', 'actuator_additive']


def test_pareto_front_is_the_non_dominated_set():
    pts = np.array([[1.0, 9.0], [2.0, 4.0], [3.0, 5.0], [4.0, 1.0], [2.5, 4.0], [5.0, 0.5]])
    assert pareto_front(pts).tolist() == [0, 1, 3, 5]


def _digest(k, n, itae, tv):
    """A law's Monte-Carlo digest: k of n within the bound per fault, per-plant metrics."""
    return {
        f: {'k': k[i], 'n': n, 'share': k[i] / n, 'itae': itae[i], 'tv': tv[i]}
        for i, f in enumerate(FAULTS)
    }


def test_verdicts_carry_the_uncertainty_of_the_sample():
    """(a) decided by the Wilson interval against 99 %, (b) and (c) by a paired bootstrap of
    the per-plant differences: a clear difference holds, noise is "not distinguishable"."""
    n = 400
    rng = np.random.default_rng(5)
    plant = rng.lognormal(1.0, 0.8, n)  # how hard each plant is, for every law
    noise = [e - np.median(e) for e in (rng.normal(0.0, 0.05, n) for _ in range(3))]
    rl = _digest([400, 400, 400], n, [plant] * 3, [plant * 9000] * 3)
    st = _digest([400, 400, 400], n, [plant * 0.8] * 3, [plant * 300] * 3)
    # eq 30 tracks like the reaching law up to noise, and chatters a little less
    pst = _digest([400, 400, 380], n, [plant + e for e in noise], [plant * 8000] * 3)
    tuned = {'reaching_law': rl, 'paper_super_twisting': pst, 'super_twisting': st}
    a, b, c = claim_verdicts(tuned, FAULTS, 0.99, resamples=500, seed=1)
    assert a['verdict'] == 'holds only if "super-twisting" is super_twisting'
    assert a['laws'] == {'reaching_law': 'meets', 'paper_super_twisting': 'fails',
                         'super_twisting': 'meets'}  # fmt: skip
    assert 'actuator_additive 95.0 % [92.4, 96.7]' in a['numbers']
    assert b['verdict'] == 'holds' and b['laws'] == {
        'paper_super_twisting': 'holds',
        'super_twisting': 'holds',
    }
    assert c['verdict'] == 'holds only if "super-twisting" is super_twisting'
    assert c['laws']['paper_super_twisting'] == 'not distinguishable'
    assert '(not distinguishable)' in c['numbers']
    # 399 of 400 for the reaching law cannot show 99 %: (a) is then not distinguishable
    tuned['reaching_law'] = _digest([400, 399, 400], n, [plant] * 3, [plant * 9000] * 3)
    assert claim_verdicts(tuned, FAULTS, 0.99, resamples=500)[0]['verdict'] == (
        'not distinguishable'
    )
    tuned['reaching_law'] = _digest([400, 300, 400], n, [plant] * 3, [plant * 9000] * 3)
    a = claim_verdicts(tuned, FAULTS, 0.99, resamples=500)[0]
    assert (a['verdict'], a['detail']) == ('does not hold', 'the reaching law fails')
    # super-twisting worse on one fault: (c) does not hold for it
    tuned['super_twisting'] = _digest(
        [400] * 3, n, [plant * 0.8, plant * 1.2, plant * 0.8], [plant * 300] * 3
    )
    c = claim_verdicts(tuned, FAULTS, 0.99, resamples=500)[2]
    assert c['laws']['super_twisting'] == 'does not hold'
    assert c['verdict'] == 'not distinguishable'  # eq 30 still cannot be told apart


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
