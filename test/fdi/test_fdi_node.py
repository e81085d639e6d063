"""heli_fdi_node over DDS: a probe publishes measured angles, IMU readings and commands stamp by
stamp (lockstep style) and reads /heli/fdi_state back."""

import math
import subprocess

import pytest

from heli_common.wire.conversions import joint_state, ns_to_stamp, stamp_to_ns
from heli_model.model import HeliParams, equilibrium_voltages

pytestmark = pytest.mark.ros

PERIOD_NS = 5_000_000
G = 9.81


def test_help():
    out = subprocess.run(['heli_fdi_node', '--help'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'usage' in out.stdout.lower() and 'fdi.window' in out.stdout


def _imu(ns):
    from sensor_msgs.msg import Imu

    msg = Imu()
    ns_to_stamp(ns, msg.header.stamp)
    msg.linear_acceleration.z = -G
    return msg


def _cmd(ns, u):
    from heli_interfaces.msg import MotorVoltages

    msg = MotorVoltages()
    ns_to_stamp(ns, msg.header.stamp)
    msg.pitch, msg.yaw = float(u[0]), float(u[1])
    return msg


def test_node_publishes_state_from_topics_and_isolates_an_encoder_bias(graph, probe):
    from sensor_msgs.msg import Imu, JointState

    from heli_interfaces.msg import FdiState, MotorVoltages
    from heli_robustness.fdi_loop import fdi_defaults

    proc = graph.start('heli_fdi_node')
    node = probe.node
    states = probe.collect(FdiState, '/heli/fdi_state')
    pub_y = node.create_publisher(JointState, '/heli/measured_joint_states', 10)
    pub_imu = node.create_publisher(Imu, '/heli/imu', 10)
    pub_u = node.create_publisher(MotorVoltages, '/heli/voltage_cmd', 10)
    assert probe.spin_until(
        lambda: (
            all(p.get_subscription_count() > 0 for p in (pub_y, pub_imu, pub_u))
            and node.count_publishers('/heli/fdi_state') > 0
        ),
        timeout=30,
    ), proc.output()

    nominal = HeliParams.from_mapping(fdi_defaults(), prefix='model.')
    u_eq = equilibrium_voltages(nominal, 0.0)  # holds θ = 0 at rest: every residual is zero
    n_ok, n_fault = 200, 60
    for k in range(n_ok + n_fault):
        ns = k * PERIOD_NS
        if k > 0:
            pub_u.publish(_cmd(ns - PERIOD_NS, u_eq))
        if k == 50:  # malformed input is dropped, the node keeps going
            bad = joint_state(ns, [math.nan, 0.0])
            pub_y.publish(bad)
        pitch = 0.0 if k < n_ok else 0.2
        pub_y.publish(joint_state(ns, [pitch, 0.0]))
        pub_imu.publish(_imu(ns))
        assert probe.spin_until(lambda: len(states) > k, timeout=10), (k, proc.output())

    # one state per sample, stamped with the measurement's stamp
    assert [stamp_to_ns(m.header.stamp) for m in states] == [
        k * PERIOD_NS for k in range(n_ok + n_fault)
    ]
    assert all(m.mode == '' for m in states)  # the standalone node, not a controller mode
    assert not any(m.detected for m in states[:n_ok])
    last = states[-1]
    assert last.detected and stamp_to_ns(last.detect_time) == n_ok * PERIOD_NS
    assert last.location == 'sensor' and list(last.axes) == [True, False]
    assert last.bias[0] == pytest.approx(0.2, abs=0.02)
    assert list(last.channels) == [
        'angle_pitch',
        'angle_yaw',
        'rate_pitch',
        'rate_yaw',
        'model_pitch',
        'model_yaw',
    ]
    assert len(last.residuals) == len(last.statistics) == 6
    assert last.threshold == pytest.approx(5.97, abs=0.01)
    assert proc.alive()
    assert proc.stop() == 0
    assert 'dropped joint state' in proc.output()
