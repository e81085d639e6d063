"""Scenario files expand into the cases they describe and refuse what cannot run."""

from pathlib import Path

import pytest

from heli_campaign.scenario import ScenarioError, expand, load_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_paper_suite_has_every_law_and_fault():
    _, cases = load_scenario(ROOT / 'config/scenarios/paper.yaml')
    grid = {(c.fault, c.law) for c in cases if not c.name.startswith('moving__')}
    laws = {'reaching_law', 'paper_super_twisting', 'super_twisting', 'boundary_layer', 'pid'}
    faults = {
        'none',
        'sensor_additive',
        'sensor_multiplicative',
        'actuator_additive',
        'actuator_multiplicative',
        'component_additive',
        'component_multiplicative',
    }
    assert grid == {(f, l) for f in faults for l in laws}
    assert len(cases) >= 35
    for c in cases:
        assert c.mode == 'lockstep' and c.duration == 50.0
        for f in c.faults:
            assert f['start'] == 25.0 and f['duration'] == 0.0
    moving = [c for c in cases if c.name.startswith('moving__')]
    assert moving and all(c.fault.startswith('component') for c in moving)
    assert all(c.params['heli_smc_controller']['reference.profile'] != 'step' for c in moving)


def test_matrix_names_and_overrides():
    doc = {
        'defaults': {'duration': 3.0, 'params': {'heli_sim_node': {'substeps': 4}}},
        'faults': {'f1': [{'target': 'sensor', 'model': 'additive', 'magnitude': [0.1, 0]}]},
        'matrix': {'fault': ['none', 'f1'], 'law': ['pid']},
        'cases': [
            {
                'name': 'x',
                'law': 'pid',
                'fault': 'f1',
                'mode': 'realtime',
                'params': {'heli_sim_node': {'substeps': 8}},
            }
        ],
    }
    cases = expand(doc)
    assert [c.name for c in cases] == ['none__pid', 'f1__pid', 'x']
    assert cases[1].faults == [
        {
            'target': 'sensor',
            'model': 'additive',
            'magnitude': [0.1, 0.0],
            'start': 0.0,
            'duration': 0.0,
            'seed': 0,
        }
    ]
    assert cases[0].params == {'heli_sim_node': {'substeps': 4}} and cases[0].duration == 3.0
    assert cases[2].mode == 'realtime' and cases[2].params['heli_sim_node']['substeps'] == 8


@pytest.mark.parametrize(
    'doc,match',
    [
        ({'matrix': {'law': ['pid'], 'fault': ['nope']}}, 'not defined'),
        ({'matrix': {'law': ['pid'], 'fault': ['none']}, 'defaults': {'mode': 'fast'}}, 'mode'),
        (
            {'matrix': {'law': ['pid'], 'fault': ['none']}, 'defaults': {'duration': -1}},
            'duration',
        ),
        (
            {
                'cases': [
                    {'name': 'a', 'law': 'pid', 'fault': 'none'},
                    {'name': 'a', 'law': 'pid', 'fault': 'none'},
                ]
            },
            'twice',
        ),
        (
            {
                'faults': {'b': [{'target': 'sensor', 'model': 'additive', 'magnitude': [0.1]}]},
                'cases': [{'name': 'a', 'law': 'pid', 'fault': 'b'}],
            },
            r'\[pitch, yaw\]',
        ),
        (
            {
                'faults': {
                    'b': [
                        {'target': 'sensor', 'model': 'additive', 'magnitude': [float('nan'), 0]}
                    ]
                },
                'cases': [{'name': 'a', 'law': 'pid', 'fault': 'b'}],
            },
            'finite',
        ),
        ({'cases': [{'name': 'a b', 'law': 'pid', 'fault': 'none'}]}, 'letters'),
        ({'bogus': 1, 'cases': []}, 'unknown top-level'),
        ({}, 'no cases'),
    ],
)
def test_bad_scenarios_are_refused_with_a_reason(doc, match):
    with pytest.raises(ScenarioError, match=match):
        expand(doc)


def test_unreadable_file(tmp_path):
    p = tmp_path / 's.yaml'
    p.write_text('cases: [unclosed')
    with pytest.raises(ScenarioError, match='cannot read'):
        load_scenario(p)
