"""heli_common.contract.graph (the graph contract), its rclpy adapter,
and the CDR layouts the bag reader uses."""

from __future__ import annotations

import random
import struct
import subprocess
import sys

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from heli_common.contract import graph
from heli_common.contract.errors import MalformedMessage
from heli_common.runtime import qos
from heli_common.wire import cdr
from heli_interfaces.msg import ControllerState, MotorVoltages

#: SPEC section 2, as written there
SPEC_TOPICS = {
    '/heli/joint_states': 'sensor_msgs/msg/JointState',
    '/heli/ground_truth': 'sensor_msgs/msg/JointState',
    '/heli/measured_joint_states': 'sensor_msgs/msg/JointState',
    '/heli/voltage_cmd': 'heli_interfaces/msg/MotorVoltages',
    '/heli/motor_voltages': 'heli_interfaces/msg/MotorVoltages',
    '/heli/controller_state': 'heli_interfaces/msg/ControllerState',
    '/heli/fault_state': 'heli_interfaces/msg/FaultState',
    '/heli/disturbance': 'geometry_msgs/msg/WrenchStamped',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/heli/reference': 'sensor_msgs/msg/JointState',
    '/heli/imu_raw': 'sensor_msgs/msg/Imu',
    '/heli/imu': 'sensor_msgs/msg/Imu',
    '/heli/fdi_state': 'heli_interfaces/msg/FdiState',
}


def test_pure_modules_import_no_ros():
    code = (
        'import sys, heli_common.contract.graph, heli_common.wire.cdr, '
        'heli_common.contract.errors, '
        'heli_bag.mcap, heli_score.columns; '
        'bad = [m for m in ("rclpy", "sensor_msgs", "std_msgs", "heli_interfaces") '
        'if m in sys.modules]; assert not bad, bad'
    )
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_topics_are_spec_section_2():
    assert {t.name: t.msgtype for t in graph.TOPICS.values()} == SPEC_TOPICS
    assert graph.FAULT_STATE_TOPIC.qos == graph.LOGGED  # transient-local (SPEC 2), with history
    assert graph.LOGGED.durability == 'transient_local' and graph.LOGGED.depth == 32
    assert (
        graph.private_name(graph.SIM_NODE, graph.SIM_MISSED_PERIODS)
        == '/heli_sim_node/missed_periods'
    )
    with pytest.raises(ValueError, match='not a node-private topic'):
        graph.private_name(graph.SIM_NODE, graph.JOINT_STATES)


def test_qos_profiles():
    keep_last = dict(history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    assert qos.FRESHEST == QoSProfile(depth=1, **keep_last)
    assert qos.DATA == QoSProfile(depth=200, **keep_last)
    assert qos.LATCHED == QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, **keep_last
    )
    assert qos.LOGGED == QoSProfile(
        depth=32, durability=DurabilityPolicy.TRANSIENT_LOCAL, **keep_last
    )
    assert qos.EVENTS == QoSProfile(depth=10)
    best = qos.profile(graph.QosSpec(5, 'best_effort'))
    assert best.reliability == ReliabilityPolicy.BEST_EFFORT and best.depth == 5


def _f64(raw: bytes, at: int, count: int) -> tuple[float, ...]:
    return struct.unpack_from(f'<{count}d', raw, 4 + at)


@pytest.mark.parametrize('seed', range(20))
def test_layouts_find_rclpy_fields(seed):
    rng = random.Random(seed)
    names = rng.choice([(), ('pitch', 'yaw'), ('yaw', 'pitch'), ('a', 'bb', 'ccc')])
    js = JointState()
    js.header.stamp.sec, js.header.frame_id = rng.randrange(2**31), 'f' * rng.randrange(6)
    js.name = list(names)
    js.position = [rng.uniform(-9, 9) for _ in names]
    js.velocity = [rng.uniform(-9, 9) for _ in names] if rng.random() < 0.5 else []
    raw = serialize_message(js)
    lay = cdr.joint_state_layout(raw)
    assert lay.names == names
    for field in ('position', 'velocity', 'effort'):
        at, count = lay.fields[field]
        assert _f64(raw, at, count) == pytest.approx(tuple(getattr(js, field)), abs=0)

    mv = MotorVoltages(pitch=rng.uniform(-24, 24), yaw=rng.uniform(-15, 15))
    mv.header.frame_id = 'x' * rng.randrange(6)
    raw = serialize_message(mv)
    lay = cdr.motor_voltages_layout(raw)
    assert (_f64(raw, *lay.fields['pitch']), _f64(raw, *lay.fields['yaw'])) == (
        (mv.pitch,),
        (mv.yaw,),
    )

    cs = ControllerState(law='l' * rng.randrange(1, 20))
    for name in graph.CONTROLLER_STATE_PAIRS:
        setattr(cs, name, [rng.uniform(-5, 5), rng.uniform(-5, 5)])
    raw = serialize_message(cs)
    lay = cdr.controller_state_layout(raw)
    assert lay.law == cs.law
    for name in graph.CONTROLLER_STATE_PAIRS:
        assert list(_f64(raw, *lay.fields[name])) == list(getattr(cs, name))
    with pytest.raises(MalformedMessage):
        cdr.controller_state_layout(raw[: lay.fields['setpoint'][0] + 4 + 16])
