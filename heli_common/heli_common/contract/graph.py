"""The graph contract of SPEC section 2 as plain data: topics, message types, QoS, names.

Pure module (no rclpy, no message packages), so that the nodes, the experiment runner, the
stack, the recorder, the player and the rclpy-free bag reader all take the same table.
:mod:`heli_common.runtime.qos` turns the :class:`QosSpec` values into rclpy ``QoSProfile`` objects.

QoS of the loop:

* :data:`FRESHEST`: what a node of the loop reads its input with (the controller its
  measurements, the injector both relays, the sim its commands). Keep-last 1: a sample that a
  newer one overtook before the node got to it is replaced in the reader, so the node answers
  the newest input only, never a queue of old ones (realtime), and loses nothing in lockstep,
  where one sample is in flight at a time.
* :data:`DATA`: what the loop's writers offer. Reliable keep-last 200 (1 s at 200 Hz): a reader
  that falls behind for a moment (heli_record on a busy machine) still gets every sample.
* :data:`LATCHED`: state and counters, reliable transient-local depth 1 (late joiners get the
  latest).
* :data:`LOGGED`: the fault state, reliable transient-local depth 32: a late joiner gets the
  states so far (up to 32 changes), so a recorder that subscribed after a fault was injected
  records the same messages as one that was there from the start (the bag of a lockstep run is
  the same run after run).
* :data:`EVENTS`: reliable keep-last 10, for the topics outside the hot loop (reference, FDI).
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    'JOINT_NAMES',
    'CONTROLLER_STATE_PAIRS',
    'QosSpec',
    'FRESHEST',
    'DATA',
    'LATCHED',
    'LOGGED',
    'EVENTS',
    'Topic',
    'JOINT_STATE',
    'MOTOR_VOLTAGES',
    'CONTROLLER_STATE',
    'FAULT_STATE',
    'FDI_STATE',
    'IMU',
    'WRENCH_STAMPED',
    'CLOCK',
    'UINT64',
    'TIME_REFERENCE',
    'JOINT_STATES',
    'GROUND_TRUTH',
    'MEASURED_JOINT_STATES',
    'VOLTAGE_CMD',
    'MOTOR_VOLTAGES_TOPIC',
    'CONTROLLER_STATE_TOPIC',
    'FAULT_STATE_TOPIC',
    'DISTURBANCE',
    'CLOCK_TOPIC',
    'REFERENCE',
    'IMU_RAW',
    'IMU_TOPIC',
    'FDI_STATE_TOPIC',
    'TOPICS',
    'SIM_MISSED_PERIODS',
    'SIM_LATE_ANSWERS',
    'SIM_LOCKSTEP_TIMEOUTS',
    'SIM_TIME_REFERENCE',
    'SIM_TICK_GAP',
    'CONTROLLER_SKIPPED',
    'SIM_NODE',
    'INJECTOR_NODE',
    'CONTROLLER_NODE',
    'FDI_NODE',
    'RECORD_NODE',
    'PLAY_NODE',
    'INJECT_SERVICE',
    'CLEAR_SERVICE',
    'private_name',
]

#: joint names of every JointState of the graph, in the order of the ``[pitch, yaw]`` arrays
JOINT_NAMES = ('pitch', 'yaw')
#: ControllerState's float64[2] fields, in message order (heli_interfaces/msg/ControllerState.msg)
CONTROLLER_STATE_PAIRS = (
    'reference',
    'reference_rate',
    'reference_accel',
    'measured',
    'rate_estimate',
    'error',
    'error_rate',
    'sliding',
    'command_raw',
    'command',
    'setpoint',
)


class QosSpec(NamedTuple):
    """A keep-last QoS profile as plain data (rmw's policy names)."""

    depth: int
    reliability: str = 'reliable'  # 'reliable' | 'best_effort'
    durability: str = 'volatile'  # 'volatile' | 'transient_local'


FRESHEST = QosSpec(1)
DATA = QosSpec(200)
LATCHED = QosSpec(1, durability='transient_local')
LOGGED = QosSpec(32, durability='transient_local')
EVENTS = QosSpec(10)


class Topic(NamedTuple):
    """A topic of the graph: name, ROS type ``pkg/msg/Name``, the QoS its writer offers."""

    name: str
    msgtype: str
    qos: QosSpec


# message types
JOINT_STATE = 'sensor_msgs/msg/JointState'
MOTOR_VOLTAGES = 'heli_interfaces/msg/MotorVoltages'
CONTROLLER_STATE = 'heli_interfaces/msg/ControllerState'
FAULT_STATE = 'heli_interfaces/msg/FaultState'
FDI_STATE = 'heli_interfaces/msg/FdiState'
IMU = 'sensor_msgs/msg/Imu'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
CLOCK = 'rosgraph_msgs/msg/Clock'
UINT64 = 'std_msgs/msg/UInt64'
FLOAT64 = 'std_msgs/msg/Float64'
TIME_REFERENCE = 'sensor_msgs/msg/TimeReference'

# node names (defaults; all remappable)
SIM_NODE = 'heli_sim_node'
INJECTOR_NODE = 'heli_fault_injector'
CONTROLLER_NODE = 'heli_smc_controller'
FDI_NODE = 'heli_fdi_node'
RECORD_NODE = 'heli_record'
PLAY_NODE = 'heli_play'

# the topics of SPEC section 2
JOINT_STATES = Topic('/heli/joint_states', JOINT_STATE, DATA)
GROUND_TRUTH = Topic('/heli/ground_truth', JOINT_STATE, DATA)
MEASURED_JOINT_STATES = Topic('/heli/measured_joint_states', JOINT_STATE, DATA)
VOLTAGE_CMD = Topic('/heli/voltage_cmd', MOTOR_VOLTAGES, DATA)
MOTOR_VOLTAGES_TOPIC = Topic('/heli/motor_voltages', MOTOR_VOLTAGES, DATA)
CONTROLLER_STATE_TOPIC = Topic('/heli/controller_state', CONTROLLER_STATE, DATA)
FAULT_STATE_TOPIC = Topic('/heli/fault_state', FAULT_STATE, LOGGED)
DISTURBANCE = Topic('/heli/disturbance', WRENCH_STAMPED, DATA)
CLOCK_TOPIC = Topic('/clock', CLOCK, DATA)
REFERENCE = Topic('/heli/reference', JOINT_STATE, EVENTS)
IMU_RAW = Topic('/heli/imu_raw', IMU, DATA)
IMU_TOPIC = Topic('/heli/imu', IMU, DATA)
FDI_STATE_TOPIC = Topic('/heli/fdi_state', FDI_STATE, EVENTS)

#: every topic above, by name
TOPICS = {
    t.name: t
    for t in (
        JOINT_STATES,
        GROUND_TRUTH,
        MEASURED_JOINT_STATES,
        VOLTAGE_CMD,
        MOTOR_VOLTAGES_TOPIC,
        CONTROLLER_STATE_TOPIC,
        FAULT_STATE_TOPIC,
        DISTURBANCE,
        CLOCK_TOPIC,
        REFERENCE,
        IMU_RAW,
        IMU_TOPIC,
        FDI_STATE_TOPIC,
    )
}

# node-private topics (``~/name``: under the node's own name, /heli_sim_node/... by default)
SIM_MISSED_PERIODS = Topic('~/missed_periods', UINT64, LATCHED)
SIM_LATE_ANSWERS = Topic('~/late_answers', UINT64, LATCHED)
SIM_LOCKSTEP_TIMEOUTS = Topic('~/lockstep_timeouts', UINT64, LATCHED)
SIM_TIME_REFERENCE = Topic('~/time_reference', TIME_REFERENCE, LATCHED)
#: realtime: the longest interval between two ticks that stepped, over the last second (s)
SIM_TICK_GAP = Topic('~/tick_gap', FLOAT64, LATCHED)
CONTROLLER_SKIPPED = Topic('~/skipped_measurements', UINT64, LATCHED)

# services of the fault injector
INJECT_SERVICE = '/heli/fault_injector/inject'
CLEAR_SERVICE = '/heli/fault_injector/clear'


def private_name(node: str, topic: Topic) -> str:
    """Full name of node ``node``'s private topic (``~/x`` -> ``/node/x``), e.g. for a reader."""
    if not topic.name.startswith('~/'):
        msg = f'{topic.name} is not a node-private topic'
        raise ValueError(msg)
    return f'/{node}/{topic.name[2:]}'
