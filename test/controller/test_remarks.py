"""The paper's Remarks 1–3 (heli_smc_controller.remarks): closed forms, and the bounds the
reports printed for the committed configuration (docs/tune_run/report.md, heli_montecarlo's
sweep table) before the bounds moved beside the laws."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from heli_campaign.scenario import load_scenario
from heli_model.plant import plant_params
from heli_sim_node.defaults import sim_defaults
from heli_smc_controller.core import build_nominal, controller_defaults
from heli_smc_controller.remarks import (
    conditions,
    fault_coefficients,
    predicted_tolerance,
    reference_at_rest,
    xi_equivalent,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def paper():
    """(controller values, nominal model, [r_θ, r_ψ], V_max, fault -> fault list of paper.yaml)."""
    values = controller_defaults()
    plant = plant_params(sim_defaults())
    _, cases = load_scenario(ROOT / 'config/scenarios/paper.yaml')
    faults = {c.fault: c.faults for c in cases}
    v_max = [float(plant.v_max_p), float(plant.v_max_y)]
    return values, build_nominal(values), reference_at_rest(values), v_max, faults


def test_the_operating_point_is_the_reference_at_rest():
    values = {'reference.offset': [0.5, 0.0], 'reference.amplitude': [0.5, 2.0]}
    np.testing.assert_array_equal(reference_at_rest(values), [1.0, 2.0])
    assert reference_at_rest(controller_defaults()).tolist() == [1.0, 2.0]  # the paper's setpoint


def test_xi_of_each_law():
    values = {
        'reaching_law.xi': [10.0, 5.0],
        'boundary_layer.xi': [3.0, 2.0],
        'paper_super_twisting.xi': [10.0, 5.0],
        'super_twisting.z_max': [40.0, 25.0],
    }
    assert xi_equivalent('reaching_law', values).tolist() == [10.0, 5.0]
    assert xi_equivalent('boundary_layer', values).tolist() == [3.0, 2.0]
    np.testing.assert_allclose(xi_equivalent('paper_super_twisting', values), [11.0, 5.5])
    assert xi_equivalent('super_twisting', values).tolist() == [40.0, 25.0]
    assert xi_equivalent('pid', values) is None


def test_remark_2_at_rest_is_its_closed_form(paper):
    """Remark 2 at rest on θ = 1 rad: l < ξ_θ J_θ / |q_θ| with q_θ = m g l_cm cos 1
    (eqs 11, 13); Remark 1: b < ξ J; Remark 3: no bound at rest; no ξ, no bound."""
    values, nominal, _, v_max, faults = paper
    m, l, jp, g = (float(values[f'model.{k}']) for k in ('m_heli', 'l_cm', 'j_eq_p', 'g'))
    j_theta = jp + m * l * l
    q_theta = m * g * l * math.cos(1.0)
    xi = xi_equivalent('reaching_law', values)
    op = [1.0, 2.0]
    got = predicted_tolerance(xi, faults['actuator_multiplicative'], nominal, op, v_max)
    assert got['per_axis'][1] == math.inf  # q_ψ = 0 at rest
    assert got['bound'] == pytest.approx(xi[0] * j_theta / q_theta, rel=1e-12)
    got = predicted_tolerance(xi, faults['sensor_additive'], nominal, op, v_max)
    assert got['per_axis'][0] == pytest.approx(xi[0] * j_theta, rel=1e-12)
    st = xi_equivalent('super_twisting', values)
    got = predicted_tolerance(st, faults['component_multiplicative'], nominal, op, v_max)
    assert got['bound'] == math.inf
    got = predicted_tolerance(None, faults['actuator_additive'], nominal, op, v_max)
    assert got['bound'] is None and got['remark'].endswith('(no ξ: n/a)')
    assert predicted_tolerance(xi, [], nominal, op, v_max) == {
        'bound': None,
        'remark': '',
        'per_axis': None,
    }
    a, text = fault_coefficients({'target': 'imu', 'model': 'stuck'}, nominal, op, v_max)
    assert a is None and text == 'no Remark for imu stuck'


#: docs/tune_run/report.md, "required ξ (nominal)" at the paper's magnitudes, as printed (3 g)
REQUIRED = {
    'sensor_additive': [('Remark 1: ξ > |b/J|', '[2.32, 3.5]')],
    'sensor_multiplicative': [('Remark 1 with b·r: ξ > |b r/J|', '[2.32, 6.99]')],
    'actuator_additive': [('Remark 2 for u − l·V_max: ξ > l|K V_max/J|', '[17.4, 8.42]')],
    'actuator_multiplicative': [
        ('Remark 2: ξ > l|q/J|', '[4.75, 0]'),
        ('corrected: ξ > l/(1 − l)·|q/J|', '[6.78, 0]'),
    ],
    'component_additive': [('Remark 3: ξ > |Φ θ̇/J| (θ̇ = 0 at rest)', '[0, 0]')],
    'component_multiplicative': [('Remark 3: ξ > |Φ θ̇/J| (θ̇ = 0 at rest)', '[0, 0]')],
}


def _printed(v) -> str:
    return '[' + ', '.join(f'{x:.3g}' for x in v) + ']'


@pytest.mark.parametrize('fault', sorted(REQUIRED))
def test_required_xi_is_what_the_tune_report_printed(paper, fault):
    _, nominal, ref, v_max, faults = paper
    got = conditions(faults[fault][0], nominal, ref, v_max)
    assert [(c.text, _printed(c.required)) for c in got] == REQUIRED[fault]
    assert conditions({'target': 'imu', 'model': 'stuck'}, nominal, ref, v_max) == []


#: heli_montecarlo's sweep table (report.md, in brackets, 4 g): the Remarks' bound on m for the
#: controller.yaml gains, at rest on [1, 2] rad
PREDICTED = {
    'reaching_law': {
        'sensor_additive': '0.2861',
        'sensor_multiplicative': '0.143',
        'actuator_additive': '0.1729',
        'actuator_multiplicative': '0.6317',
        'component_additive': 'inf',
        'component_multiplicative': 'inf',
    },
    'paper_super_twisting': {
        'sensor_additive': '0.3147',
        'sensor_multiplicative': '0.1573',
        'actuator_additive': '0.1901',
        'actuator_multiplicative': '0.6949',
    },
    'super_twisting': {
        'sensor_additive': '1.43',
        'sensor_multiplicative': '0.7151',
        'actuator_additive': '0.6914',
        'actuator_multiplicative': '2.527',
    },
    'boundary_layer': {'actuator_multiplicative': '0.6317'},
}


@pytest.mark.parametrize('law', sorted(PREDICTED))
def test_predicted_tolerance_is_what_the_montecarlo_report_printed(paper, law):
    values, nominal, ref, v_max, faults = paper
    xi = xi_equivalent(law, values)
    got = {
        f: f'{predicted_tolerance(xi, faults[f], nominal, ref, v_max)["bound"]:.4g}'
        for f in PREDICTED[law]
    }
    assert got == PREDICTED[law]
