"""heli_record as a real process: records what a probe publishes, decodable without heli-ftc.

Phases as in ros2/examples' process tests: start, wait for the recorder's subscriptions, publish,
wait until every subscriber acknowledged, stop with a signal, check the exit code and the bag.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

TOPICS = ('/heli/ground_truth', '/heli/voltage_cmd', '/heli/fault_state', '/clock')

# A reader with plain rosbags only: heli-ftc's packages are off the path.
_READ = r"""
import importlib.util, json, sys
from pathlib import Path
assert importlib.util.find_spec('heli_interfaces') is None, 'heli_interfaces importable'
assert importlib.util.find_spec('heli_record') is None, 'heli_record importable'
from rosbags.highlevel import AnyReader
out = {'counts': {}, 'qos': {}, 'first': {}, 'times': []}
with AnyReader([Path(sys.argv[1])]) as r:
    for c in r.connections:
        out['qos'][c.topic] = [q.durability.name for q in c.ext.offered_qos_profiles]
    for c, ts, raw in r.messages():
        out['counts'][c.topic] = out['counts'].get(c.topic, 0) + 1
        out['times'].append(ts)
        m = r.deserialize(raw, c.msgtype)
        if c.topic not in out['first']:
            if c.msgtype == 'heli_interfaces/msg/FaultState':
                f = m.faults[0]
                out['first'][c.topic] = [f.id, f.description.target, f.description.model,
                                         list(map(float, f.description.magnitude)),
                                         f.description.start]
            elif c.msgtype == 'heli_interfaces/msg/MotorVoltages':
                out['first'][c.topic] = [m.header.stamp.sec, m.pitch, m.yaw]
            elif c.msgtype == 'sensor_msgs/msg/JointState':
                out['first'][c.topic] = [list(m.name), list(map(float, m.position))]
            else:
                out['first'][c.topic] = [m.clock.sec]
print(json.dumps(out))
"""


def read_without_packages(bag: Path) -> dict:
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'CMAKE_PREFIX_PATH')
    }
    res = subprocess.run(
        [sys.executable, '-c', _READ, str(bag)],
        env=env,
        cwd=bag.parent,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def _publishers(probe):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from heli_interfaces.msg import Fault, FaultDescription, FaultState, MotorVoltages

    node = probe.node
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    pubs = {
        '/heli/ground_truth': node.create_publisher(JointState, '/heli/ground_truth', 10),
        '/heli/voltage_cmd': node.create_publisher(MotorVoltages, '/heli/voltage_cmd', 10),
        '/heli/fault_state': node.create_publisher(FaultState, '/heli/fault_state', latched),
        '/clock': node.create_publisher(Clock, '/clock', 10),
    }
    # published before the recorder exists: it must still get it (transient-local)
    fs = FaultState(
        faults=[
            Fault(
                id=7,
                active=False,
                description=FaultDescription(
                    target='sensor',
                    model='additive',
                    magnitude=[0.2, 0.1],
                    start=25.0,
                    duration=0.0,
                ),
            )
        ]
    )
    pubs['/heli/fault_state'].publish(fs)

    def publish(i: int) -> None:
        js = JointState(name=['pitch', 'yaw'], position=[0.5 + i, -0.25])
        js.header.stamp.sec = i
        pubs['/heli/ground_truth'].publish(js)
        mv = MotorVoltages(pitch=float(i), yaw=-1.5)
        mv.header.stamp.sec = i
        pubs['/heli/voltage_cmd'].publish(mv)
        ck = Clock()
        ck.clock.sec = i
        pubs['/clock'].publish(ck)

    return pubs, publish


def _wait_recorder(probe, proc, pubs):
    """Until the recorder subscribed and every publisher has matched it
    (else the first is lost)."""
    ok = probe.spin_until(
        lambda: (
            not proc.alive()
            or all(
                any(
                    i.node_name == 'heli_record'
                    for i in probe.node.get_subscriptions_info_by_topic(t)
                )
                and pubs[t].get_subscription_count() >= 1
                for t in TOPICS
            )
        ),
        timeout=30,
    )
    assert ok and proc.alive(), proc.output()


def _acked(probe, pubs):
    from rclpy.duration import Duration

    for p in pubs.values():
        assert p.wait_for_all_acked(Duration(seconds=10))


@pytest.mark.parametrize(
    'storage,sig',
    [('mcap', signal.SIGINT), ('sqlite3', signal.SIGTERM)],
    ids=['mcap-sigint', 'sqlite3-sigterm'],
)
def test_record_then_read_with_plain_rosbags(graph, probe, tmp_path, storage, sig):
    pubs, publish = _publishers(probe)
    bag = tmp_path / 'bag'
    proc = graph.start('heli_record', '-o', str(bag), '--storage', storage)
    _wait_recorder(probe, proc, pubs)
    t_before = time.time_ns()
    n = 40
    for i in range(n):
        publish(i)
        probe.spin_for(0.005)
    _acked(probe, pubs)
    t_after = time.time_ns()
    assert proc.stop(sig=sig) == 0, proc.output()
    assert (bag / 'metadata.yaml').is_file()
    out = read_without_packages(bag)
    assert out['counts'] == {
        '/heli/ground_truth': n,
        '/heli/voltage_cmd': n,
        '/clock': n,
        '/heli/fault_state': 1,
    }
    assert out['first']['/heli/fault_state'] == [7, 'sensor', 'additive', [0.2, 0.1], 25.0]
    assert out['first']['/heli/voltage_cmd'] == [0, 0.0, -1.5]
    assert out['first']['/heli/ground_truth'] == [['pitch', 'yaw'], [0.5, -0.25]]
    assert out['qos']['/heli/fault_state'] == ['TRANSIENT_LOCAL']
    assert out['qos']['/heli/voltage_cmd'] == ['VOLATILE']
    # bag time = receive time on the recorder's (wall) clock, not the header stamps (0..39 s)
    recv = sorted(out['times'])
    assert t_before - 10**9 < recv[0] and recv[-1] < t_after + 10**9
    log = proc.output()
    assert 'closed' in log and '/heli/voltage_cmd: 40' in log


def test_kill9_then_reindex(graph, probe, tmp_path):
    """After kill -9 everything older than about one flush period (1 s) is recovered."""
    pubs, publish = _publishers(probe)
    bag = tmp_path / 'bag'
    proc = graph.start('heli_record', '-o', str(bag))
    _wait_recorder(probe, proc, pubs)
    n = 300  # about 3 s at 100 Hz
    for i in range(n):
        publish(i)
        probe.spin_for(0.01)
    _acked(probe, pubs)
    proc.kill()
    assert not (bag / 'metadata.yaml').exists()
    res = subprocess.run(
        ['heli_record', '--reindex', str(bag)],
        env=graph.env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    assert 'messages recovered' in res.stdout
    out = read_without_packages(bag)
    got = out['counts'].get('/heli/voltage_cmd', 0)
    # flush_period 1 s (+ scheduling margin) at 100 Hz
    assert got >= n - 100 * 1.6, out['counts']
    assert out['first']['/heli/voltage_cmd'] == [0, 0.0, -1.5]
    assert out['counts']['/heli/fault_state'] == 1


def test_duration_stops_by_itself(graph, tmp_path):
    bag = tmp_path / 'bag'
    proc = graph.start('heli_record', '-o', str(bag), '--duration', '1.0')
    proc.proc.wait(30)
    assert proc.proc.returncode == 0, proc.output()
    assert (bag / 'metadata.yaml').is_file()


def test_existing_output_refused(tmp_path, ros_env):
    res = subprocess.run(
        ['heli_record', '-o', str(tmp_path)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2
    assert 'exists already' in res.stderr and 'Traceback' not in res.stderr


def test_recorder_api_in_process(probe, tmp_path):
    """Recorder as a library node: start() / stop() programmatically, counts returned."""
    from heli_record.recorder import Recorder

    pubs, publish = _publishers(probe)
    rec = Recorder(tmp_path / 'bag', 'sqlite3', autostart=False, context=probe.context)
    probe.executor.add_node(rec)
    try:
        assert not (tmp_path / 'bag').exists()
        rec.start()
        assert probe.spin_until(lambda: all(pubs[t].get_subscription_count() >= 1 for t in TOPICS))
        for i in range(10):
            publish(i)
        assert probe.spin_until(
            lambda: (
                rec.sink.counts.get('/heli/voltage_cmd') == 10
                and rec.sink.counts.get('/heli/fault_state') == 1
            )
        )
        counts = rec.stop()
        assert counts == {
            '/heli/ground_truth': 10,
            '/heli/voltage_cmd': 10,
            '/clock': 10,
            '/heli/fault_state': 1,
        }
        assert (tmp_path / 'bag' / 'metadata.yaml').is_file()
        assert read_without_packages(tmp_path / 'bag')['counts'] == counts
    finally:
        probe.executor.remove_node(rec)
        rec.destroy_node()
