"""The controller core's one-state path on Python floats (``ControllerCore._update_one``, what the
node runs per sample) against the NumPy path it replaced (``_one_state = False``), bit for bit:
every field of every ControlOutput (values as bytes, dtype, shape), the laws' and the
differentiators' states, the refusals (the same BadMeasurement texts), ``overflowed`` and
``state_fields``, over long random sequences per law, differentiator and reference: normal
samples, saturating commands, gaps (re-initialisation), time going back, repeated stamps, live
law and differentiator changes, the FDI's damping updates of the law's nominal model, topic
references, NaN / inf / absurd (overflowing) measurements. Pure (no rclpy).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from heli_smc_controller.core import (
    BadMeasurement,
    ControlOutput,
    build_core,
    build_differentiator,
    build_law,
    controller_defaults,
    overflowed,
    state_fields,
)
from heli_smc_controller.laws import LAWS
from heli_smc_controller.reference import ExternalReference

#: name -> overrides of controller_defaults() (filtered_difference, step with prefilter)
CASES = {
    'super_twisting': {'law': 'super_twisting'},
    'reaching_law': {'law': 'reaching_law'},
    'paper_super_twisting': {'law': 'paper_super_twisting'},
    'boundary_layer': {'law': 'boundary_layer'},
    'pid': {'law': 'pid'},
    'pid_no_ff': {'law': 'pid', 'pid.gravity_ff': False},
    'st_levant2': {'law': 'super_twisting', 'differentiator.type': 'levant'},
    'st_levant1': {
        'law': 'super_twisting',
        'differentiator.type': 'levant',
        'differentiator.order': 1,
    },
    'rl_levant2_substeps3': {
        'law': 'reaching_law',
        'differentiator.type': 'levant',
        'differentiator.substeps': 3,
    },
    'pid_levant1_substeps2': {
        'law': 'pid',
        'differentiator.type': 'levant',
        'differentiator.order': 1,
        'differentiator.substeps': 2,
    },
    'bl_cutoff_mixed': {'law': 'boundary_layer', 'differentiator.cutoff': [25.0, 70.0]},
    'st_step_plain': {'law': 'super_twisting', 'reference.prefilter_omega': [0.0, 0.0]},
    'st_step_mixed_filter': {'law': 'super_twisting', 'reference.prefilter_omega': [3.0, 0.0]},
    'st_step_late': {'law': 'super_twisting', 'reference.start_time': 0.7},
    'pst_sine': {
        'law': 'paper_super_twisting',
        'reference.profile': 'sine',
        'reference.period': 1.3,
        'reference.offset': [0.2, -0.3],
    },
    'st_sine_plain': {
        'law': 'super_twisting',
        'reference.profile': 'sine',
        'reference.prefilter_omega': [0.0, 0.0],
    },
    'st_square': {'law': 'super_twisting', 'reference.profile': 'square', 'reference.period': 0.8},
    'pid_square_plain': {
        'law': 'pid',
        'reference.profile': 'square',
        'reference.period': 0.6,
        'reference.prefilter_omega': [0.0, 0.0],
    },
    'rl_square_mixed': {
        'law': 'reaching_law',
        'reference.profile': 'square',
        'reference.period': 0.5,
        'reference.prefilter_omega': [0.0, 6.0],
        'reference.initial': [0.1, -0.2],
    },
    'bl_ramp': {
        'law': 'boundary_layer',
        'reference.profile': 'ramp',
        'reference.slope': [0.3, -0.5],
        'reference.start_time': 0.2,
    },
    'st_ramp_plain': {
        'law': 'super_twisting',
        'reference.profile': 'ramp',
        'reference.slope': [0.3, -0.5],
        'reference.prefilter_omega': [0.0, 0.0],
    },
    'st_topic': {'law': 'super_twisting', 'reference.profile': 'topic'},
    'pid_topic_levant': {
        'law': 'pid',
        'reference.profile': 'topic',
        'differentiator.type': 'levant',
    },
}

STEPS = 1500

# the NumPy path warns on the absurd measurements (overflow to inf, inf - inf); the float path
# gives the same infinities and NaNs without a warning
pytestmark = pytest.mark.filterwarnings(
    'ignore:overflow encountered:RuntimeWarning', 'ignore:invalid value encountered:RuntimeWarning'
)


def _pair(a, b, what: str) -> None:
    """Bit for bit: type, dtype, shape and bytes of two output fields."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), what
        assert a.dtype == b.dtype, (what, a.dtype, b.dtype)
        assert a.shape == b.shape, (what, a.shape, b.shape)
        assert a.tobytes() == b.tobytes(), (what, a, b)
    else:
        assert type(a) is type(b), (what, a, b)
        assert (a == b) or (a != a and b != b), (what, a, b)


def assert_outputs_same(fast: ControlOutput, slow: ControlOutput) -> None:
    for name in ControlOutput._fields:
        _pair(getattr(fast, name), getattr(slow, name), name)


def _states(core) -> dict:
    law, d = core.law, core.differentiator
    out = {'law.s': law.s}
    for name in ('v', 'z', 'integral'):
        if hasattr(law, name):
            out[f'law.{name}'] = getattr(law, name)
    for name in ('z', 'prev', 'rate'):
        if hasattr(d, name):
            out[f'differentiator.{name}'] = getattr(d, name)
    return out


def assert_states_same(fast, slow) -> None:
    a, b = _states(fast), _states(slow)
    assert a.keys() == b.keys()
    for key in a:
        if a[key] is None or b[key] is None:
            assert a[key] is None and b[key] is None, key
        else:
            _pair(np.asarray(a[key]), np.asarray(b[key]), key)
            if key == 'differentiator.z':  # the layout of the array update (axis-major)
                assert a[key].flags.f_contiguous == b[key].flags.f_contiguous
    assert fast.last_t == slow.last_t


def _values(case: str) -> dict:
    values = dict(controller_defaults())
    values.update(CASES[case])
    return values


def _cores(values):
    fast, slow = build_core(values), build_core(values)
    slow._one_state = False
    assert fast._one_state
    return fast, slow


def run_sequence(case: str, seed: int, steps: int = STEPS) -> dict:
    """Both paths through the same random sequence; returns counts of what happened."""
    rng = np.random.default_rng(seed)
    values = _values(case)
    fast, slow = _cores(values)
    taken = {'one': 0, 'refused': 0, 'overflow': 0, 'saturated': 0, 'reinit': 0, 'switch': 0}
    calls = []
    original = type(fast)._update_one

    def counting(self, t, y):
        calls.append(1)
        return original(self, t, y)

    fast._update_one = counting.__get__(fast)
    ns = 0  # the stamp in ns, t = ns * 1e-9 as the node computes it
    y = np.array([0.0, 0.0])
    period = round(float(values['control.period']) * 1e9)
    for k in range(steps):
        event = rng.random()
        if event < 0.015:  # a gap longer than control.period * stale.periods: re-initialise
            ns += int(rng.integers(600_000_000, 1_600_000_000))
        elif event < 0.025:  # time jumped back (a restarted simulation)
            ns = max(0, ns - int(rng.integers(0, 2_000_000_000)))
        elif event < 0.04:  # the same stamp again
            pass
        elif event < 0.05:  # a longer, irregular interval (new α of the filtered difference)
            ns += int(period * rng.uniform(1.5, 20.0))
        elif event < 0.3:  # jitter
            ns += period + int(rng.integers(-200_000, 200_000))
        else:  # the nominal period (dt repeats bit for bit now and then: α reused)
            ns += period
        t = ns * 1e-9
        y = y + rng.normal(0.0, 0.01, 2)
        sample = np.array(y)
        special = rng.random()
        if special < 0.02:  # far off: the law saturates
            sample = np.array([rng.uniform(-3.0, 3.0), rng.uniform(-6.0, 6.0)])
        elif special < 0.03:  # not finite: refused
            sample[rng.integers(2)] = rng.choice([math.nan, math.inf, -math.inf])
        elif special < 0.035:  # finite but absurd: the command overflows
            sample[rng.integers(2)] = rng.choice([1e300, -1e308, 1.7e308])
        elif special < 0.04:
            sample = np.array([-0.0, 0.0])
        ts = t if rng.random() > 0.003 else math.nan
        results = []
        for core in (fast, slow):
            try:
                results.append(core.update(ts, sample))
            except BadMeasurement as err:
                results.append(str(err))
        out_f, out_s = results
        if isinstance(out_s, str):
            assert out_f == out_s  # the same refusal, the same text
            taken['refused'] += 1
        else:
            assert isinstance(out_f, ControlOutput)
            assert_outputs_same(out_f, out_s)
            assert overflowed(out_f) == overflowed(out_s)
            fields_f = state_fields(out_f, out_f.u_raw, out_f.u)
            fields_s = state_fields(out_s, out_s.u_raw, out_s.u)
            _pair(np.array(fields_f[:2]), np.array(fields_s[:2]), 'state_fields u')
            assert fields_f[3] == fields_s[3]
            for a, b in zip(fields_f[2], fields_s[2]):
                _pair(np.asarray(a), np.asarray(b), 'state_fields pair')
            taken['saturated'] += bool(out_f.saturated.any())
            taken['reinit'] += out_f.reinitialised
            if overflowed(out_f):  # what the node does: reset, nothing sent
                taken['overflow'] += 1
                fast.reset()
                slow.reset()
        assert_states_same(fast, slow)
        # live changes, the same on both cores
        change = rng.random()
        if change < 0.01:  # a live law or gain change (params.reconfigure)
            name = str(rng.choice(LAWS))
            keep = bool(rng.random() < 0.5)
            gains = dict(values)
            gains['surface.c'] = list(rng.uniform(2.0, 6.0, 2))
            for core in (fast, slow):
                core.replace_law(build_law(name, gains, core.nominal), keep_state=keep)
            taken['switch'] += 1
        elif change < 0.015:
            for core in (fast, slow):
                core.replace_differentiator(build_differentiator(values))
        elif change < 0.03:  # the FDI's damping update (heli_smc_controller.fdi_mode)
            b = rng.uniform(0.2, 1.5, 2)
            for core in (fast, slow):
                core.law.nominal = core.nominal.replace(b_p=float(b[0]), b_y=float(b[1]))
        elif change < 0.06 and isinstance(fast.reference, ExternalReference):
            r = rng.uniform(-1.0, 1.0, 2)
            rates = [None, rng.normal(size=2)][rng.integers(2)]
            for core in (fast, slow):
                core.reference.set(r, rates, rates)
    taken['one'] = len(calls)
    return taken


@pytest.mark.parametrize('case', sorted(CASES))
def test_one_state_path_equals_numpy_path_bit_for_bit(case):
    taken = run_sequence(case, seed=sum(map(ord, case)))
    # the sequence went through what it is meant to exercise, on the one-state path
    assert taken['one'] > STEPS // 2, taken
    assert taken['refused'] > 0 and taken['reinit'] > 5 and taken['saturated'] > 0, taken
    assert taken['overflow'] > 0 or case.startswith('pid'), taken  # PID has no model inverse


@pytest.mark.parametrize('seed', range(6))
def test_random_cases_and_seeds(seed):
    """Further seeds on cases drawn at random (every combination is covered over time)."""
    rng = np.random.default_rng(1000 + seed)
    case = str(rng.choice(sorted(CASES)))
    run_sequence(case, seed=10_000 + seed, steps=800)


def test_one_state_path_is_what_update_runs_for_one_sample():
    """The default core takes the float path for y of shape (2,) (a list too), not for a batch
    of one; the switch turns it off."""
    values = dict(controller_defaults())
    fast, slow = _cores(values)
    assert fast._one_ready()
    hits = []
    fast._update_one = lambda t, y: hits.append(y.shape) or slow.update(t, y)
    fast.update(0.0, [0.1, 0.2])
    fast.update(0.005, np.array([[0.1, 0.2]]))
    assert hits == [(2,)]


def test_batched_gains_or_model_fall_back_to_the_numpy_path():
    """Gains or a nominal model of a batch: no float path, the NumPy one runs for one sample
    (a batch of outputs, as before)."""
    values = dict(controller_defaults())
    for over in ({'law': 'pid', 'pid.kp': [[60.0, 40.0], [50.0, 30.0], [10.0, 5.0]]}, {}):
        fast, slow = _cores({**values, **over})
        if not over:  # a batch of three nominal dampings (the law's model)
            for core in (fast, slow):
                core.law.nominal = core.nominal.replace(b_p=np.array([0.8, 0.9, 1.0]))
        assert not fast.law.one_state() and not fast._one_ready()
        for k in range(5):
            y = np.array([0.1, 0.2]) * k
            out_f, out_s = fast.update(0.005 * k, y), slow.update(0.005 * k, y)
            assert out_f.u.shape == (3, 2)
            assert_outputs_same(out_f, out_s)


def test_overflowed_finds_each_non_finite_value():
    core = build_core(dict(controller_defaults()))
    out = core.update(0.0, np.array([0.1, 0.2]))
    assert not overflowed(out)
    for field in ('u_raw', 'y_dot', 's'):
        for i in (0, 1):
            for bad in (math.nan, math.inf, -math.inf):
                a = np.array(getattr(out, field))
                a[i] = bad
                assert overflowed(out._replace(**{field: a})), (field, i, bad)
