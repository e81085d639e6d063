"""Process tests of heli_sim_node: the real console script over DDS, observed by a probe node.

Every test starts ``heli_sim_node`` with the ``graph`` fixture (its own process, its own domain)
and talks to it from the ``probe`` node. Lockstep tests answer each sample from the probe.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from heli_common.contract.params import load_params_file
from heli_model import model
from heli_model.plant import Plant, plant_params

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[2] / 'heli_sim_node' / 'config'
RES = 2 * np.pi / np.array([4096.0, 8192.0])
T_S_NS = 5_000_000


def nominal_params():
    return plant_params(load_params_file(CONFIG / 'sim.yaml', 'heli_sim_node'))


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def gt_arrays(msgs):
    """(stamps ns, positions (n,2), velocities (n,2), efforts (n,2)) of ground-truth messages."""
    return (
        np.array([stamp_ns(m) for m in msgs]),
        np.array([list(m.position) for m in msgs]),
        np.array([list(m.velocity) for m in msgs]),
        np.array([list(m.effort) for m in msgs]),
    )


class Answerer:
    """Closes the lockstep loop from the probe: answers each joint_states sample with law(msg)."""

    def __init__(self, probe, law):
        from sensor_msgs.msg import JointState

        from heli_interfaces.msg import MotorVoltages

        self.MotorVoltages = MotorVoltages
        self.law = law
        self.enabled = False
        self.samples: list = []
        self.pub = probe.node.create_publisher(MotorVoltages, '/heli/motor_voltages', 10)
        probe.node.create_subscription(JointState, '/heli/joint_states', self._on_sample, 10)

    def answer(self, msg, u=None) -> None:
        out = self.MotorVoltages()
        out.header.stamp = msg.header.stamp
        out.pitch, out.yaw = (float(v) for v in (self.law(msg) if u is None else u))
        self.pub.publish(out)

    def _on_sample(self, msg) -> None:
        self.samples.append(msg)
        if self.enabled:
            self.answer(msg)

    def start(self, probe, gt: list, timeout: float = 20.0) -> None:
        """Wait until both directions are matched, then answer the latest sample."""
        assert probe.spin_until(
            lambda: self.samples and gt and self.pub.get_subscription_count() > 0, timeout
        ), 'sim not discovered'
        self.enabled = True
        self.answer(self.samples[-1])


def start_sim(graph, **params):
    proc = graph.start('heli_sim_node', params=params)
    return proc


# -- realtime ------------------------------------------------------------------------------------
def test_realtime_rate_quantised_angles_and_ground_truth_follows_eqs_7_8(graph, probe):
    """200 Hz joint_states, encoder-quantised angles;
    ground truth = eqs 7-8 for the applied voltages."""
    from sensor_msgs.msg import JointState

    from heli_interfaces.msg import MotorVoltages

    u = (14.0, -3.0)
    js_times: list[float] = []
    js: list = []

    def on_js(msg):
        js_times.append(time.monotonic())
        js.append(msg)

    # deep reader history: the sim catching up missed periods sends bursts on a loaded machine
    probe.node.create_subscription(JointState, '/heli/joint_states', on_js, 1000)
    gt = probe.collect(JointState, '/heli/ground_truth')
    pub = probe.node.create_publisher(MotorVoltages, '/heli/motor_voltages', 10)
    cmd = MotorVoltages(pitch=u[0], yaw=u[1])
    probe.node.create_timer(0.02, lambda: pub.publish(cmd))
    sim = start_sim(graph)
    assert probe.spin_until(lambda: len(js) > 20, 20.0), sim.output()
    n0 = len(js)
    probe.spin_for(2.5)
    window = js[n0:]
    times = np.array(js_times[n0:])
    stamps = np.array([stamp_ns(m) for m in window])
    # arrival rate = samples per plant second (200, no gaps: below) x plant seconds per wall
    # second; the latter is the least-squares slope of plant time against arrival time, so a late
    # burst (the sim catching up missed periods on a loaded machine) does not bias it as end points
    # would
    slope = np.polyfit(times - times[0], (stamps - stamps[0]) * 1e-9, 1)[0]
    rate = 200.0 * slope
    print(
        f'joint_states rate {rate:.2f} Hz over {len(window)} samples '
        f'(end points: {(len(window) - 1) / (times[-1] - times[0]):.2f} Hz)'
    )
    assert 190.0 < rate < 210.0, rate
    assert np.all(np.diff(stamps) == T_S_NS)  # plant time, no gaps
    pos = np.array([list(m.position) for m in window])
    np.testing.assert_allclose(pos / RES, np.round(pos / RES), atol=1e-6)
    assert [list(m.name) for m in window[:1]] == [['pitch', 'yaw']]

    # ground truth: from the first sample after the command took hold, integrate eqs 7-8
    # independently (20 RK4 substeps per period, 10x finer than the sim) with the efforts the sim
    # reports as applied
    st, gp, gv, ge = gt_arrays(gt)
    assert np.all(np.diff(st) == T_S_NS)
    first = max(1, int(np.argmax(np.all(ge == u, axis=1))))
    assert np.all(ge[first:] == u) and len(ge) - first > 300, (first, len(ge))
    p = nominal_params()
    x = np.concatenate([gp[first - 1], gv[first - 1]])
    worst = 0.0
    for k in range(first, len(st)):
        x = model.rk4_step(p, x, ge[k], 0.005, substeps=20)
        worst = max(worst, float(np.max(np.abs(x[:2] - gp[k]))))
    print(
        f'realtime ground truth vs 20-substep RK4: worst {worst:.2e} rad over '
        f'{(len(st) - first) * 0.005:.2f} s'
    )
    assert worst < 1e-3, worst
    assert abs(gp[-1, 0] - gp[first, 0]) > 0.1  # it did move
    # encoder reading is the quantised truth of the same sample
    by_stamp = {stamp_ns(m): m for m in js}
    # the two readers are served on their own: the last sample both have, not gt's last
    k = max(i for i in range(len(st)) if st[i] in by_stamp)
    np.testing.assert_allclose(by_stamp[st[k]].position, model.quantize(gp[k], [4096, 8192]))
    assert sim.stop() == 0
    assert 'missed periods:' in sim.output()


def test_realtime_does_not_fall_behind_and_counts_missed_periods(graph, probe):
    """A stalled sim (SIGSTOP) catches up with the wall clock and reports the missed periods."""
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import UInt64

    js: list = []
    recv: list[float] = []
    probe.node.create_subscription(
        JointState,
        '/heli/joint_states',
        lambda m: (js.append(m), recv.append(time.monotonic())),
        10,
    )
    missed = probe.collect(
        UInt64,
        '/heli_sim_node/missed_periods',
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    )
    sim = start_sim(graph, command_timeout=0.0)
    assert probe.spin_until(lambda: len(js) > 20 and missed, 20.0), sim.output()
    before = missed[-1].data
    os.kill(sim.pid, signal.SIGSTOP)
    time.sleep(0.4)  # the stall under test, not a wait for a condition
    os.kill(sim.pid, signal.SIGCONT)
    assert probe.spin_until(lambda: missed and missed[-1].data >= before + 60, 10.0), [
        m.data for m in missed
    ]
    probe.spin_for(1.0)
    print(f'missed periods after a 0.4 s stall: {missed[-1].data - before}')
    # plant time in step with the wall clock: the offset receive time - stamp, at its minimum
    # (least queueing on the probe's side), is the same after the stall as before it; a sim that
    # silently fell behind would lag by the whole stall (0.4 s)
    offset = np.array(recv) - np.array([stamp_ns(m) for m in js]) * 1e-9
    late = np.array(recv) > recv[-1] - 0.5
    lag = float(offset[late].min() - offset[:20].min())
    print(f'plant time lag behind wall after catching up: {lag * 1e3:.1f} ms')
    assert abs(lag) < 0.1, lag
    assert sim.stop() == 0
    out = sim.output()
    assert 'missed periods:' in out and 'in the last second, stepped in catch-ups' in out


def test_safe_voltages_on_command_timeout_and_back(graph, probe):
    from sensor_msgs.msg import JointState

    from heli_interfaces.msg import MotorVoltages

    gt = probe.collect(JointState, '/heli/ground_truth')
    pub = probe.node.create_publisher(MotorVoltages, '/heli/motor_voltages', 10)
    cmd = MotorVoltages(pitch=10.0, yaw=2.0)
    sending = [True]
    probe.node.create_timer(0.01, lambda: sending[0] and pub.publish(cmd))
    sim = start_sim(graph, command_timeout=0.3, safe_voltages=[1.0, -1.0])
    applies = lambda e: lambda: gt and list(gt[-1].effort) == e  # noqa: E731
    assert probe.spin_until(applies([10.0, 2.0]), 20.0), sim.output()
    warned = sim.output().count('applying safe voltages')  # maybe once during discovery
    back = sim.output().count('commands are back')
    sending[0] = False
    assert probe.spin_until(applies([1.0, -1.0]), 3.0)
    assert probe.spin_until(
        lambda: sim.output().count('applying safe voltages') == warned + 1, 5.0
    )
    assert 'no command for' in sim.output()
    sending[0] = True
    assert probe.spin_until(applies([10.0, 2.0]), 3.0)
    assert probe.spin_until(lambda: sim.output().count('commands are back') == back + 1, 5.0)
    assert sim.stop() == 0


# -- lockstep ------------------------------------------------------------------------------------
def _law(msg):
    """A deterministic PD-like answer computed only from the message (so runs can be compared)."""
    th, ps = msg.position
    return (12.5 + 20.0 * (0.3 - th), 3.0 * (0.5 - ps))


def _lockstep_run(graph, probe_factory, seconds: float):
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    probe = probe_factory()
    gt = probe.collect(JointState, '/heli/ground_truth')
    clock = probe.collect(Clock, '/clock')
    ans = Answerer(probe, _law)
    dist = probe.node.create_publisher(WrenchStamped, '/heli/disturbance', 10)
    sim = start_sim(
        graph, mode='lockstep', stop_time=seconds, exit_at_stop=True, **{'lockstep.timeout': 0.3}
    )
    # before the loop closes the sim re-publishes sample 0 instead of stepping
    assert probe.spin_until(
        lambda: len(ans.samples) >= 2 and gt and dist.get_subscription_count(), 20.0
    ), sim.output()
    assert {stamp_ns(m) for m in ans.samples} == {0}
    w = WrenchStamped()
    w.header.stamp.nanosec = 500_000_000  # applies from t = 0.5 s on, whenever it arrives
    w.wrench.torque.y, w.wrench.torque.z = 0.05, -0.02
    dist.publish(w)
    probe.spin_for(0.2)
    ans.start(probe, gt)
    n = int(round(seconds / 0.005))
    assert probe.spin_until(lambda: not sim.alive(), 30.0), 'sim did not exit at stop_time'
    probe.spin_for(0.2)
    rc = sim.proc.returncode
    out = sim.output()
    probe.close()
    assert rc == 0, out
    assert 'stop time reached' in out
    # one sample per step; gt samples 0..n all present (sample 0 may repeat before the loop closed)
    uniq = {stamp_ns(m): m for m in gt}
    assert sorted(uniq) == [k * T_S_NS for k in range(n + 1)], (len(uniq), n)
    clocks = sorted({c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clock})
    assert clocks[-1] == n * T_S_NS and len(clocks) == n + 1
    return [uniq[k * T_S_NS] for k in range(n + 1)], out


def test_lockstep_deterministic_across_processes_and_equal_to_pure_plant(graph, probe_factory):
    runs = [_lockstep_run(graph, probe_factory, 1.0)[0] for _ in range(2)]
    a, b = (gt_arrays(r) for r in runs)
    for xa, xb in zip(a, b):
        np.testing.assert_array_equal(xa, xb)  # bit-identical, two separate sim processes
    # and the same as the pure Plant driven by the same law, disturbance from t = 0.5 s
    p = nominal_params()
    plant = Plant(p, rate_hz=200.0, substeps=2)
    states = [plant.x.copy()]
    for k in range(200):
        reading = plant.reading()
        u = _law(type('M', (), {'position': reading})())
        w = [0.05, -0.02] if plant.time_ns >= 500_000_000 else None
        plant.step(u, w)
        states.append(plant.x.copy())
    states = np.array(states)
    np.testing.assert_allclose(a[1], states[:, :2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a[2], states[:, 2:], rtol=0, atol=1e-12)


def test_lockstep_constant_voltages_follow_eqs_7_8(graph, probe):
    """Done-when check: constant voltages, manufacturer's parameters, 3 s, < 1e-3 rad."""
    from sensor_msgs.msg import JointState

    u = (14.0, -3.0)
    gt = probe.collect(JointState, '/heli/ground_truth')
    ans = Answerer(probe, lambda m: u)
    sim = start_sim(graph, mode='lockstep', stop_time=3.0, **{'lockstep.timeout': 0.3})
    ans.start(probe, gt)
    assert probe.spin_until(lambda: gt and stamp_ns(gt[-1]) == 600 * T_S_NS, 30.0), sim.output()
    assert sim.wait_for_output('stop time reached', 5.0)
    uniq = {stamp_ns(m): m for m in gt}
    st, gp, gv, ge = gt_arrays([uniq[k * T_S_NS] for k in range(601)])
    assert np.all(ge[1:] == u)
    p = nominal_params()
    x = np.zeros(4)
    err = [0.0]
    for k in range(1, 601):
        x = model.rk4_step(p, x, u, 0.005, substeps=20)
        err.append(float(np.max(np.abs(x[:2] - gp[k]))))
    print(f'lockstep ground truth vs 20-substep RK4: worst {max(err):.2e} rad over 3 s')
    assert max(err) < 1e-3, max(err)
    assert np.all(np.abs(gp[-1]) > 0.3)
    assert sim.alive()  # exit_at_stop false: stays up, stepping stopped
    assert sim.stop() == 0


def _set(probe, client, **values):
    from rclpy.parameter import Parameter

    fut = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
    assert probe.spin_until(fut.done, 10.0)
    return fut.result().results


def test_live_damping_change_via_parameter_service(graph, probe):
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState

    u = (14.0, -3.0)
    gt = probe.collect(JointState, '/heli/ground_truth')
    ans = Answerer(probe, lambda m: u)
    sim = start_sim(graph, mode='lockstep', **{'lockstep.timeout': 3.0})
    client = AsyncParameterClient(probe.node, 'heli_sim_node')
    assert client.wait_for_services(20.0)
    ans.start(probe, gt)
    assert probe.spin_until(lambda: len({stamp_ns(m) for m in gt}) > 100, 20.0)
    ans.enabled = False  # hold the loop: the sim waits for the answer to its latest sample
    probe.spin_for(0.1)
    last = gt[-1]
    results = _set(probe, client, **{'damping.pitch': 0.2, 'damping.yaw': 0.05})
    assert all(r.successful for r in results), [r.reason for r in results]
    fut = client.get_parameters(['damping.pitch', 'damping.yaw'])
    assert probe.spin_until(fut.done, 10.0)
    assert [v.double_value for v in fut.result().values] == [0.2, 0.05]
    assert stamp_ns(gt[-1]) == stamp_ns(last)  # nothing stepped meanwhile
    ans.enabled = True
    ans.answer(ans.samples[-1])
    k0 = stamp_ns(last)
    assert probe.spin_until(lambda: stamp_ns(gt[-1]) >= k0 + 100 * T_S_NS, 20.0)
    after = {stamp_ns(m): m for m in gt if stamp_ns(m) > k0}
    p = nominal_params()
    x0 = np.array([*last.position, *last.velocity])
    new = Plant(p.replace(b_p=0.2, b_y=0.05), rate_hz=200.0, substeps=2, x0=x0)
    old = Plant(p, rate_hz=200.0, substeps=2, x0=x0)
    for k in range(1, 101):
        new.step(u)
        old.step(u)
        m = after[k0 + k * T_S_NS]
        np.testing.assert_allclose([*m.position, *m.velocity], new.x, rtol=0, atol=1e-12)
    assert np.max(np.abs(new.x - old.x)) > 1e-2  # the change mattered
    assert sim.stop() == 0
    assert 'damping.pitch = 0.2' in sim.output()


def test_heli_fault_set_damping_sets_the_sims_damping(graph, probe, ros_env):
    """``heli_fault set-damping`` (msgs.set_request): the sim's damping changes; a negative
    value is refused by the CLI and the sim keeps the values it has."""
    import subprocess

    from rclpy.parameter_client import AsyncParameterClient

    sim = start_sim(graph, mode='lockstep')
    client = AsyncParameterClient(probe.node, 'heli_sim_node')
    assert client.wait_for_services(20.0)

    def heli_fault(*args):
        return subprocess.run(
            ['heli_fault', '--timeout', '20', 'set-damping', *args],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=60,
        )

    def damping():
        fut = client.get_parameters(['damping.pitch', 'damping.yaw'])
        assert probe.spin_until(fut.done, 10.0)
        return [v.double_value for v in fut.result().values]

    res = heli_fault('0.25', '0.5')
    assert res.returncode == 0, res.stdout + res.stderr
    assert damping() == [0.25, 0.5]
    res = heli_fault('-1', '0.5')
    assert res.returncode == 1 and 'refused' in res.stderr, res.stderr
    assert damping() == [0.25, 0.5]
    assert sim.stop() == 0


def test_bad_input_dropped_and_bad_parameters_refused(graph, probe):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState

    gt = probe.collect(JointState, '/heli/ground_truth')
    ans = Answerer(probe, lambda m: (12.0, 0.0))
    dist = probe.node.create_publisher(WrenchStamped, '/heli/disturbance', 10)
    sim = start_sim(graph, mode='lockstep', **{'lockstep.timeout': 3.0})
    client = AsyncParameterClient(probe.node, 'heli_sim_node')
    assert client.wait_for_services(20.0)
    ans.start(probe, gt)
    assert probe.spin_until(lambda: len({stamp_ns(m) for m in gt}) > 20, 20.0)
    ans.enabled = False
    probe.spin_for(0.1)
    held = stamp_ns(gt[-1])
    # NaN voltages answering the current sample: dropped, the sim keeps waiting
    ans.answer(ans.samples[-1], u=(float('nan'), 1.0))
    bad_w = WrenchStamped()
    bad_w.wrench.torque.y = float('inf')
    dist.publish(bad_w)
    assert probe.spin_until(lambda: 'dropped non-finite motor voltages' in sim.output(), 5.0)
    assert probe.spin_until(lambda: 'dropped non-finite disturbance' in sim.output(), 5.0)
    probe.spin_for(0.3)
    assert stamp_ns(gt[-1]) == held and sim.alive()
    # out-of-range parameters: refused with a reason, the old value stays, the node lives
    cases = {'damping.pitch': -1.0, 'model.m_heli': 0.0, 'substeps': 0, 'mode': 'fast'}
    for name, value in cases.items():
        (r,) = _set(probe, client, **{name: value})
        assert not r.successful, name
        assert r.reason, name
    (r,) = _set(probe, client, **{'model.m_heli': 0.0})
    assert 'm_heli' in r.reason and '> 0' in r.reason, r.reason
    (r,) = _set(probe, client, **{'damping.yaw': -0.5})
    assert 'damping.yaw' in r.reason, r.reason
    fut = client.get_parameters(['damping.pitch', 'model.m_heli'])
    assert probe.spin_until(fut.done, 10.0)
    assert [v.double_value for v in fut.result().values] == [0.8, 1.3872]
    # a valid answer steps again; the dropped NaN did not become the command
    ans.enabled = True
    ans.answer(ans.samples[-1])
    assert probe.spin_until(lambda: stamp_ns(gt[-1]) > held + 5 * T_S_NS, 10.0)
    assert all(list(m.effort) == [12.0, 0.0] for m in gt if stamp_ns(m) > held)
    assert sim.alive()
    assert sim.stop() == 0


@pytest.mark.parametrize(
    'params,expect',
    [
        ({'damping.pitch': -1.0}, 'damping.pitch'),
        ({'model.m_heli': 0.0}, 'm_heli must be > 0'),
        ({'safe_voltages': [1.0]}, 'safe_voltages must be 2 finite numbers'),
        ({'mode': 'fast'}, 'mode'),
        ({'rate_hz': 200}, '(floats need a decimal point, e.g. 1.0)'),
    ],
    ids=['negative-damping', 'zero-mass', 'short-list', 'unknown-mode', 'integer-for-float'],
)
def test_startup_refuses_bad_parameters(graph, params, expect):
    sim = start_sim(graph, **params)
    sim.proc.wait(30)
    assert sim.proc.returncode == 2, sim.output()
    assert expect in sim.output()
    if 'decimal point' in expect:  # the hint once, from run_node's one start-up error text
        assert sim.output().count(expect) == 1, sim.output()
    assert 'Traceback' not in sim.output()
