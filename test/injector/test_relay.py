"""Pure tests of heli_fault_injector.relay (the three relays) and heli_fault_injector.params:
messages serialized and decoded as the node does (heli_common.wire.cdr), faults from a real
FaultSet, judged by the bytes returned. No rclpy, no DDS (test_injector_node.py checks the
node's wiring of these over DDS)."""

from __future__ import annotations

import math

import pytest

from heli_common.wire.cdr import (
    decode_imu,
    decode_joint_state,
    decode_motor_voltages,
    encode_imu,
    encode_joint_state,
    encode_motor_voltages,
)
from heli_common.wire.conversions import joint_state_arrays
from heli_fault_injector import relay
from heli_fault_injector.faults import FaultSet, FaultSpec

V_MAX = (24.0, 15.0)


def faults(*specs: dict) -> FaultSet:
    fs = FaultSet(V_MAX)
    for spec in specs:
        fs.add(FaultSpec.create(**spec))
    return fs


def sample(t, position, velocity=(), effort=(), names=('pitch', 'yaw'), frame='base'):
    """A /heli/joint_states sample as the node has it: bytes, decoded, [pitch, yaw] arrays."""
    data = encode_joint_state(round(t * 1e9), names, position, velocity, effort, frame)
    msg = decode_joint_state(data)
    pos, vel = joint_state_arrays(msg, need_velocity=len(msg.velocity) > 0)
    return data, msg, pos, vel


def measure(fs, t, position, velocity=(), effort=(), names=('pitch', 'yaw'), last=None):
    data, msg, pos, vel = sample(t, position, velocity, effort, names)
    return relay.joint_states(data, msg, pos, vel, fs, last)


def command(t, pitch, yaw, frame='base'):
    data = encode_motor_voltages(round(t * 1e9), pitch, yaw, frame)
    return data, decode_motor_voltages(data)


# -- /heli/joint_states -> /heli/measured_joint_states ---------------------------------------
def test_no_sensor_fault_relays_the_same_bytes():
    for fs in (faults(), faults(dict(target='actuator', model='additive', magnitude=[0.5, 0]))):
        data, msg, pos, vel = sample(1.0, (0.5, -0.3))
        out = relay.joint_states(data, msg, pos, vel, fs)
        assert out.data is data and out.hold is None


def test_no_sensor_fault_another_layout_is_re_encoded_in_the_sims_order():
    """Joints in another order, or with velocity and effort: the same values, [pitch, yaw]."""
    out = measure(faults(), 1.0, (-0.3, 0.5), (2.0, 1.0), (20.0, 10.0), names=('yaw', 'pitch'))
    got = decode_joint_state(out.data)
    assert got.name == ('pitch', 'yaw') and got.position == (0.5, -0.3)
    assert got.velocity == (1.0, 2.0) and got.effort == (10.0, 20.0)
    assert (got.stamp_ns, got.frame_id) == (1_000_000_000, 'base')


def test_a_sensor_fault_changes_the_angles_and_keeps_velocity_effort_stamp_and_frame():
    fs = faults(dict(target='sensor', model='additive', magnitude=[0.2, 0.1], start=1.0))
    before = measure(fs, 0.995, (0.5, -0.3), (1.0, 2.0), (10.0, 20.0))
    assert decode_joint_state(before.data).position == (0.5, -0.3)  # not active yet
    out = measure(fs, 1.0, (-0.3, 0.5), (2.0, 1.0), (20.0, 10.0), names=('yaw', 'pitch'))
    got = decode_joint_state(out.data)
    assert got.name == ('pitch', 'yaw')
    assert got.position == pytest.approx((0.7, -0.2), abs=1e-15)
    assert got.velocity == (1.0, 2.0) and got.effort == (10.0, 20.0)
    assert (got.stamp_ns, got.frame_id, out.hold) == (1_000_000_000, 'base', None)
    # effort that does not match the names is not relayed (as before the relay was pure)
    got = decode_joint_state(measure(fs, 1.0, (0.5, -0.3), (), (1.0,)).data)
    assert got.effort == () and got.velocity == ()


def test_stateful_sensor_models_at_the_message_stamps():
    """Frozen holds the value of the fault's first message; drift grows from its start."""
    fs = faults(
        dict(target='sensor', model='frozen', magnitude=[1, 0], start=2.0, duration=1.0),
        dict(target='sensor', model='drift', magnitude=[0.0, 0.5], start=4.0),
    )
    angles = lambda t, y: decode_joint_state(measure(fs, t, (y, y)).data).position
    assert angles(1.5, 0.1) == (0.1, 0.1)
    assert angles(2.0, 0.2) == (0.2, 0.2)
    assert angles(2.5, 0.3) == (0.2, 0.3)
    assert angles(3.0, 0.4) == (0.4, 0.4)  # the frozen window ended
    assert angles(5.0, 0.4) == pytest.approx((0.4, 0.9), abs=1e-12)


def test_a_dropout_with_and_without_the_zero_order_hold():
    fs = faults(dict(target='sensor', model='dropout', magnitude=[1.0, 0.0], start=5.0))
    last = decode_motor_voltages(encode_motor_voltages(4_995_000_000, 7.0, 6.0, 'old'))
    assert measure(fs, 5.005, (0.4, 0.4)) == relay.Measured(None, None)  # hold off / no command
    out = measure(fs, 5.005, (0.4, 0.4), last=last)
    assert out.data is None
    assert out.hold == last._replace(stamp_ns=5_005_000_000, frame_id='base')
    assert measure(fs, 4.995, (0.4, 0.4), last=last).hold is None  # before the window: relayed


# -- /heli/imu_raw -> /heli/imu --------------------------------------------------------------
IMU = dict(
    orientation=(0.0, 0.1, 0.2, 0.97),
    orientation_covariance=tuple(0.01 * i for i in range(9)),
    angular_velocity=(0.3, -0.2, 0.1),
    angular_velocity_covariance=tuple(0.02 * i for i in range(9)),
    linear_acceleration=(0.5, 0.6, 9.8),
    linear_acceleration_covariance=tuple(0.03 * i for i in range(9)),
)


def imu_sample(t, **change):
    fields = {**IMU, **change}
    data = encode_imu(round(t * 1e9), 'imu', *fields.values())
    return data, decode_imu(data)


def test_imu_without_an_imu_fault_is_the_same_bytes():
    fs = faults(dict(target='sensor', model='additive', magnitude=[0.2, 0.2]))
    data, msg = imu_sample(1.0)
    assert relay.imu(data, msg, fs) is data


def test_an_imu_fault_acts_on_q_and_r_only():
    fs = faults(dict(target='imu', model='additive', magnitude=[0.05, -0.1], start=1.0))
    data, msg = imu_sample(0.995)
    assert relay.imu(data, msg, fs) == data  # not active yet: re-encoded, unchanged
    data, msg = imu_sample(1.0)
    got = decode_imu(relay.imu(data, msg, fs))
    assert got.angular_velocity == pytest.approx((0.3, -0.15, 0.0), abs=1e-15)
    assert got.angular_velocity[0] == 0.3
    assert got._replace(angular_velocity=msg.angular_velocity) == msg  # nothing else changed


def test_non_finite_gyro_rates_are_refused():
    assert relay.imu_refusal(imu_sample(1.0)[1]) is None
    for bad in ((math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf)):
        assert relay.imu_refusal(imu_sample(1.0, angular_velocity=bad)[1]) == (
            'non-finite gyro rates'
        )


# -- /heli/voltage_cmd -> /heli/motor_voltages -----------------------------------------------
def test_voltages_without_an_actuator_fault_are_the_same_message_and_bytes():
    fs = faults(dict(target='sensor', model='additive', magnitude=[0.2, 0.2]))
    data, msg = command(1.0, 10.0, -5.0)
    out, out_data = relay.voltages(data, msg, fs)
    assert out is msg and out_data is data


def test_actuator_faults_at_the_command_stamp():
    fs = faults(
        dict(target='actuator', model='multiplicative', magnitude=[0.3, 0.3], start=1.0),
        dict(target='actuator', model='stuck', magnitude=[0, 1], start=2.0),
    )
    data, msg = command(0.995, 10.0, -5.0)
    assert relay.voltages(data, msg, fs)[0] == msg
    data, msg = command(1.0, 10.0, -5.0)
    out, out_data = relay.voltages(data, msg, fs)
    assert (out.pitch, out.yaw) == pytest.approx((7.0, -3.5), rel=1e-15)
    assert decode_motor_voltages(out_data) == out
    assert (out.stamp_ns, out.frame_id) == (1_000_000_000, 'base')
    # stuck holds the yaw of its first command, after the multiplicative (order of start)
    assert relay.voltages(*command(2.0, 10.0, 4.0), fs)[0].yaw == pytest.approx(2.8)
    assert relay.voltages(*command(2.5, 10.0, 8.0), fs)[0].yaw == pytest.approx(2.8)


def test_non_finite_voltages_are_refused_with_the_old_text():
    assert relay.voltage_refusal(command(1.0, 1.0, 2.0)[1]) is None
    for p, y in ((math.inf, 0.0), (1.0, math.nan), (-math.inf, math.inf)):
        msg = command(1.0, p, y)[1]
        assert relay.voltage_refusal(msg) == f'non-finite voltages [{p}, {y}]'
    assert relay.voltage_refusal(command(1.0, math.inf, 0.0)[1]) == (
        'non-finite voltages [inf, 0.0]'
    )


# -- parameters ------------------------------------------------------------------------------
def test_param_float_reads_numbers_only():
    from rcl_interfaces.msg import ParameterType, ParameterValue

    from heli_fault_injector.msgs import param_float as f

    assert f(ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.8)) == 0.8
    got = f(ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=2))
    assert got == 2.0 and isinstance(got, float)
    assert f(ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='0.8')) is None
    assert f(ParameterValue()) is None  # not set


def test_every_parameter_of_injector_yaml_is_declared():
    from pathlib import Path

    import yaml

    from heli_common.runtime.node_main import REALTIME_HOUSEKEEPING_NICE, REALTIME_PRIORITY
    from heli_fault_injector.params import INJECTOR_SPECS

    root = Path(__file__).resolve().parents[2]
    raw = yaml.safe_load((root / 'heli_fault_injector/config/injector.yaml').read_text())

    def names(tree, prefix=''):
        for k, v in tree.items():
            if isinstance(v, dict):
                yield from names(v, f'{prefix}{k}.')
            else:
                yield prefix + k

    declared = {s.name for s in [*INJECTOR_SPECS, REALTIME_PRIORITY, REALTIME_HOUSEKEEPING_NICE]}
    assert set(names(raw['heli_fault_injector']['ros__parameters'])) <= declared | {'schedule'}
