"""A bare rclpy realtime chain carrying the heli-ftc graph's traffic: the floor of its CPU.

The graph's eight loop topics a period, as the three nodes publish them with heli_record
recording (the IMU is on while /heli/imu has a reader), with the same message types, sizes and
QoS, pre-serialized (the bytes are built once), on the EventsExecutor, with realtime priority
on the same threads as the nodes (heli_common.system.rtsched), and no work besides:

    sim   200 Hz tick (heli_common.system.periodic): joint_states, ground_truth, imu_raw; reads
    volt relay joint_states -> measured; imu_raw -> imu; cmd -> volt
    ctrl  measured -> cmd, controller_state
    rec   a raw reader of all eight topics, as heli_record reads them (bytes kept, not written)

Topics are under /bare/ so that a graph on the same domain is not disturbed. Run one role per
process, same ROS_DOMAIN_ID: ``python benchmarks/bare_traffic.py sim|relay|ctrl|rec
[--priority 30]``; each runs until SIGINT/SIGTERM. ``bench_cpu.py`` starts them.
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState

from heli_common.contract import graph
from heli_common.runtime.node_main import init, make_executor, spin, teardown
from heli_common.runtime.qos import DATA, FRESHEST
from heli_common.system.periodic import PeriodicThread
from heli_common.system.rtsched import promote_loop_threads
from heli_common.wire.cdr import encode_joint_state, encode_motor_voltages
from heli_interfaces.msg import ControllerState, MotorVoltages

TOPICS = {
    'js': JointState,
    'gt': JointState,
    'imu_raw': Imu,
    'meas': JointState,
    'imu': Imu,
    'volt': MotorVoltages,
    'cmd': MotorVoltages,
    'state': ControllerState,
}

GRAPH_NAMES = {
    'js': graph.JOINT_STATES.name,
    'gt': graph.GROUND_TRUTH.name,
    'imu_raw': graph.IMU_RAW.name,
    'meas': graph.MEASURED_JOINT_STATES.name,
    'imu': graph.IMU_TOPIC.name,
    'volt': graph.MOTOR_VOLTAGES_TOPIC.name,
    'cmd': graph.VOLTAGE_CMD.name,
    'state': graph.CONTROLLER_STATE_TOPIC.name,
}


def _payloads() -> dict[str, bytes]:
    """One serialized message of each topic, the size the graph's are."""
    names = graph.JOINT_NAMES
    js = encode_joint_state(5_000_000, names, (0.5, 1.0))
    gt = encode_joint_state(5_000_000, names, (0.5, 1.0), (0.1, 0.2), (3.0, -2.0))
    imu = Imu()
    imu.header.frame_id = 'heli_imu'
    imu.orientation_covariance[0] = -1.0
    state = ControllerState()
    state.law = 'super_twisting'
    for field in graph.CONTROLLER_STATE_PAIRS:
        value = getattr(state, field, None)
        if value is not None and hasattr(value, '__len__') and len(value) == 2:
            setattr(state, field, [0.1, 0.2])
    volt = encode_motor_voltages(5_000_000, 3.0, -2.0)
    return {
        'js': js,
        'gt': gt,
        'imu_raw': serialize_message(imu),
        'meas': js,
        'imu': serialize_message(imu),
        'volt': volt,
        'cmd': volt,
        'state': serialize_message(state),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('role', choices=('sim', 'relay', 'ctrl', 'rec'))
    ap.add_argument('--priority', type=int, default=30)
    ap.add_argument(
        '--graph-names',
        action='store_true',
        help="the graph's topic names (/heli/...) instead of /bare/...: a bare role in place "
        'of a node, beside the real others (to tell where a node spends)',
    )
    args = ap.parse_args(argv)
    names = GRAPH_NAMES if args.graph_names else {k: f'/bare/{k}' for k in TOPICS}
    init()
    node = rclpy.create_node(f'bare_{args.role}')
    data = _payloads()
    pub = {}

    def out(name: str):
        pub[name] = node.create_publisher(TOPICS[name], names[name], DATA)
        return pub[name]

    def sub(name: str, callback, qos=FRESHEST) -> None:
        node.create_subscription(TOPICS[name], names[name], callback, qos, raw=True)

    tick = None
    kept: list[bytes] = []
    if args.role == 'sim':
        js, gt, imu = out('js'), out('gt'), out('imu_raw')

        def step() -> None:
            imu.publish(data['imu_raw'])
            js.publish(data['js'])
            gt.publish(data['gt'])

        sub('volt', lambda b: None)
        tick = PeriodicThread(0.005, step, name='bare_sim_tick', priority=args.priority)
    elif args.role == 'relay':
        meas, imu, volt = out('meas'), out('imu'), out('volt')
        sub('js', lambda b: meas.publish(data['meas']))
        sub('imu_raw', lambda b: imu.publish(data['imu']))
        sub('cmd', lambda b: volt.publish(data['volt']))
    elif args.role == 'ctrl':
        cmd, state = out('cmd'), out('state')

        def answer(b: bytes) -> None:
            cmd.publish(data['cmd'])
            state.publish(data['state'])

        sub('meas', answer)
    else:
        for name in TOPICS:
            sub(name, lambda b: kept.append(b) if len(kept) < 1000 else kept.clear(), DATA)
    if args.role != 'rec':
        promote_loop_threads(args.priority, node.context.get_domain_id())
    executor = make_executor()
    executor.add_node(node)
    if tick is not None:
        tick.start()
    try:
        spin(executor)
    except KeyboardInterrupt:
        pass
    finally:
        if tick is not None:
            tick.cancel()
        teardown(executor, [node])
    return 0


if __name__ == '__main__':
    sys.exit(main())
