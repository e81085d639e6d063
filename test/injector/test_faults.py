"""Pure tests of heli_fault_injector.faults: every model against its formula, windows,
composition order, validation, schedule parsing. No rclpy."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from heli_fault_injector.faults import (
    MODELS,
    FaultError,
    FaultSet,
    FaultSpec,
    check_component_range,
    parse_schedule_entry,
)

ROOT = Path(__file__).resolve().parents[2]
V_MAX = (24.0, 15.0)
B_NOM = (0.8, 0.318)
X = np.array([1.0, 2.0])


def one(target, model, mag, start=0.0, duration=0.0, seed=0):
    fs = FaultSet(V_MAX)
    fs.add(FaultSpec.create(target, model, mag, start, duration, seed), nominal_damping=B_NOM)
    return fs


# -- each model against its formula -----------------------------------------------------------
def test_sensor_additive_eq17():
    np.testing.assert_allclose(
        one('sensor', 'additive', [0.2, 0.1]).measure(1.0, X), [1.2, 2.1], rtol=0, atol=1e-15
    )


def test_sensor_multiplicative():
    np.testing.assert_allclose(
        one('sensor', 'multiplicative', [0.2, 0.5]).measure(1.0, X), [1.2, 3.0], rtol=1e-15
    )


def test_sensor_drift_grows_from_start():
    fs = one('sensor', 'drift', [0.01, -0.02], start=10.0)
    np.testing.assert_allclose(fs.measure(9.0, X), X)  # not started
    np.testing.assert_allclose(fs.measure(10.0, X), X)  # zero at the start
    np.testing.assert_allclose(fs.measure(15.0, X), [1.05, 1.9], rtol=1e-14)


def test_sensor_noise_seeded_and_has_its_std():
    a = one('sensor', 'noise', [0.01, 0.0], seed=3)
    b = one('sensor', 'noise', [0.01, 0.0], seed=3)
    c = one('sensor', 'noise', [0.01, 0.0], seed=4)
    ya = np.array([a.measure(k * 0.005, X) for k in range(4000)])
    yb = np.array([b.measure(k * 0.005, X) for k in range(4000)])
    yc = np.array([c.measure(k * 0.005, X) for k in range(4000)])
    np.testing.assert_array_equal(ya, yb)  # same seed, same sequence
    assert not np.array_equal(ya, yc)
    np.testing.assert_array_equal(ya[:, 1], 2.0)  # sigma 0 on yaw
    assert np.std(ya[:, 0] - 1.0) == pytest.approx(0.01, rel=0.05)
    assert abs(np.mean(ya[:, 0] - 1.0)) < 0.01 * 4 / math.sqrt(4000)


def test_sensor_frozen_holds_value_at_start_per_axis():
    fs = one('sensor', 'frozen', [1, 0], start=1.0, duration=2.0)
    np.testing.assert_allclose(fs.measure(0.5, [0.1, 0.1]), [0.1, 0.1])
    np.testing.assert_allclose(fs.measure(1.0, [0.3, 0.3]), [0.3, 0.3])
    np.testing.assert_allclose(fs.measure(2.0, [0.7, 0.7]), [0.3, 0.7])  # pitch held, yaw live
    np.testing.assert_allclose(fs.measure(3.0, [0.9, 0.9]), [0.9, 0.9])  # ended


def test_sensor_dropout_probability_and_seed():
    fs = one('sensor', 'dropout', [0.25, 0.0], seed=11)
    n = 8000
    dropped = sum(fs.measure(k * 0.005, X) is None for k in range(n))
    assert dropped / n == pytest.approx(0.25, abs=4 * math.sqrt(0.25 * 0.75 / n))
    both = one('sensor', 'dropout', [0.2, 0.5], seed=1)
    p = 1 - (1 - 0.2) * (1 - 0.5)
    dropped = sum(both.measure(k * 0.005, X) is None for k in range(n))
    assert dropped / n == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / n))
    assert all(one('sensor', 'dropout', [1, 0]).measure(k, X) is None for k in range(10))
    again = one('sensor', 'dropout', [0.25, 0.0], seed=11)
    first = [fs2 is None for fs2 in (again.measure(k * 0.005, X) for k in range(50))]
    ref = one('sensor', 'dropout', [0.25, 0.0], seed=11)
    assert first == [r is None for r in (ref.measure(k * 0.005, X) for k in range(50))]


def test_actuator_additive_uses_vmax():
    u = one('actuator', 'additive', [0.3, 0.1]).actuate(0.0, [5.0, -2.0])
    np.testing.assert_allclose(u, [5.0 - 0.3 * 24.0, -2.0 - 0.1 * 15.0], rtol=1e-15)


def test_actuator_multiplicative_eq18():
    np.testing.assert_allclose(
        one('actuator', 'multiplicative', [0.3, 1.0]).actuate(0.0, [10.0, -4.0]),
        [7.0, 0.0],
        atol=1e-12,
    )


def test_actuator_stuck_holds_value_at_start():
    fs = one('actuator', 'stuck', [0, 1], start=2.0)
    np.testing.assert_allclose(fs.actuate(1.0, [1.0, 1.0]), [1.0, 1.0])
    np.testing.assert_allclose(fs.actuate(2.0, [2.0, 3.0]), [2.0, 3.0])
    np.testing.assert_allclose(fs.actuate(9.0, [5.0, -7.0]), [5.0, 3.0])


def test_component_additive_eq49_and_multiplicative():
    np.testing.assert_allclose(
        one('component', 'additive', [-0.4, 0.1]).damping(0.0, B_NOM), [0.4, 0.418], rtol=1e-14
    )
    np.testing.assert_allclose(
        one('component', 'multiplicative', [0.5, 0.5]).damping(0.0, B_NOM),
        [0.4, 0.159],
        rtol=1e-14,
    )
    # the paper's scenario: B = 0.5 B_nom, and no fault -> nominal
    np.testing.assert_allclose(FaultSet(V_MAX).damping(0.0, B_NOM), B_NOM)


def test_no_fault_is_identity_and_inputs_untouched():
    fs = FaultSet(V_MAX)
    y = np.array([0.3, -0.2])
    out = fs.measure(1.0, y)
    np.testing.assert_array_equal(out, y)
    assert out is not y
    np.testing.assert_array_equal(fs.actuate(1.0, [3.0, -1.0]), [3.0, -1.0])


# -- windows, book-keeping, composition -------------------------------------------------------
def test_window_is_half_open_and_permanent_when_zero():
    s = FaultSpec.create('sensor', 'additive', [0.2, 0.2], start=25.0, duration=5.0)
    assert not s.active_at(24.995) and s.active_at(25.0) and s.active_at(29.995)
    assert not s.active_at(30.0) and s.ended_at(30.0)
    p = FaultSpec.create('sensor', 'additive', [0.2, 0.2], start=25.0)
    assert p.active_at(1e9) and not p.ended_at(1e9) and p.end == math.inf
    # 200 Hz stamps in integer ns: step 5000 is the first active one
    assert [s.active_at(k * 5_000_000 / 1e9) for k in (4999, 5000)] == [False, True]
    # stamps converted as the node does (integer ns / 1e9) hit starts typed in decimal exactly
    assert all(
        FaultSpec.create('sensor', 'additive', [0, 0], start=float(f'{k * 0.005:.3f}')).active_at(
            k * 5_000_000 / 1e9
        )
        for k in range(0, 20000, 7)
    )


def test_composition_in_order_of_start_then_id():
    fs = FaultSet(V_MAX)
    fs.add(
        FaultSpec.create('sensor', 'multiplicative', [0.1, 0.1], start=20.0)
    )  # id 1, later start
    fs.add(FaultSpec.create('sensor', 'additive', [0.2, 0.2], start=10.0))  # id 2, acts first
    np.testing.assert_allclose(fs.measure(15.0, X), X + 0.2)
    np.testing.assert_allclose(fs.measure(25.0, X), 1.1 * (X + 0.2), rtol=1e-15)
    # equal starts: by id
    g = FaultSet(V_MAX)
    g.add(FaultSpec.create('actuator', 'additive', [0.1, 0.0], start=1.0))  # id 1 first
    g.add(FaultSpec.create('actuator', 'multiplicative', [0.5, 0.0], start=1.0))  # id 2
    np.testing.assert_allclose(g.actuate(2.0, [10.0, 0.0]), [(10.0 - 2.4) * 0.5, 0.0])
    # a bias started after a freeze adds on top of the frozen reading
    h = FaultSet(V_MAX)
    h.add(FaultSpec.create('sensor', 'frozen', [1, 1], start=1.0))
    h.add(FaultSpec.create('sensor', 'additive', [0.2, 0.0], start=2.0))
    h.measure(1.0, [0.5, 0.5])
    np.testing.assert_allclose(h.measure(3.0, [0.9, 0.9]), [0.7, 0.5])
    assert [f.id for f in fs.active(25.0)] == [2, 1]


def test_component_faults_compose_and_clip_at_zero():
    fs = FaultSet(V_MAX)
    fs.add(
        FaultSpec.create('component', 'additive', [-0.5, 0.0], start=0.0), nominal_damping=B_NOM
    )
    fs.add(FaultSpec.create('component', 'multiplicative', [0.5, 0.5], start=1.0))
    fs.add(
        FaultSpec.create('component', 'additive', [-0.8, -0.318], start=2.0), nominal_damping=B_NOM
    )
    np.testing.assert_allclose(fs.damping(0.5, B_NOM), [0.3, 0.318])
    np.testing.assert_allclose(fs.damping(1.5, B_NOM), [0.15, 0.159])
    np.testing.assert_allclose(fs.damping(2.5, B_NOM), [0.0, 0.0])  # 0.15 - 0.8 clipped


def test_ids_remove_expire_and_start_in_the_past_moves_to_now():
    fs = FaultSet(V_MAX)
    a = fs.add(FaultSpec.create('sensor', 'drift', [0.1, 0.0], start=0.0), now=40.0)
    b = fs.add(
        FaultSpec.create('sensor', 'additive', [0.2, 0.0], start=50.0, duration=1.0), now=40.0
    )
    assert (a.id, b.id) == (1, 2)
    assert a.spec.start == 40.0 and b.spec.start == 50.0
    np.testing.assert_allclose(fs.measure(41.0, [0.0, 0.0]), [0.1, 0.0])  # drift from "now"
    assert fs.expire(50.5) == [] and fs.expire(51.0) == [2]
    assert fs.remove([7]) == [] and len(fs) == 1
    assert fs.remove([]) == [1] and len(fs) == 0
    c = fs.add(FaultSpec.create('actuator', 'stuck', [1, 1]))
    assert c.id == 3  # ids never reused


# -- validation ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    'kwargs, match',
    [
        (dict(target='motor', model='additive', magnitude=[0.1, 0.1]), "unknown target 'motor'"),
        (dict(target='sensor', model='bogus', magnitude=[0.1, 0.1]), "unknown model 'bogus'"),
        (
            dict(target='actuator', model='drift', magnitude=[0.1, 0.1]),
            'does not apply to target actuator',
        ),
        (
            dict(target='component', model='stuck', magnitude=[1, 1]),
            'does not apply to target component',
        ),
        (dict(target='sensor', model='additive', magnitude=[0.1]), 'must have 2 values'),
        (dict(target='sensor', model='additive', magnitude=[0.1, 0.1, 0.1]), 'must have 2 values'),
        (dict(target='sensor', model='additive', magnitude=[math.nan, 0.1]), 'must be finite'),
        (dict(target='sensor', model='drift', magnitude=[math.inf, 0.1]), 'must be finite'),
        (dict(target='sensor', model='additive', magnitude=[1.5, 0.2]), r'must lie in \[0, 1\]'),
        (
            dict(target='sensor', model='multiplicative', magnitude=[-0.1, 0.2]),
            r'must lie in \[0, 1\]',
        ),
        (
            dict(target='actuator', model='additive', magnitude=[0.3, 1.01]),
            r'must lie in \[0, 1\]',
        ),
        (
            dict(target='actuator', model='multiplicative', magnitude=[-0.3, 0.3]),
            r'must lie in \[0, 1\]',
        ),
        (
            dict(target='component', model='multiplicative', magnitude=[1.2, 0.5]),
            r'must lie in \[0, 1\]',
        ),
        (dict(target='sensor', model='dropout', magnitude=[1.2, 0.0]), r'must lie in \[0, 1\]'),
        (dict(target='sensor', model='noise', magnitude=[-0.01, 0.0]), 'must be >= 0'),
        (dict(target='sensor', model='frozen', magnitude=[0.5, 0.0]), 'must be 0 or 1'),
        (dict(target='actuator', model='stuck', magnitude=[2, 0]), 'must be 0 or 1'),
        (
            dict(target='sensor', model='additive', magnitude=[0.1, 0.1], duration=-1.0),
            'duration must be',
        ),
        (
            dict(target='sensor', model='additive', magnitude=[0.1, 0.1], duration=math.nan),
            'duration must be',
        ),
        (
            dict(target='sensor', model='additive', magnitude=[0.1, 0.1], start=math.inf),
            'start must be finite',
        ),
        (dict(target='sensor', model='noise', magnitude=[0.1, 0.1], seed=-1), 'seed must'),
    ],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_invalid_specs_refused_with_reason(kwargs, match):
    with pytest.raises(FaultError, match=match):
        FaultSpec.create(**kwargs)


def test_fault_error_is_value_error_and_valid_ranges_accepted():
    assert issubclass(FaultError, ValueError)
    for target, models in MODELS.items():
        for model in models:
            mag = [1.0, 0.0] if model in ('frozen', 'stuck') else [0.0, 1.0]
            FaultSpec.create(target, model, mag)
    FaultSpec.create('sensor', 'drift', [-5.0, 3.0])  # any finite rate
    FaultSpec.create('SENSOR', ' Additive ', [0.2, 0.2])  # case and spaces tolerated


def test_component_additive_bound_needs_nominal():
    ok = FaultSpec.create('component', 'additive', [-0.8, -0.318])
    bad = FaultSpec.create('component', 'additive', [-0.81, 0.0])
    check_component_range(ok, B_NOM)
    with pytest.raises(FaultError, match='>= -B_nom'):
        check_component_range(bad, B_NOM)
    fs = FaultSet(V_MAX)
    with pytest.raises(FaultError, match='nominal damping not known'):
        fs.add(ok)
    with pytest.raises(FaultError, match='>= -B_nom'):
        fs.add(bad, nominal_damping=B_NOM)
    assert len(fs) == 0
    fs.add(bad, require_nominal=False)  # deferred check (schedule at start)
    assert len(fs) == 1
    with pytest.raises(FaultError):
        FaultSet([24.0, 0.0])


# -- schedule ---------------------------------------------------------------------------------
def test_schedule_compact_and_yaml_forms():
    s = parse_schedule_entry('sensor additive 0.2 0.2 25 0')
    assert (s.target, s.model, s.magnitude, s.start, s.duration, s.seed) == (
        'sensor',
        'additive',
        (0.2, 0.2),
        25.0,
        0.0,
        0,
    )
    s = parse_schedule_entry('sensor noise 0.01 0 3 2 42')
    assert (s.start, s.duration, s.seed) == (3.0, 2.0, 42)
    s = parse_schedule_entry(
        '{target: actuator, model: stuck, magnitude: [1, 0], start: 3, duration: 2}'
    )
    assert (s.target, s.model, s.magnitude, s.start, s.duration) == (
        'actuator',
        'stuck',
        (1.0, 0.0),
        3.0,
        2.0,
    )
    s = parse_schedule_entry(
        {'target': 'component', 'model': 'multiplicative', 'magnitude': [0.5, 0.5]}
    )
    assert s.start == 0.0


@pytest.mark.parametrize(
    'entry, match',
    [
        ('sensor additive 0.2', 'expected'),
        ('sensor additive a b 1', 'must be numbers'),
        ('sensor additive 0.2 0.2 nan', 'start must be finite'),
        ('sensor additive 0.2 0.2 1 -3', 'duration must be'),
        ('{target: sensor, model: additive}', "lacks 'magnitude'"),
        ('{target: sensor, model: additive, magnitude: 0.2}', 'must be a list'),
        ('{target: sensor, model: additive, magnitude: [0.2, 0.2], when: 3}', 'unknown keys'),
        ('{target: sensor', 'not valid YAML'),
    ],
)
def test_schedule_bad_entries(entry, match):
    with pytest.raises(FaultError, match=match):
        parse_schedule_entry(entry)


def test_schedule_example_file_parses():
    doc = yaml.safe_load((ROOT / 'heli_fault_injector/config/schedule_example.yaml').read_text())
    entries = doc['heli_fault_injector']['ros__parameters']['schedule']
    specs = [parse_schedule_entry(e) for e in entries]
    assert [(s.target, s.model) for s in specs] == [
        ('sensor', 'additive'),
        ('actuator', 'multiplicative'),
        ('component', 'multiplicative'),
        ('sensor', 'noise'),
    ]


# -- configuration and purity -----------------------------------------------------------------
def test_vmax_defaults_match_the_sim():
    inj = yaml.safe_load((ROOT / 'heli_fault_injector/config/injector.yaml').read_text())
    sim = yaml.safe_load((ROOT / 'heli_sim_node/config/sim.yaml').read_text())
    p = inj['heli_fault_injector']['ros__parameters']
    m = sim['heli_sim_node']['ros__parameters']['model']
    assert (p['v_max']['pitch'], p['v_max']['yaw']) == (m['v_max_p'], m['v_max_y'])
    d = sim['heli_sim_node']['ros__parameters']['damping']
    assert set(d) == {'pitch', 'yaw'}
    assert (p['damping_parameter']['pitch'], p['damping_parameter']['yaw']) == (
        'damping.pitch',
        'damping.yaw',
    )


def test_faults_core_does_not_import_rclpy():
    code = (
        'import sys, heli_fault_injector.faults; '
        "assert 'rclpy' not in sys.modules, 'rclpy imported'"
    )
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
