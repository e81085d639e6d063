"""heli_smc_controller across processes: one stamped answer per measurement, NaN dropped, stale
measurements -> motors off, live law switch, --help."""

from __future__ import annotations

import math
import subprocess

import pytest

from heli_common.wire.conversions import joint_state, stamp_to_ns

pytestmark = pytest.mark.ros

T0_NS = 100_000_000_000  # measurement stamps start at t = 100 s
DT_NS = 5_000_000


def test_help_works():
    out = subprocess.run(
        ['heli_smc_controller', '--help'], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0
    assert 'surface.c' in out.stdout and 'reference.profile' in out.stdout


def test_answers_each_measurement_with_its_stamp(graph, probe):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from heli_interfaces.msg import ControllerState, MotorVoltages

    node = graph.start('heli_smc_controller', params={'stale.periods': 100})
    cmds = probe.collect(MotorVoltages, '/heli/voltage_cmd')
    states = probe.collect(ControllerState, '/heli/controller_state')
    pub = probe.node.create_publisher(JointState, '/heli/measured_joint_states', 10)
    assert probe.spin_until(
        lambda: (
            pub.get_subscription_count() > 0
            and probe.node.count_publishers('/heli/voltage_cmd') > 0
        ),
        30,
    ), node.output()

    sent = []

    def send(k, pos):
        ns = T0_NS + k * DT_NS
        pub.publish(joint_state(ns, pos))
        sent.append(ns)
        return ns

    # 1. ping-pong: every valid measurement is answered once, with its own stamp
    for k in range(20):
        n_before = len(cmds)
        pos = [math.nan, 0.0] if k == 10 else [0.001 * k, 0.002 * k]
        ns = send(k, pos)
        if k == 10:
            probe.spin_for(0.2)  # the NaN: no answer may come
            assert all(stamp_to_ns(c.header.stamp) != ns for c in cmds), (
                'a NaN measurement was answered'
            )
            continue
        assert probe.spin_until(lambda: len(cmds) > n_before, 10), node.output()
        assert stamp_to_ns(cmds[-1].header.stamp) == ns
    assert probe.spin_until(lambda: len(states) >= 19, 10)
    answered = [stamp_to_ns(c.header.stamp) for c in cmds if stamp_to_ns(c.header.stamp) in sent]
    assert answered == [s for i, s in enumerate(sent) if i != 10]
    assert [stamp_to_ns(s.header.stamp) for s in states[:19]] == answered
    assert all(math.isfinite(c.pitch) and math.isfinite(c.yaw) for c in cmds)
    assert all(abs(c.pitch) <= 24.0 and abs(c.yaw) <= 15.0 for c in cmds)
    assert states[-1].law == 'super_twisting'
    assert list(states[-1].measured) == pytest.approx([0.019, 0.038])
    assert 'measurement dropped' in node.output()

    # 2. malformed (wrong names, short arrays) are dropped as well
    bad = JointState()
    bad.header.stamp.sec = 200
    bad.name = ['pitch', 'roll']
    bad.position = [0.0, 0.0]
    n_before = len(cmds)
    pub.publish(bad)
    bad2 = joint_state(T0_NS + 30 * DT_NS, [0.0, 0.0])
    bad2.position = [0.0]
    pub.publish(bad2)
    probe.spin_for(0.2)
    assert not any(stamp_to_ns(c.header.stamp) in (200 * 10**9, T0_NS + 30 * DT_NS) for c in cmds)

    # 3. stale: no measurement for stale.periods periods -> 0 V on both motors, repeatedly
    assert probe.spin_until(
        lambda: sum(stamp_to_ns(c.header.stamp) not in sent for c in cmds[n_before:]) >= 2, 10
    ), node.output()
    safe = [c for c in cmds[n_before:] if stamp_to_ns(c.header.stamp) not in sent]
    assert safe and all(c.pitch == 0.0 and c.yaw == 0.0 for c in safe)
    assert node.wait_for_output('motors off', 10)

    # 4. resume: the differentiator restarts at the new sample (no rate across the gap)
    n_states = len(states)
    ns = send(1000, [0.5, 0.5])
    assert probe.spin_until(lambda: len(states) > n_states, 10)
    assert stamp_to_ns(states[-1].header.stamp) == ns
    assert list(states[-1].rate_estimate) == [0.0, 0.0]

    # 5. live law switch through the parameter service
    client = probe.node.create_client(SetParameters, '/heli_smc_controller/set_parameters')
    assert client.wait_for_service(timeout_sec=10)
    req = SetParameters.Request()
    req.parameters = [Parameter('law', value='reaching_law').to_parameter_msg()]
    fut = client.call_async(req)
    assert probe.spin_until(fut.done, 10) and fut.result().results[0].successful
    req.parameters = [Parameter('surface.c', value=[-1.0, 2.0]).to_parameter_msg()]
    fut = client.call_async(req)
    assert probe.spin_until(fut.done, 10) and not fut.result().results[0].successful
    n_states = len(states)
    send(1001, [0.5, 0.5])
    assert probe.spin_until(lambda: len(states) > n_states, 10)
    assert states[-1].law == 'reaching_law'

    assert node.stop() == 0, node.output()
