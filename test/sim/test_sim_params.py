"""heli_sim_node's cross-parameter check and plant construction (pure :mod:`heli_sim_node.params`).

The range and choice checks of each parameter are rclpy's (ParamSpec descriptors), checked
over DDS by test_sim_node.py; the rules between parameters are these.
"""

from __future__ import annotations

import pytest

from heli_sim_node.defaults import sim_defaults
from heli_sim_node.params import MODEL_SPECS, SIM_SPECS, build_plant, check, configure_plant


def test_the_defaults_pass_and_every_parameter_has_one():
    v = sim_defaults()
    assert check(v) is None
    assert {s.name for s in [*SIM_SPECS, *MODEL_SPECS]} <= set(v)


@pytest.mark.parametrize(
    'change,says',
    [
        ({'model.m_heli': 0.0}, 'm_heli must be > 0'),
        ({'safe_voltages': [1.0]}, 'safe_voltages must be 2 finite numbers'),
        ({'safe_voltages': [30.0, 0.0]}, 'exceed the limits [24, 15] V'),
        ({'initial_state': [0.0, 0.0, float('nan'), 0.0]}, 'initial_state must be 4 finite'),
        ({'damping.pitch': 2000.0}, "beyond the integrator's stability"),
        ({'end_stops.pitch_min': 1.0, 'end_stops.pitch_max': 0.5}, 'must be below'),
    ],
    ids=['zero-mass', 'short-list', 'safe-beyond-limits', 'nan-state', 'stiff', 'stops'],
)
def test_check_refuses_with_a_reason(change, says):
    reason = check({**sim_defaults(), **change})
    assert reason is not None and says in reason, reason


def test_configure_plant_applies_live_values_from_the_next_step():
    v = sim_defaults()
    plant = build_plant(v)
    assert plant.substeps == v['substeps'] and plant.end_stops is None
    configure_plant(plant, {**v, 'damping.pitch': 0.2, 'substeps': 4, 'end_stops.enable': True})
    assert plant.params.b_p == 0.2 and plant.substeps == 4 and plant.end_stops is not None
