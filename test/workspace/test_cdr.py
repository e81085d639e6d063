"""heli_common.wire.cdr against rclpy's own serialization, both ways,
on random and edge-case messages."""

from __future__ import annotations

import math
import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from heli_common.contract.errors import MalformedMessage
from heli_common.contract.graph import CONTROLLER_STATE_PAIRS
from heli_common.wire import cdr
from heli_interfaces.msg import ControllerState, MotorVoltages

NAMES = [
    (),
    ('pitch',),
    ('pitch', 'yaw'),
    ('yaw', 'pitch'),
    ('a', 'bb', 'ccc'),
    ('jöint', 'x' * 7),
]
FRAMES = ['', 'b', 'base', 'frame_1234567']


def _stamp(rng: random.Random) -> int:
    return rng.randrange(0, 2**31) * 1_000_000_000 + rng.randrange(0, 1_000_000_000)


def _js_msg(ns, frame, names, pos, vel, eff) -> JointState:
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    m.header.frame_id = frame
    m.name, m.position, m.velocity, m.effort = list(names), list(pos), list(vel), list(eff)
    return m


@pytest.mark.parametrize('seed', range(40))
def test_joint_state_both_ways(seed):
    rng = random.Random(seed)
    names = rng.choice(NAMES)
    n = len(names)
    pos = [rng.uniform(-1e3, 1e3) for _ in range(n)]
    vel = [rng.uniform(-10, 10) for _ in range(rng.choice([0, n]))]
    eff = [rng.uniform(-24, 24) for _ in range(rng.choice([0, n, n + 1]))]
    ns, frame = _stamp(rng), rng.choice(FRAMES)
    ours = cdr.encode_joint_state(ns, names, pos, vel, eff, frame)
    back = deserialize_message(ours, JointState)
    assert (back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec) == ns
    assert back.header.frame_id == frame and tuple(back.name) == names
    assert list(back.position) == pos and list(back.velocity) == vel and list(back.effort) == eff
    theirs = serialize_message(_js_msg(ns, frame, names, pos, vel, eff))
    assert cdr.decode_joint_state(theirs) == cdr.JointStateData(
        ns, frame, names, tuple(pos), tuple(vel), tuple(eff)
    )


def test_joint_state_codec_caches_follow_each_message():
    """The codec keeps the frame_id and names of the JointState it last decoded and encoded
    (the loop's all carry the same): a run of messages whose heads change, repeat and differ
    by one byte or by the name count is decoded and encoded as rclpy does, one by one."""
    rng = random.Random(3)
    heads = [(f, n) for f in FRAMES for n in NAMES] + [('', ('pitch', 'yax')), ('a', ('pitch',))]
    seq = [rng.choice(heads) for _ in range(300)] + [heads[5]] * 5 + heads
    for frame, names in seq:
        n = len(names)
        pos = [rng.uniform(-1, 1) for _ in range(n)]
        vel = [rng.uniform(-1, 1) for _ in range(rng.choice([0, n]))]
        ns = _stamp(rng)
        theirs = serialize_message(_js_msg(ns, frame, names, pos, vel, []))
        back = deserialize_message(
            cdr.encode_joint_state(ns, names, pos, vel, [], frame), JointState
        )
        # compared as messages: rclpy leaves CDR padding bytes unset
        assert back.header.frame_id == frame and tuple(back.name) == names
        assert list(back.position) == pos and list(back.velocity) == vel
        assert cdr.decode_joint_state(theirs) == cdr.JointStateData(
            ns, frame, names, tuple(pos), tuple(vel), ()
        )


def test_motor_voltages_fixed_offset_path_and_the_general_one_agree():
    """An empty frame_id is read at fixed offsets; any other frame_id, or bytes that only look
    like it, by the general reader: both as rclpy wrote them."""
    for frame in ['', 'a', 'abcd', 'x' * 9]:
        m = MotorVoltages(pitch=1.5, yaw=-2.25)
        m.header.stamp.sec, m.header.stamp.nanosec = 7, 11
        m.header.frame_id = frame
        assert cdr.decode_motor_voltages(serialize_message(m)) == (
            7_000_000_011,
            frame,
            1.5,
            -2.25,
        )
    with pytest.raises(MalformedMessage):  # big-endian encapsulation with the loop's length
        cdr.decode_motor_voltages(b'\x00\x00' + cdr.encode_motor_voltages(5, 1.0, 2.0)[2:])


@pytest.mark.parametrize('seed', range(20))
def test_motor_voltages_both_ways(seed):
    rng = random.Random(seed)
    ns, frame = _stamp(rng), rng.choice(FRAMES)
    p, y = rng.uniform(-24, 24), rng.choice([rng.uniform(-15, 15), math.inf])
    ours = cdr.encode_motor_voltages(ns, p, y, frame)
    back = deserialize_message(ours, MotorVoltages)
    assert (back.pitch, back.yaw, back.header.frame_id) == (p, y, frame)
    m = MotorVoltages(pitch=p, yaw=y)
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    m.header.frame_id = frame
    assert cdr.decode_motor_voltages(serialize_message(m)) == (ns, frame, p, y)


def test_nan_voltages_decode_as_nan():
    d = cdr.decode_motor_voltages(cdr.encode_motor_voltages(5, math.nan, 1.0))
    assert math.isnan(d.pitch) and d.yaw == 1.0


@pytest.mark.parametrize('law', ['', 'pid', 'super_twisting', 'boundary_layer'])
@pytest.mark.parametrize('frame', FRAMES)
def test_controller_state(law, frame):
    rng = random.Random(len(law) * 7 + len(frame))
    pairs = [(rng.uniform(-5, 5), rng.uniform(-5, 5)) for _ in CONTROLLER_STATE_PAIRS]
    age = rng.uniform(0.0, 0.01)
    raw = cdr.encode_controller_state(123_456_789_012, frame, law, pairs, True, age)
    m = deserialize_message(raw, ControllerState)
    assert (m.law, m.header.frame_id, m.saturated, m.measurement_age) == (law, frame, True, age)
    assert m.header.stamp.sec == 123 and m.header.stamp.nanosec == 456_789_012
    for name, pair in zip(CONTROLLER_STATE_PAIRS, pairs):
        assert list(getattr(m, name)) == list(pair), name


def test_controller_state_age_defaults_to_nan():
    raw = cdr.encode_controller_state(
        1, '', 'pid', [(0.0, 0.0)] * len(CONTROLLER_STATE_PAIRS), False
    )
    assert math.isnan(deserialize_message(raw, ControllerState).measurement_age)


@pytest.mark.parametrize('frame', FRAMES)
def test_imu_both_ways(frame):
    from sensor_msgs.msg import Imu

    rng = random.Random(len(frame))
    parts = [tuple(rng.uniform(-9, 9) for _ in range(n)) for n in (4, 9, 3, 9, 3, 9)]
    raw = cdr.encode_imu(7_000_000_123, frame, *parts)
    m = deserialize_message(raw, Imu)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (7, 123, frame)
    q = m.orientation
    assert (q.x, q.y, q.z, q.w) == parts[0]
    assert (m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z) == parts[2]
    assert list(m.linear_acceleration_covariance) == list(parts[5])
    # (Fast CDR leaves padding bytes as they were: compare values, not bytes)
    assert cdr.decode_imu(serialize_message(m)) == (7_000_000_123, frame, *parts)


def test_sim_imu_bytes_equal_the_typed_message():
    """The sim publishes sample_to_cdr; readers of /heli/imu_raw see sample_to_message."""
    from sensor_msgs.msg import Imu

    from heli_common.wire.imu_msg import sample_to_cdr, sample_to_message
    from heli_model.imu import ImuModel, ImuParams

    params = ImuParams.from_mapping(
        {
            'imu.gyro_noise': [0.002, 0.003, 0.004],
            'imu.accel_noise': [0.05, 0.06, 0.07],
            'imu.gyro_bias': [0.0, 0.01, 0.0],
            'imu.accel_bias': [0.0, 0.0, 0.1],
            'imu.lever_arm': [0.0, 0.0, 0.0],
            'imu.centripetal': False,
            'imu.g': 9.81,
            'imu.seed': 3,
        }
    )
    x = [0.3, -1.2, 0.5, 0.1]
    raw = sample_to_cdr(ImuModel(params), 5_000_000, x)
    assert deserialize_message(raw, Imu) == sample_to_message(ImuModel(params), 5_000_000, x)


def test_clock():
    m = deserialize_message(cdr.encode_clock(7_000_000_123), Clock)
    assert (m.clock.sec, m.clock.nanosec) == (7, 123)


def test_message_fields_match_the_codec():
    """A field added to ControllerState must be added to the codec too."""
    fields = list(ControllerState.get_fields_and_field_types())
    assert fields == ['header', 'law', *CONTROLLER_STATE_PAIRS, 'saturated', 'measurement_age']


@pytest.mark.parametrize(
    'bad',
    [
        b'',
        b'\x00\x01\x00\x00',
        b'\x01\x00\x00\x00' + b'\x00' * 40,
        cdr.encode_joint_state(1, ('pitch', 'yaw'), (1.0, 2.0))[:-3],
        cdr.encode_joint_state(1, ('pitch', 'yaw'), (1.0, 2.0))[:20],
        b'\x00\x01\x00\x00' + b'\x00' * 8 + b'\xff\xff\xff\x7f' + b'\x00' * 8,
    ],
)
def test_malformed_bytes_are_refused(bad):
    with pytest.raises(MalformedMessage):
        cdr.decode_joint_state(bad)
    with pytest.raises(MalformedMessage):
        cdr.decode_motor_voltages(bad[:14])
