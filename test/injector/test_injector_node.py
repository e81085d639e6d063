"""heli_fault_injector as a real process; the probe plays the sim and the controller.

Each exchange publishes one message and spins until its relay (same stamp) comes back, so no
test sleeps for a fixed time.
"""

from __future__ import annotations

import math
import subprocess

import pytest

pytestmark = pytest.mark.ros

INJECT, CLEAR = '/heli/fault_injector/inject', '/heli/fault_injector/clear'


class Rig:
    """Probe-side publishers, subscriptions and service clients around one injector process."""

    def __init__(self, probe, proc) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        from heli_interfaces.msg import FaultState, MotorVoltages
        from heli_interfaces.srv import ClearFaults, InjectFault

        self.probe, self.proc = probe, proc
        node = probe.node
        self.js_pub = node.create_publisher(JointState, '/heli/joint_states', 10)
        self.cmd_pub = node.create_publisher(MotorVoltages, '/heli/voltage_cmd', 10)
        self.measured = probe.collect(JointState, '/heli/measured_joint_states')
        self.motor = probe.collect(MotorVoltages, '/heli/motor_voltages')
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.states = probe.collect(FaultState, '/heli/fault_state', latched)
        self.inject_cli = node.create_client(InjectFault, INJECT)
        self.clear_cli = node.create_client(ClearFaults, CLEAR)
        ok = probe.spin_until(
            lambda: (
                self.inject_cli.service_is_ready()
                and self.clear_cli.service_is_ready()
                and self.js_pub.get_subscription_count() > 0
                and self.cmd_pub.get_subscription_count() > 0
                and node.count_publishers('/heli/measured_joint_states') > 0
                and node.count_publishers('/heli/motor_voltages') > 0
                and self.states
            ),
            timeout=30,
        )
        assert ok, f'injector not ready:\n{proc.output()}'

    # one message in, its relay out (None when the injector drops it)
    def measure(self, t: float, pitch: float, yaw: float, names=('pitch', 'yaw'), timeout=5.0):
        from sensor_msgs.msg import JointState

        msg = JointState(name=list(names), position=[float(pitch), float(yaw)])
        ns = round(t * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        n = len(self.measured)
        self.js_pub.publish(msg)
        got = self.probe.spin_until(lambda: len(self.measured) > n, timeout=timeout)
        if not got:
            return None
        out = self.measured[n]
        assert (out.header.stamp.sec, out.header.stamp.nanosec) == divmod(ns, 1_000_000_000)
        assert list(out.name) == ['pitch', 'yaw']
        return list(out.position)

    def command(self, t: float, pitch: float, yaw: float, timeout=5.0):
        from heli_interfaces.msg import MotorVoltages

        msg = MotorVoltages(pitch=float(pitch), yaw=float(yaw))
        ns = round(t * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        n = len(self.motor)
        self.cmd_pub.publish(msg)
        if not self.probe.spin_until(lambda: len(self.motor) > n, timeout=timeout):
            return None
        out = self.motor[n]
        assert (out.header.stamp.sec, out.header.stamp.nanosec) == divmod(ns, 1_000_000_000)
        return [out.pitch, out.yaw]

    def inject(self, target, model, magnitude, start=0.0, duration=0.0, seed=0):
        from heli_interfaces.msg import FaultDescription
        from heli_interfaces.srv import InjectFault

        req = InjectFault.Request(
            fault=FaultDescription(
                target=target,
                model=model,
                magnitude=[float(v) for v in magnitude],
                start=float(start),
                duration=float(duration),
                seed=seed,
            )
        )
        return self._call(self.inject_cli, req)

    def clear(self, ids=()):
        from heli_interfaces.srv import ClearFaults

        return self._call(self.clear_cli, ClearFaults.Request(ids=list(ids)))

    def _call(self, cli, req):
        fut = cli.call_async(req)
        assert self.probe.spin_until(fut.done, timeout=10), 'no service answer'
        return fut.result()

    def last_state(self):
        return [
            (f.id, f.description.target, f.description.model, f.active)
            for f in self.states[-1].faults
        ]


def start_injector(graph, probe, *args, params=None) -> Rig:
    proc = graph.start('heli_fault_injector', *args, params=params)
    return Rig(probe, proc)


def test_sensor_additive_and_actuator_multiplicative_relayed_with_stamps(graph, probe):
    rig = start_injector(graph, probe)
    assert rig.last_state() == []
    assert rig.measure(1.0, 0.5, -0.3) == [0.5, -0.3]
    assert rig.command(1.0, 10.0, -5.0) == [10.0, -5.0]

    res = rig.inject('sensor', 'additive', [0.2, 0.2])
    assert res.success and res.id == 1, res.message
    assert rig.measure(1.005, 0.5, -0.3) == pytest.approx([0.7, -0.1], abs=1e-12)
    # joints in another order are accepted; the relay is [pitch, yaw]
    assert rig.measure(1.010, -0.3, 0.5, names=('yaw', 'pitch')) == pytest.approx(
        [0.7, -0.1], abs=1e-12
    )
    assert rig.command(1.010, 10.0, -5.0) == [10.0, -5.0]  # sensor fault leaves voltages alone

    res = rig.inject('actuator', 'multiplicative', [0.3, 0.3])
    assert res.success and res.id == 2, res.message
    assert rig.command(1.015, 10.0, -5.0) == pytest.approx([7.0, -3.5], rel=1e-12)
    assert rig.measure(1.020, 0.5, -0.3) == pytest.approx([0.7, -0.1], abs=1e-12)
    assert probe.spin_until(
        lambda: (
            rig.last_state()
            == [(1, 'sensor', 'additive', True), (2, 'actuator', 'multiplicative', True)]
        ),
        5,
    )

    res = rig.clear([1])
    assert res.success and list(res.cleared) == [1], res.message
    assert rig.measure(1.025, 0.5, -0.3) == [0.5, -0.3]
    assert rig.command(1.025, 10.0, -5.0) == pytest.approx([7.0, -3.5], rel=1e-12)
    res = rig.clear()
    assert res.success and list(res.cleared) == [2]
    assert rig.command(1.030, 10.0, -5.0) == [10.0, -5.0]
    assert probe.spin_until(lambda: rig.last_state() == [], 5)
    assert rig.proc.stop() == 0


def test_scheduled_fault_switches_on_and_off_at_its_stamp_times(graph, probe, tmp_path):
    params = tmp_path / 'schedule.yaml'
    params.write_text(
        'heli_fault_injector:\n  ros__parameters:\n    schedule:\n'
        '      - "sensor additive 0.2 0.1 2.0 1.0"\n'
        '      - "{target: actuator, model: additive, magnitude: [0.5, 0.0], start: 2.5}"\n'
    )
    rig = start_injector(graph, probe, '--ros-args', '--params-file', str(params))
    assert rig.last_state() == [
        (1, 'sensor', 'additive', False),
        (2, 'actuator', 'additive', False),
    ]
    expect = {1.0: 0.0, 1.995: 0.0, 2.0: 0.2, 2.5: 0.2, 2.995: 0.2, 3.0: 0.0, 3.5: 0.0}
    for t, bias in expect.items():
        assert rig.measure(t, 1.0, 2.0) == pytest.approx(
            [1.0 + bias, 2.0 + bias / 2], abs=1e-12
        ), t
    assert rig.last_state() == [
        (2, 'actuator', 'additive', True)
    ]  # the sensor fault ended, dropped
    assert rig.command(3.5, 20.0, 1.0) == pytest.approx([20.0 - 0.5 * 24.0, 1.0])
    assert rig.command(2.495, 20.0, 1.0) == [20.0, 1.0]  # evaluated at the stamp, not "now"
    assert rig.proc.stop() == 0


@pytest.mark.parametrize(
    'bad',
    [
        # the refusal's wiring: the reason in the answer, nothing published, the relays go on;
        # every reason is checked on the core (test_injector_core.py), these two over DDS: one
        # of FaultSpec's checks and one the node's state decides (no sim reached)
        dict(target='sensor', model='additive', magnitude=[math.nan, 0.2], why='finite'),
        dict(
            target='component',
            model='additive',
            magnitude=[-0.1, 0.0],
            why='nominal damping not known',
        ),
    ],
    ids=lambda b: b['why'],
)
def test_bad_requests_refused_while_messages_keep_flowing(graph, probe, bad):
    rig = start_injector(graph, probe)
    why = bad.pop('why')
    assert rig.measure(1.0, 0.1, 0.2) == [0.1, 0.2]
    res = rig.inject(**bad)
    assert not res.success and why in res.message, res.message
    assert rig.measure(1.005, 0.1, 0.2) == [0.1, 0.2]
    assert rig.command(1.005, 1.0, 2.0) == [1.0, 2.0]
    assert rig.last_state() == []
    assert rig.proc.alive()


def test_malformed_messages_dropped_with_a_warning(graph, probe):
    rig = start_injector(graph, probe)
    assert rig.measure(1.0, 0.1, 0.2) == [0.1, 0.2]
    assert rig.measure(1.005, 0.1, 0.2, names=('pitch', 'roll'), timeout=1.0) is None
    assert rig.measure(1.010, math.nan, 0.2, timeout=1.0) is None
    assert rig.command(1.010, math.inf, 0.0, timeout=1.0) is None
    assert rig.measure(1.015, 0.1, 0.2) == [0.1, 0.2]
    assert rig.command(1.015, 1.0, 2.0) == [1.0, 2.0]
    assert rig.proc.alive()
    rig.proc.stop()
    out = rig.proc.output()
    assert 'dropped /heli/joint_states' in out and 'dropped /heli/voltage_cmd' in out


def test_stateful_models_over_dds(graph, probe):
    """A stuck actuator, then a dropout that zero-order-holds the last voltages *relayed* (the
    stuck ones). The models at the stamps (frozen, drift, stuck, dropout with and without the
    hold): test_relay.py."""
    rig = start_injector(graph, probe)
    assert rig.command(1.0, 3.0, 4.0) == [3.0, 4.0]
    assert rig.inject('actuator', 'stuck', [0, 1], start=2.0).success
    assert rig.measure(1.5, 0.1, 0.1) == [0.1, 0.1]
    assert rig.command(2.5, 5.0, 6.0) == [5.0, 6.0]
    assert rig.command(2.6, 7.0, 8.0) == [7.0, 6.0]
    assert rig.measure(5.0, 0.4, 0.4) == [0.4, 0.4]
    # a certain dropout: the measurement vanishes, the last motor voltages come back with its stamp
    assert rig.inject('sensor', 'dropout', [1.0, 0.0]).success
    n = len(rig.motor)
    assert rig.measure(5.005, 0.4, 0.4, timeout=1.0) is None
    assert probe.spin_until(lambda: len(rig.motor) > n, 5)
    zoh = rig.motor[n]
    assert (zoh.header.stamp.sec, zoh.header.stamp.nanosec, zoh.pitch, zoh.yaw) == (
        5,
        5_000_000,
        7.0,
        6.0,
    )
    assert rig.proc.stop() == 0


def test_damping_refused_then_unanswered_over_dds(graph, probe):
    """The adapter's side of the damping sync, against a sim stand-in in the probe's context
    (a real rclpy node with the damping parameters, read-only): the refusal's reasons reach the
    log and the held command is relayed; then, with the stand-in no longer spun, the request
    is abandoned after hold_timeout (2 s) and the held command relayed. (The policy itself:
    test_injector_core.py.)"""
    import time

    from rcl_interfaces.msg import ParameterDescriptor

    sim = probe.rclpy.create_node('fake_sim', context=probe.context)
    ro = ParameterDescriptor(read_only=True)
    sim.declare_parameter('damping.pitch', 0.8, ro)
    sim.declare_parameter('damping.yaw', 0.318, ro)
    probe.executor.add_node(sim)
    try:
        rig = start_injector(graph, probe, params={'sim_node': '/fake_sim'})
        assert probe.spin_until(
            lambda: 'nominal damping from /fake_sim: B = [0.8, 0.318]' in rig.proc.output(), 20
        ), rig.proc.output()
        assert rig.inject('component', 'multiplicative', [0.5, 0.5]).success
        assert rig.command(1.0, 3.0, 4.0) == [3.0, 4.0]  # held until the refusal came back
        assert probe.spin_until(lambda: 'refused damping [0.4, 0.159]' in rig.proc.output(), 5), (
            rig.proc.output()
        )
        assert 'read-only' in rig.proc.output()
        assert rig.clear().success

        probe.executor.remove_node(sim)  # the stand-in stops answering
        assert rig.inject('component', 'multiplicative', [0.25, 0.25]).success  # sent at once
        t0 = time.monotonic()
        assert rig.command(1.005, 5.0, 6.0) == [5.0, 6.0]
        assert time.monotonic() - t0 > 1.5  # it waited for the hold timeout
        out = rig.proc.output()
        assert 'did not answer a parameter request within 2 s; relaying 1 held command(s)' in out
        assert rig.proc.stop() == 0
    finally:
        sim.destroy_node()


def run_cli(env, *args, timeout=60):
    return subprocess.run(
        ['heli_fault', *args], env=env, capture_output=True, text=True, timeout=timeout
    )


def test_heli_fault_cli_exit_codes(graph, probe, ros_env):
    res = run_cli(
        ros_env,
        '--timeout',
        '1',
        'inject',
        '--target',
        'sensor',
        '--model',
        'additive',
        '--magnitude',
        '0.2',
        '0.2',
    )
    assert res.returncode == 3 and 'is heli_fault_injector running' in res.stderr, res.stderr
    rig = start_injector(graph, probe)
    res = run_cli(
        ros_env,
        'inject',
        '--target',
        'sensor',
        '--model',
        'additive',
        '--magnitude',
        '0.2',
        '0.2',
        '--start',
        '25',
        '--duration',
        '0',
    )
    assert res.returncode == 0 and 'fault 1' in res.stdout, res.stdout + res.stderr
    res = run_cli(
        ros_env, 'inject', '--target', 'sensor', '--model', 'additive', '--magnitude', 'nan', '0.2'
    )
    assert res.returncode == 1 and 'refused' in res.stderr and 'finite' in res.stderr, res.stderr
    res = run_cli(
        ros_env,
        'inject',
        '--target',
        'actuator',
        '--model',
        'multiplicative',
        '--magnitude',
        '0.3',
        '0.3',
        '--duration',
        '-2',
    )
    assert res.returncode == 1 and 'duration' in res.stderr, res.stderr
    res = run_cli(ros_env, 'list')
    assert res.returncode == 0 and 'sensor' in res.stdout and 'pending' in res.stdout, res.stdout
    res = run_cli(ros_env, 'clear', '42')
    assert res.returncode == 1 and '42' in res.stderr, res.stderr
    res = run_cli(ros_env, 'clear')
    assert res.returncode == 0 and '[1]' in res.stdout, res.stdout
    res = run_cli(ros_env, 'inject', '--target', 'sensor')  # bad command line
    assert res.returncode == 2
    assert rig.measure(1.0, 0.1, 0.2) == [0.1, 0.2]
    assert rig.proc.stop() == 0
