"""heli_play on small bags written here (heli_bag's BagWriter, MCAP and sqlite3): the source's
topics and order (pure), then the process over DDS: --topics, --clock, --rate, --loop, the exit
codes and the one-line errors."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

from heli_bag.errors import BagReadError
from heli_bag.source import BagSource, wall_offset
from heli_bag.typestore import heli_typestore
from heli_bag.writer import BagWriter
from heli_common.contract.graph import JOINT_STATE, MOTOR_VOLTAGES

CLOCK = 'rosgraph_msgs/msg/Clock'
T0 = 1_700_000_000_000_000_000  # bag timestamps: wall-clock-like ns
PERIOD = 10_000_000  # 100 Hz
N = 100  # 1 s of bag time


def _bytes(msgtype: str, i: int) -> bytes:
    """CDR of message ``i`` of a topic (values that tell the messages apart)."""
    store = heli_typestore()
    types = store.types
    stamp = types['builtin_interfaces/msg/Time'](sec=i, nanosec=0)
    if msgtype == MOTOR_VOLTAGES:
        msg = types[MOTOR_VOLTAGES](
            header=types['std_msgs/msg/Header'](stamp=stamp, frame_id=''), pitch=float(i), yaw=-1.5
        )
    elif msgtype == CLOCK:
        msg = types[CLOCK](clock=stamp)
    else:
        import numpy as np

        msg = types[JOINT_STATE](
            header=types['std_msgs/msg/Header'](stamp=stamp, frame_id=''),
            name=['pitch', 'yaw'],
            position=np.array([0.01 * i, 0.0]),
            velocity=np.zeros(2),
            effort=np.zeros(2),
        )
    return bytes(store.serialize_cdr(msg, msgtype))


def make_bag(path: Path, storage: str) -> Path:
    """1 s at 100 Hz of /heli/voltage_cmd and /clock; /heli/ground_truth every 5th period."""
    sink = BagWriter(path, storage, heli_typestore())
    for topic, msgtype in (
        ('/heli/voltage_cmd', MOTOR_VOLTAGES),
        ('/clock', CLOCK),
        ('/heli/ground_truth', JOINT_STATE),
    ):
        sink.add_topic(topic, msgtype)
    for i in range(N):
        ts = T0 + i * PERIOD
        sink.write('/clock', ts, _bytes(CLOCK, i))
        sink.write('/heli/voltage_cmd', ts + 1000, _bytes(MOTOR_VOLTAGES, i))
        if i % 5 == 0:
            sink.write('/heli/ground_truth', ts + 2000, _bytes(JOINT_STATE, i))
    sink.close()
    return path


@pytest.fixture(params=['mcap', 'sqlite3'])
def bag(request, tmp_path):
    return make_bag(tmp_path / f'bag_{request.param}', request.param)


def test_source_lists_topics_and_yields_the_stored_bytes_in_time_order(bag):
    src = BagSource(bag)
    try:
        assert [(t.topic, t.msgtype, t.count) for t in src.tracks] == [
            ('/clock', CLOCK, N),
            ('/heli/ground_truth', JOINT_STATE, N // 5),
            ('/heli/voltage_cmd', MOTOR_VOLTAGES, N),
        ]
        got = list(src.messages())
        assert [ts for _, ts, _ in got] == sorted(ts for _, ts, _ in got)
        assert src.start_ns == T0 and src.duration_ns == (N - 1) * PERIOD + 1000
        mv = [raw for topic, _, raw in got if topic == '/heli/voltage_cmd']
        assert mv == [_bytes(MOTOR_VOLTAGES, i) for i in range(N)]
    finally:
        src.close()
    only = BagSource(bag, ['/heli/voltage_cmd'])
    assert [t.topic for t in only.tracks] == ['/heli/voltage_cmd']
    only.close()
    assert [t.topic for t in BagSource(bag, exclude=['/clock']).tracks] == [
        '/heli/ground_truth',
        '/heli/voltage_cmd',
    ]
    with pytest.raises(ValueError, match=r'not in the bag: /nope \(it has /clock'):
        BagSource(bag, ['/nope'])
    assert wall_offset(T0 + 3 * 10**9, T0, 2.0) == pytest.approx(1.5)


def test_publisher_qos_follows_the_recorded_publishers():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    from heli_bag.source import Track
    from heli_play.player import playback_qos

    def qos(rel, dur, depth):
        t = QosTime(0, 0)
        return Qos(QosHistory.KEEP_LAST, depth, rel, dur, t, t, QosLiveliness.AUTOMATIC, t, False)

    latched = qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 1)
    plain = qos(QosReliability.RELIABLE, QosDurability.VOLATILE, 10)
    lossy = qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE, 5)
    p = playback_qos(Track('/heli/fault_state', 'x/msg/Y', (latched,), 1))
    assert (p.reliability, p.durability, p.depth) == (
        ReliabilityPolicy.RELIABLE,
        DurabilityPolicy.TRANSIENT_LOCAL,
        1,
    )
    p = playback_qos(Track('/a', 'x/msg/Y', (latched, plain), 1))
    assert (p.reliability, p.durability, p.depth) == (
        ReliabilityPolicy.RELIABLE,
        DurabilityPolicy.VOLATILE,
        100,
    )
    p = playback_qos(Track('/a', 'x/msg/Y', (plain, lossy), 1))
    assert p.reliability == ReliabilityPolicy.BEST_EFFORT
    p = playback_qos(Track('/a', 'x/msg/Y', (), 1))  # no profiles stored: reliable, volatile
    assert (p.reliability, p.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)


def test_source_refuses_missing_and_corrupt_bags(tmp_path, bag):
    with pytest.raises(BagReadError, match='no such bag folder'):
        BagSource(tmp_path / 'absent')
    (tmp_path / 'notabag').mkdir()
    with pytest.raises(BagReadError, match='not a readable rosbag2 bag'):
        BagSource(tmp_path / 'notabag')
    # the storage file cut in the middle: refused at open or while reading, never a traceback
    store = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
    data = store.read_bytes()
    store.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagReadError):
        src = BagSource(bag)
        list(src.messages())


def _run(args, env, timeout=60):
    return subprocess.run(
        ['heli_play', *args], env=env, capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.ros
def test_cli_errors_are_one_line_and_exit_codes(tmp_path, ros_env):
    bag = make_bag(tmp_path / 'bag', 'mcap')
    res = _run(['--help'], ros_env)
    assert res.returncode == 0 and '--rate' in res.stdout and '--loop' in res.stdout
    for args, code, text in (
        (['--rate', '0', str(bag)], 2, 'must be a number > 0'),
        (['--rate', 'x', str(bag)], 2, 'must be a number > 0'),
        ([], 2, 'BAG'),
        ([str(bag), '--topics', '/nope'], 2, 'not in the bag: /nope'),
        ([str(tmp_path / 'absent')], 1, 'no such bag folder'),
    ):
        res = _run(args, ros_env)
        assert res.returncode == code, (args, res.stderr)
        assert text in res.stderr and 'Traceback' not in res.stderr, res.stderr
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [\n')
    res = _run([str(bag)], ros_env)
    assert res.returncode == 1 and 'Traceback' not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


@pytest.mark.ros
def test_topics_clock_and_rate(graph, probe, bag):
    """--topics plays only those, --clock publishes the bag times (the bag's /clock is left out),
    --rate 4 plays 1 s of bag time in about 0.25 s."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from heli_interfaces.msg import MotorVoltages

    mv, clock, gt, recv = [], [], [], []
    probe.node.create_subscription(
        MotorVoltages,
        '/heli/voltage_cmd',
        lambda m: (mv.append(m), recv.append(time.monotonic())),
        1000,
    )
    probe.node.create_subscription(Clock, '/clock', clock.append, 1000)
    probe.node.create_subscription(JointState, '/heli/ground_truth', gt.append, 1000)
    proc = graph.start(
        'heli_play',
        str(bag),
        '--topics',
        '/heli/voltage_cmd',
        '--clock',
        '--rate',
        '4',
        '--wait-for-subscribers',
        '30',
    )
    assert probe.spin_until(lambda: len(mv) == N and not proc.alive(), timeout=60), proc.output()
    assert proc.stop() == 0
    assert [m.pitch for m in mv] == [float(i) for i in range(N)]
    assert gt == []  # not in --topics
    # one /clock per message, the message's bag time (not the bag's own /clock: sec = i)
    stamps = [c.clock.sec * 10**9 + c.clock.nanosec for c in clock]
    assert stamps == [T0 + i * PERIOD + 1000 for i in range(N)]
    span = recv[-1] - recv[0]
    print(f'--rate 4: 0.99 s of bag time received over {span:.3f} s')
    assert 0.99 / 4 * 0.9 < span < 0.99 / 4 + 0.15  # not earlier than due; late by < 150 ms
    out = proc.output()
    assert 'played 100 messages of 1 topics' in out and 'bag time' in out


@pytest.mark.ros
@pytest.mark.parametrize(
    'storage,sig',
    [('sqlite3', signal.SIGTERM), ('mcap', signal.SIGINT)],
    ids=['sqlite3-sigterm', 'mcap-sigint'],
)
def test_loop_repeats_until_stopped_and_exits_0(graph, probe, tmp_path, storage, sig):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from heli_interfaces.msg import MotorVoltages

    bag = make_bag(tmp_path / 'bag', storage)
    mv = probe.collect(MotorVoltages, '/heli/voltage_cmd')
    # a reader on every played topic: --wait-for-subscribers waits for all of them
    probe.collect(Clock, '/clock')
    probe.collect(JointState, '/heli/ground_truth')
    proc = graph.start(
        'heli_play', str(bag), '--loop', '--rate', '5', '--wait-for-subscribers', '30'
    )
    assert probe.spin_until(lambda: len(mv) >= 2 * N + 10, timeout=60), proc.output()
    assert proc.alive()
    assert proc.stop(sig=sig) == 0
    assert [m.pitch for m in mv[: 2 * N]] == [float(i % N) for i in range(2 * N)]
    assert 'Traceback' not in proc.output() and 'passes' in proc.output()
    assert 'playing anyway' not in proc.output()  # every topic's reader was waited for


@pytest.mark.ros
def test_a_signal_at_any_moment_exits_0_without_a_traceback(ros_env, tmp_path):
    """SIGINT/SIGTERM during start-up (imports, bag opening, rclpy init) or playback."""
    import random

    from heli_common.system.procs import NodeProcess

    bag = make_bag(tmp_path / 'bag', 'mcap')
    rng = random.Random(7)
    for i in range(6):
        sig, delay = (signal.SIGINT, signal.SIGTERM)[i % 2], rng.uniform(0.0, 1.5)
        proc = NodeProcess(
            'heli_play', [str(bag), '--loop'], env=ros_env, log_path=tmp_path / f'play-{i}.log'
        )
        time.sleep(delay)  # the moment of the signal is the point of the test
        proc.send_signal(sig)
        rc = proc.proc.wait(15)
        proc.close_log()
        out = proc.output()
        assert rc == 0 and 'Traceback' not in out, (i, sig, delay, rc, out[-1500:])
