"""Malformed inputs for the fuzz tests: pure Python, seeded (no rclpy, no message types).

Every generator returns plain data (dicts, tuples) that the test turns into requests and
messages. Each item is bad by the public contract (SPEC 2 and 4, the nodes' READMEs), so every
request built from it must be refused (``success = false`` with a reason) and every message
dropped (or, for finite but absurd values, survived without poisoning the loop).
"""

from __future__ import annotations

import math
import random
import string

NAN, INF = math.nan, math.inf
#: Values no field of a request may carry.
NON_FINITE = (NAN, INF, -INF)
#: Finite but absurd magnitudes.
HUGE = (1e300, -1e300, 1e30, -1e30, 1.7976931348623157e308)

# -- injector: /heli/fault_injector/inject -----------------------------------------------------
_KNOWN = {
    'sensor': ('additive', 'multiplicative', 'drift', 'noise', 'frozen', 'dropout'),
    'actuator': ('additive', 'multiplicative', 'stuck'),
    'component': ('additive', 'multiplicative'),
}
#: Models that apply to one target but not to another.
_MISMATCHED = [
    ('actuator', 'drift'),
    ('actuator', 'noise'),
    ('actuator', 'frozen'),
    ('actuator', 'dropout'),
    ('sensor', 'stuck'),
    ('component', 'noise'),
    ('component', 'stuck'),
    ('component', 'drift'),
    ('component', 'frozen'),
]
#: (target, model) whose magnitude must lie in [0, 1].
_UNIT = [
    ('sensor', 'additive'),
    ('sensor', 'multiplicative'),
    ('sensor', 'dropout'),
    ('actuator', 'additive'),
    ('actuator', 'multiplicative'),
    ('component', 'multiplicative'),
]
_MASKS = [('sensor', 'frozen'), ('actuator', 'stuck')]


def _word(rng: random.Random) -> str:
    return 'zz' + ''.join(
        rng.choice(string.ascii_letters + string.digits + '_-/ ')
        for _ in range(rng.randint(0, 12))
    )


def _ok_fault(rng: random.Random) -> dict:
    target, model = rng.choice(_UNIT)
    return {
        'target': target,
        'model': model,
        'magnitude': [rng.random(), rng.random()],
        'start': rng.uniform(0.0, 50.0),
        'duration': rng.uniform(0.0, 10.0),
        'seed': rng.randint(0, 2**32 - 1),
    }


def bad_fault(rng: random.Random) -> tuple[str, dict]:
    """One fault request that the injector must refuse: (what is wrong, request fields)."""
    f = _ok_fault(rng)
    kind = rng.choice(
        [
            'target',
            'model',
            'mismatch',
            'length',
            'nonfinite',
            'range',
            'huge',
            'mask',
            'noise',
            'start',
            'duration',
        ]
    )
    if kind == 'target':
        f['target'] = _word(rng)
    elif kind == 'model':
        f['target'] = rng.choice(list(_KNOWN))
        f['model'] = _word(rng)
    elif kind == 'mismatch':
        f['target'], f['model'] = rng.choice(_MISMATCHED)
    elif kind == 'length':
        f['magnitude'] = [rng.random() for _ in range(rng.choice([0, 1, 3, 4, 17]))]
    elif kind == 'nonfinite':
        f['magnitude'][rng.randrange(2)] = rng.choice(NON_FINITE)
    elif kind == 'range':
        f['magnitude'][rng.randrange(2)] = rng.choice([-1e-9, -0.5, 1.0 + 1e-9, 1.5, 7.0])
    elif kind == 'huge':
        f['magnitude'][rng.randrange(2)] = rng.choice(HUGE)
    elif kind == 'mask':
        f['target'], f['model'] = rng.choice(_MASKS)
        f['magnitude'] = [rng.choice([0.5, 0.001, 2.0, -1.0, 0.999]), 1.0]
    elif kind == 'noise':
        f['target'], f['model'] = 'sensor', 'noise'
        f['magnitude'] = [-rng.uniform(1e-6, 1.0), 0.0]
    elif kind == 'start':
        f['start'] = rng.choice(NON_FINITE)
    else:
        f['duration'] = rng.choice([*NON_FINITE, -1e-9, -1.0, -1e300])
    return kind, f


# -- sim: /heli_sim_node/set_parameters ----------------------------------------------------------
_READ_ONLY = [('mode', 'lockstep'), ('rate_hz', 100.0), ('initial_state', [1.0, 0.0, 0.0, 0.0])]
_DOUBLES_GE0 = ['damping.pitch', 'damping.yaw', 'command_timeout', 'stop_time']
_DOUBLES_GT0 = [
    f'model.{n}'
    for n in (
        'k_pp',
        'k_yy',
        'k_py',
        'k_yp',
        'm_heli',
        'l_cm',
        'j_eq_p',
        'j_eq_y',
        'g',
        'v_max_p',
        'v_max_y',
    )
]
_ALL_DOUBLES = (
    _DOUBLES_GE0
    + _DOUBLES_GT0
    + ['lockstep.timeout', 'end_stops.pitch_min', 'end_stops.pitch_max']
)
_INTS = ['substeps', 'encoder.counts_pitch', 'encoder.counts_yaw']


def bad_sim_param(rng: random.Random) -> tuple[str, str, object]:
    """One parameter change the sim must refuse: (what is wrong, name, value)."""
    kind = rng.choice(
        [
            'unknown',
            'read_only',
            'type',
            'nonfinite',
            'negative',
            'int_range',
            'huge_damping',
            'huge_model',
            'array',
            'stops',
            'timeout',
            'safe',
        ]
    )
    if kind == 'unknown':
        return kind, 'zz_' + ''.join(rng.choice(string.ascii_lowercase) for _ in range(6)), 1.0
    if kind == 'read_only':
        name, value = rng.choice(_READ_ONLY)
        return kind, name, value
    if kind == 'type':
        name = rng.choice(_ALL_DOUBLES)
        return kind, name, rng.choice(['0.4', True, 3, [0.1, 0.2]])
    if kind == 'nonfinite':
        return kind, rng.choice(_ALL_DOUBLES), rng.choice(NON_FINITE)
    if kind == 'negative':
        name = rng.choice(_DOUBLES_GE0 + _DOUBLES_GT0)
        value = 0.0 if name in _DOUBLES_GT0 and rng.random() < 0.3 else -rng.uniform(1e-6, 1e3)
        return kind, name, value
    if kind == 'int_range':
        return kind, rng.choice(_INTS), rng.choice([0, -1, -(2**40), 2**40, 10**12])
    if kind == 'huge_damping':  # finite, >= 0, but the integrator could not follow
        return kind, rng.choice(['damping.pitch', 'damping.yaw']), rng.choice([1e300, 1e30, 1e6])
    if kind == 'huge_model':
        return kind, rng.choice(_DOUBLES_GT0), rng.choice([1e300, 1e30, 1e12])
    if kind == 'array':
        return kind, 'safe_voltages', [0.0] * rng.choice([0, 1, 3, 5])
    if kind == 'stops':
        lo = rng.uniform(-1.0, 1.0)
        return kind, 'end_stops.pitch_min', lo + 3.5  # above pitch_max's range/default
    if kind == 'timeout':
        return kind, 'lockstep.timeout', rng.choice([0.0, 1e-9, 1e9, 1e300])
    return (
        kind,
        'safe_voltages',
        rng.choice([[NAN, 0.0], [0.0, INF], [1e300, 0.0], [0.0, -1e6], [100.0, 0.0]]),
    )


# -- topics ------------------------------------------------------------------------------------
def bad_joint_state(rng: random.Random, allow_huge: bool = True) -> tuple[str, dict]:
    """A JointState the nodes must drop (or, ``huge``, survive): (what, fields)."""
    names = ['pitch', 'yaw']
    pos = [rng.uniform(-1, 1), rng.uniform(-1, 1)]
    fields = {
        'name': names,
        'position': pos,
        'velocity': [],
        'effort': [],
        'stamp_ns': rng.choice([0, rng.randrange(0, 10**12), 2**31 * 10**9 - 1]),
    }
    kinds = ['names', 'short', 'long', 'nonfinite', 'empty', 'velocity'] + (
        ['huge'] if allow_huge else []
    )
    kind = rng.choice(kinds)
    if kind == 'names':
        fields['name'] = rng.choice(
            [
                ['pitch', 'pitch'],
                ['yaw', 'roll'],
                ['Pitch', 'Yaw'],
                [''],
                ['pitch', 'yaw', 'roll'],
                [_word(rng), _word(rng)],
            ]
        )
        fields['position'] = [0.0] * len(fields['name'])
    elif kind == 'short':
        fields['position'] = pos[: rng.randrange(2)]
    elif kind == 'long':
        fields['position'] = pos + [0.0]
    elif kind == 'nonfinite':
        fields['position'][rng.randrange(2)] = rng.choice(NON_FINITE)
    elif kind == 'empty':
        fields['name'], fields['position'] = [], []
    elif kind == 'velocity':  # velocity given but short or non-finite
        fields['velocity'] = rng.choice([[0.0], [NAN, 0.0], [0.0, INF], [0.0, 0.0, 0.0]])
    else:
        fields['position'][rng.randrange(2)] = rng.choice(HUGE)
    return kind, fields


def bad_voltages(rng: random.Random) -> tuple[str, tuple[float, float]]:
    """Motor voltages: non-finite (dropped) or huge (saturated by the sim)."""
    kind = rng.choice(['nonfinite', 'huge'])
    values = [rng.uniform(-5, 5), rng.uniform(-5, 5)]
    values[rng.randrange(2)] = rng.choice(NON_FINITE if kind == 'nonfinite' else HUGE)
    return kind, (values[0], values[1])


def bad_torque(rng: random.Random) -> tuple[str, tuple[float, float]]:
    """A disturbance torque [pitch, yaw] the sim must drop: non-finite or absurdly large."""
    kind = rng.choice(['nonfinite', 'huge'])
    values = [0.0, 0.0]
    values[rng.randrange(2)] = rng.choice(NON_FINITE if kind == 'nonfinite' else HUGE)
    return kind, (values[0], values[1])


def bad_clear_ids(rng: random.Random) -> list[int]:
    """Fault ids nobody was given (the injector numbers from 1; none injected)."""
    return [rng.randint(1, 2**31 - 1) for _ in range(rng.randint(1, 4))]
