"""A small tuning problem for the tests: faults at 3 s, 5 s runs, window from 4 s."""

from pathlib import Path

import yaml

from heli_robustness.inputs import load_setup
from heli_tune.envelope import build_envelope
from heli_tune.search import law_ranges, load_ranges, load_settings

SCENARIO = {
    'name': 'tune-test',
    'defaults': {'mode': 'lockstep', 'duration': 5.0},
    'faults': {
        'none': [],
        'actuator_multiplicative': [
            {
                'target': 'actuator',
                'model': 'multiplicative',
                'magnitude': [0.3, 0.3],
                'start': 3.0,
            }
        ],
        'sensor_additive': [
            {'target': 'sensor', 'model': 'additive', 'magnitude': [0.05, 0.05], 'start': 3.0}
        ],
    },
    'matrix': {
        'fault': ['none', 'actuator_multiplicative', 'sensor_additive'],
        'law': ['reaching_law'],
    },
}

#: The small problem's own search ranges (not heli_tune/config/ranges.yaml: a change of the
#: project's tuning set-up must not change what these tests search).
RANGES = (
    'heli_tune:\n  ros__parameters:\n    ranges:\n      reaching_law:\n'
    '        surface.c: {low: [1.0, 1.0], high: [10.0, 8.0], log: true}\n'
    '        reaching_law.xi: {low: [2.0, 1.0], high: [60.0, 40.0], log: true}\n'
)

#: A deliberately bad start for reaching_law:
#: the smallest switching gains and slopes of the ranges.
BAD_START = {'surface.c': [1.0, 1.0], 'reaching_law.xi': [2.0, 1.0]}


def small_problem(tmp: Path, **overrides):
    """(cfg, envelope, ranges of reaching_law) of the small problem;
    scenario written into ``tmp``."""
    path = tmp / 'tune-test.yaml'
    path.write_text(yaml.safe_dump(SCENARIO))
    cfg = load_settings()
    cfg.update(
        {
            'scenario': str(path),
            'envelope.runs': 3,
            'envelope.duration': 5.0,
            'envelope.faults': ['none', 'actuator_multiplicative', 'sensor_additive'],
            'criterion.window_start': 4.0,
            'search.startup': 4,
            'search.parallel': 2,
            'montecarlo.runs': 0,
            # the 5 s runs are mostly the step's transient: a saturated share of 15 % here is
            # about what 5 % is over the 50 s of the real envelope
            'constraints.max_saturation': 0.15,
        }
    )
    cfg.update(overrides)
    setup = load_setup(path)
    env = build_envelope(setup, cfg)
    ranges = tmp / 'ranges.yaml'
    ranges.write_text(RANGES)
    return cfg, env, law_ranges(load_ranges(ranges), 'reaching_law', setup.controller)
