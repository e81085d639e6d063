"""The sim's one-state fast paths equal the old path bit for bit (issue 22; no rclpy, no DDS).

The old path is kept verbatim in ``old_sim_path.py`` (this folder): the plant's step and encoder
reading through the array functions, the IMU's array measurement, the old sample encoder. Long
randomized sequences (states, commands inside and beyond the limits, ±0, disturbances, parameter
changes, substeps, encoder resolutions, IMU settings) are run through both and compared as bytes:
states, applied voltages, readings, IMU draws and every serialized message. A one-ulp change
is caught (:func:`test_the_comparison_sees_one_ulp`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from old_sim_path import OldPlant, OldSampleEncoder, old_measure, old_sample_to_cdr

from heli_common.wire.imu_msg import sample_to_cdr
from heli_model.imu import ImuModel, ImuParams
from heli_model.plant import EndStops, Plant, plant_params
from heli_sim_node.defaults import sim_defaults
from heli_sim_node.loop import LoopConfig, Sample, SimLoop
from heli_sim_node.outputs import SampleEncoder
from heli_sim_node.params import configure_plant

P = 5_000_000


def bits(a) -> bytes:
    return np.asarray(a, dtype=float).tobytes()


def plants(values=None, **kw):
    """A new plant and an old one, alike."""
    v = sim_defaults() if values is None else values
    kw.setdefault('rate_hz', 200.0)
    kw.setdefault('substeps', 2)
    p = plant_params(v)
    return Plant(p, **kw), OldPlant(p, **kw)


def random_state(rng) -> np.ndarray:
    scale = rng.choice([0.1, 1.0, 4.0, 60.0])
    return np.array([*(rng.uniform(-scale, scale, 2)), *(rng.uniform(-3 * scale, 3 * scale, 2))])


def random_command(rng, kind: int):
    """Voltages in one of the forms the plant takes (ndarray, tuple, list), inside the limits,
    beyond them, or zeros of either sign."""
    r = rng.random()
    if r < 0.6:
        u = rng.uniform(-20.0, 20.0, 2)
    elif r < 0.85:
        u = rng.uniform(-100.0, 100.0, 2)
    elif r < 0.95:
        u = np.array([24.0, -15.0]) * rng.choice([-1.0, 1.0], 2)  # exactly at the limits
    else:
        u = np.array([-0.0, 0.0])
    return (u, tuple(u.tolist()), u.tolist())[kind % 3]


def random_torque(rng):
    r = rng.random()
    if r < 0.3:
        return None
    if r < 0.45:
        return np.zeros(2)
    if r < 0.55:
        return np.array([-0.0, 0.0])  # no disturbance, as the old path sees it
    if r < 0.65:
        return np.array([rng.uniform(-2, 2), 0.0])
    if r < 0.75:
        return tuple(rng.uniform(-2.0, 2.0, 2).tolist())  # a sequence, not an array
    if r < 0.8:
        return (0.0, -0.0)
    return rng.uniform(-2.0, 2.0, 2)


def assert_plants_equal(new: Plant, old: Plant) -> None:
    assert bits(new.x) == bits(old.x)
    assert bits(new.applied) == bits(old.applied)
    r_new, r_old = new.reading(), old.reading()
    assert r_new.shape == r_old.shape == (2,)
    assert bits(r_new) == bits(r_old)


# -- the plant ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ('substeps', 'counts', 'seed'),
    [(2, (4096, 8192), 1), (1, (4096, 8192), 2), (3, (1000, 3), 3), (2, (1, 65536), 4)],
)
def test_plant_step_and_reading_equal_the_old_path(substeps, counts, seed):
    rng = np.random.default_rng(seed)
    new, old = plants(substeps=substeps, counts_per_rev=counts)
    for i in range(6000):
        if i % 400 == 0:  # a fresh state from anywhere (large angles: the quantization's range)
            x = random_state(rng)
            new.x, old.x = x.copy(), x.copy()
        if i % 400 == 200:  # angles at -0, just below 0 (read -0), on half a resolution (ties)
            res = 2.0 * math.pi / np.asarray(new.counts_per_rev, dtype=float)
            x = new.x.copy()
            x[:2] = rng.choice([-0.0, -1e-9, 0.5 * res[0], -2.5 * res[1]], 2)
            new.x, old.x = x.copy(), x.copy()
            assert_plants_equal(new, old)
        if i == 3000:  # a damping change (component fault) and another resolution, as the node
            p = new.params.replace(b_p=0.31, b_y=0.9)
            new.set_params(p)
            old.set_params(p)
            new.set_counts((2048, 1024))
            old.set_counts((2048, 1024))
        u, w = random_command(rng, i), random_torque(rng)
        a_new, a_old = new.step(u, w), old.step(u, w)
        assert bits(a_new) == bits(a_old)
        assert new.k == old.k and new.time_ns == old.time_ns
        assert_plants_equal(new, old)


def test_the_array_paths_still_serve_end_stops_and_array_parameters():
    rng = np.random.default_rng(5)
    stops = EndStops(-0.7069, 0.7069)
    new, old = plants(end_stops=stops)
    for i in range(500):
        u, w = random_command(rng, i), random_torque(rng)
        new.step(u, w)
        old.step(u, w)
        assert_plants_equal(new, old)
    v = sim_defaults()
    p = plant_params(v).replace(b_p=np.array(0.8))  # a 0-d array: not a one-state float set
    new, old = Plant(p, rate_hz=200.0, substeps=2), OldPlant(p, rate_hz=200.0, substeps=2)
    for i in range(200):
        u = random_command(rng, i)
        new.step(u)
        old.step(u)
        assert_plants_equal(new, old)


def test_the_plant_refuses_what_it_refused():
    new, _ = plants()
    for u, w in (([math.nan, 0.0], None), ([1.0], None), ([0.0, 0.0], [math.inf, 0.0])):
        with pytest.raises(ValueError):
            new.step(u, w)
    assert new.k == 0


def test_the_comparison_sees_one_ulp():
    """The bit comparison is not vacuous: a state one ulp off shows after a step."""
    new, old = plants()
    x = np.array([0.3, 0.1, 0.2, -0.4])
    new.x, old.x = x.copy(), x.copy()
    old.x[2] = np.nextafter(old.x[2], 1.0)
    new.step(np.array([5.0, 1.0]))
    old.step(np.array([5.0, 1.0]))
    assert bits(new.x) != bits(old.x)


# -- the IMU ------------------------------------------------------------------------------------
def imu_values(**changes):
    return {**sim_defaults(), **{f'imu.{k}': v for k, v in changes.items()}}


IMU_CASES = {
    'defaults': {},
    'bias and noise': dict(
        gyro_noise=[0.01, 0.02, 0.003],
        accel_noise=[0.1, 0.0, 0.3],
        gyro_bias=[0.001, -0.002, 0.5],
        accel_bias=[-0.2, 0.1, 0.05],
        seed=123,
    ),
    'lever arm without centripetal terms': dict(lever_arm=[0.1, 0.0, -0.05], seed=9),
}


@pytest.mark.parametrize('case', sorted(IMU_CASES))
def test_imu_floats_equal_the_old_measurement_and_draws(case):
    params = ImuParams.from_mapping(imu_values(**IMU_CASES[case]))
    new, old = ImuModel(params), ImuModel(params)
    rng = np.random.default_rng(11)
    for i in range(5000):
        x = random_state(rng)
        if i % 97 == 0:
            x[0] = rng.choice([0.0, -0.0, math.pi, -math.pi / 2, 1e5 * rng.uniform(-1, 1)])
        got = new.measure_floats(x)
        assert got is not None
        ref = old_measure(old, x)
        assert bits(got[0]) == bits(ref.gyro) and bits(got[1]) == bits(ref.accel)
    assert bits(new.rng.standard_normal(4)) == bits(old.rng.standard_normal(4))  # same draws


def test_imu_with_centripetal_terms_takes_the_array_path():
    params = ImuParams.from_mapping(imu_values(lever_arm=[0.1, 0.0, 0.02], centripetal=True))
    model = ImuModel(params)
    assert model.measure_floats(np.zeros(4)) is None
    new, old = ImuModel(params), ImuModel(params)
    rng = np.random.default_rng(4)
    for _ in range(300):
        x, acc = random_state(rng), rng.uniform(-5, 5, 2)
        assert sample_to_cdr(new, 5 * P, x, acc) == old_sample_to_cdr(old, 5 * P, x, acc)


def test_imu_array_measurement_equals_the_old_one_on_batches():
    params = ImuParams.from_mapping(imu_values(**IMU_CASES['bias and noise']))
    new, old = ImuModel(params), ImuModel(params)
    rng = np.random.default_rng(8)
    x = np.stack([random_state(rng) for _ in range(64)])
    a, b = new.measure(x), old_measure(old, x)
    assert bits(a.gyro) == bits(b.gyro) and bits(a.accel) == bits(b.accel)
    a, b = new.measure(x[3]), old_measure(old, x[3])
    assert bits(a.gyro) == bits(b.gyro) and bits(a.accel) == bits(b.accel)


# -- the loop and its messages, as the node steps them ------------------------------------------
def loops(values, lockstep: bool = True):
    """A new loop (new plant) and an old one (old plant) from the sim's parameters."""

    def build(cls):
        return cls(
            plant_params(values),
            rate_hz=values['rate_hz'],
            substeps=values['substeps'],
            x0=values['initial_state'],
            counts_per_rev=(values['encoder.counts_pitch'], values['encoder.counts_yaw']),
        )

    cfg = LoopConfig.from_values(values)
    return (
        SimLoop(build(Plant), cfg, lockstep=lockstep, now_ns=0),
        SimLoop(build(OldPlant), cfg, lockstep=lockstep, now_ns=0),
    )


def effects_bytes(effects, encoder, with_imu=True):
    """The effects with every Sample replaced by its serialized messages."""
    out = []
    for e in effects:
        if isinstance(e, Sample):
            b = encoder.encode(e, with_imu)
            out.append(('sample', e.t_ns, b.clock, b.imu, b.joint_states, b.ground_truth))
        else:
            out.append(e)
    return out


@pytest.mark.parametrize(
    'imu', [{}, IMU_CASES['bias and noise'], dict(lever_arm=[0.1, 0, 0.02], centripetal=True)]
)
def test_lockstep_samples_serialize_to_the_old_bytes(imu):
    values = {**imu_values(**imu), 'mode': 'lockstep', 'initial_state': [0.2, -0.1, 0.0, 0.3]}
    new, old = loops(values)
    enc_new = SampleEncoder(ImuModel(ImuParams.from_mapping(values)), clock=True)
    enc_old = OldSampleEncoder(ImuModel(ImuParams.from_mapping(values)), clock=True)
    rng = np.random.default_rng(17)
    first = [new.open_loop(1), old.open_loop(1)]
    assert effects_bytes(first[0], enc_new) == effects_bytes(first[1], enc_old)
    # sample 0 again (a timeout before the loop closes): the same IMU draw, not a new one
    assert effects_bytes([new.sample()], enc_new) == effects_bytes([old.sample()], enc_old)
    for i in range(3000):
        now = (i + 1) * 1_000_000
        if i % 50 == 7:
            stamp = new.plant.time_ns + int(rng.integers(0, 4)) * P
            w = rng.uniform(-3, 3, 2) if rng.random() < 0.8 else (0.0, 0.0)
            a = new.disturbance(stamp, float(w[0]), float(w[1]), now)
            b = old.disturbance(stamp, float(w[0]), float(w[1]), now)
            assert a == b
        if i == 1500:  # a damping change while running (the injector's component fault)
            for lp in (new, old):
                configure_plant(lp.plant, {**values, 'damping.pitch': 0.4, 'damping.yaw': 0.6})
        u = random_command(rng, 0)
        if i % 333 == 5:
            u = np.array([math.nan, 1.0])  # dropped: the last valid command stays
        stamp = new.plant.time_ns if i % 41 else new.plant.time_ns + P  # some stamps are stale
        a = new.command(stamp, float(u[0]), float(u[1]), now)
        b = old.command(stamp, float(u[0]), float(u[1]), now)
        assert effects_bytes(a, enc_new) == effects_bytes(b, enc_old), i
        if i % 200 == 3:  # a timeout steps with the held command
            t = now + 1_050_000_000
            assert effects_bytes(new.timeout(t), enc_new) == effects_bytes(old.timeout(t), enc_old)
    assert new.plant.k == old.plant.k > 2900
    assert_plants_equal(new.plant, old.plant)


def test_realtime_ticks_serialize_to_the_old_bytes():
    values = {**sim_defaults(), 'mode': 'realtime'}
    new, old = loops(values, lockstep=False)
    enc_new = SampleEncoder(ImuModel(ImuParams.from_mapping(values)), clock=False)
    enc_old = OldSampleEncoder(ImuModel(ImuParams.from_mapping(values)), clock=False)
    rng = np.random.default_rng(23)
    now = 0
    for i in range(1500):
        now += int(rng.choice([P, P, P, 3 * P, P // 2]))
        if i % 5 == 0:
            u = random_command(rng, 0)
            new.command(0, float(u[0]), float(u[1]), now)
            old.command(0, float(u[0]), float(u[1]), now)
        a, b = new.tick(now, now), old.tick(now, now)
        assert effects_bytes(a, enc_new, i % 3 > 0) == effects_bytes(b, enc_old, i % 3 > 0)
    assert new.plant.k == old.plant.k > 1000
