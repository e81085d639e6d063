"""Record a real run with heli_record, play it with heli_play while heli_record records again,
and compare the two bags: the same messages byte for byte, in the same order per topic, and the
same relative timing.

The run: heli_sim_node, heli_fault_injector and heli_smc_controller in realtime (200 Hz), about
3 s recorded to MCAP. The replay is recorded to sqlite3 (so both storages are read). Bag
timestamps are receive times on each recorder's wall clock, so the replay's timing is compared
after removing the constant offset between the bags (the median of t₂ − t₁ over all messages):
what remains is the player's scheduling error plus the DDS delivery jitter of both recordings.

Tolerances: the median deviation below 5 ms, the 95th percentile below 50 ms, the largest below
0.5 s (both plus the time the hypervisor held this virtual machine still during the replay: its
steal time, in which no process runs; one fresh-clone CI run saw a 337 ms gap in the replay, and
gaps of 333 ms were seen in the live recording too, where the sim itself fell silent), and the
span from the first to the last message equal within 1 % + 50 ms. Measured on the
shared 2-core machine while its sim missed periods (load from other jobs): p50 1.0 ms, p95 18 ms,
max 73 ms (the worst in the first 0.5 s, while both processes warm up), span 4.852 s recorded and
4.844 s replayed. A player that ignored the timing (everything at once, or at another rate)
fails by seconds.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

pytestmark = pytest.mark.ros

#: what the three nodes publish in realtime, all of which must come back
LOOP_TOPICS = (
    '/heli/joint_states',
    '/heli/ground_truth',
    '/heli/measured_joint_states',
    '/heli/voltage_cmd',
    '/heli/motor_voltages',
    '/heli/controller_state',
    '/heli/fault_state',
    '/heli/imu_raw',
    '/heli/imu',
)


def read_bag(path: Path) -> tuple[dict[str, str], dict[str, list[tuple[int, bytes]]]]:
    """``({topic: type}, {topic: [(bag timestamp ns, bytes), ...]})`` with plain rosbags."""
    types: dict[str, str] = {}
    msgs: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(path) as reader:
        for c in reader.connections:
            types[c.topic] = c.msgtype
        for c, ts, raw in reader.messages():
            msgs.setdefault(c.topic, []).append((int(ts), bytes(raw)))
    return types, msgs


def _subscribed_by_recorder(probe, topics) -> bool:
    return all(
        any(i.node_name == 'heli_record' for i in probe.node.get_subscriptions_info_by_topic(t))
        for t in topics
    )


def _stolen_s() -> float:
    """The most time any CPU of this machine has been held off by its hypervisor (steal time
    of ``/proc/stat``, per CPU), s; 0 where the kernel does not report it."""
    try:
        lines = Path('/proc/stat').read_text().splitlines()
        per_cpu = [ln.split() for ln in lines if ln.startswith('cpu') and ln[3:4].isdigit()]
        return max(int(f[8]) for f in per_cpu) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return 0.0


def test_replay_recorded_again_has_the_same_bytes_and_timing(graph, probe, tmp_path):
    from sensor_msgs.msg import JointState

    bag1, bag2 = tmp_path / 'run', tmp_path / 'replay'

    # 1. a real run, recorded
    nodes = [
        graph.start(exe) for exe in ('heli_sim_node', 'heli_fault_injector', 'heli_smc_controller')
    ]
    rec1 = graph.start('heli_record', '-o', str(bag1))
    truth = probe.collect(JointState, '/heli/ground_truth')
    assert probe.spin_until(
        lambda: _subscribed_by_recorder(probe, LOOP_TOPICS) or not rec1.alive(), timeout=60
    ), rec1.output()
    n0 = len(truth)
    assert probe.spin_until(lambda: len(truth) >= n0 + 600, timeout=60)  # 3 s at 200 Hz
    assert rec1.stop() == 0, rec1.output()
    assert [p.stop() for p in nodes] == [0, 0, 0], [p.output()[-2000:] for p in nodes]
    types1, run = read_bag(bag1)
    assert set(LOOP_TOPICS) <= set(run), sorted(run)
    assert len(run['/heli/ground_truth']) >= 500

    # 2. played back while recording again (nothing else publishes now)
    rec2 = graph.start('heli_record', '-o', str(bag2), '--storage', 'sqlite3')
    stolen = _stolen_s()
    play = graph.start('heli_play', str(bag1), '--wait-for-subscribers', '30')
    assert probe.spin_until(lambda: not play.alive(), timeout=90), play.output()
    paused = _stolen_s() - stolen  # the virtual machine held still meanwhile: no process ran
    assert play.stop() == 0, play.output()
    assert rec2.stop() == 0, rec2.output()
    types2, replay = read_bag(bag2)

    # 3. the same messages, byte for byte, in the same order on every topic
    assert types2 == types1
    for topic, items in run.items():
        got = [raw for _, raw in replay.get(topic, [])]
        assert got == [raw for _, raw in items], (topic, len(got), len(items))

    # 4. the same relative timing
    t1 = np.array([ts for topic in run for ts, _ in run[topic]], dtype=np.int64)
    t2 = np.array([ts for topic in run for ts, _ in replay[topic]], dtype=np.int64)
    dev = np.abs((t2 - t1) - np.median(t2 - t1)) * 1e-9
    span1, span2 = (t1.max() - t1.min()) * 1e-9, (t2.max() - t2.min()) * 1e-9
    p50, p95, worst = np.percentile(dev, 50), np.percentile(dev, 95), dev.max()
    gaps = [np.diff(np.sort(t)) * 1e-9 for t in (t1, t2)]
    print(
        f'{t1.size} messages on {len(run)} topics; timing deviation p50 {p50 * 1e3:.2f} ms, '
        f'p95 {p95 * 1e3:.2f} ms, max {worst * 1e3:.2f} ms; span {span1:.3f} s recorded, '
        f'{span2:.3f} s replayed; longest gap between messages {gaps[0].max() * 1e3:.1f} ms '
        f'recorded, {gaps[1].max() * 1e3:.1f} ms replayed; the player: '
        + next((ln for ln in reversed(play.output().splitlines()) if 'played' in ln), '?')
        + f'; the machine held by its hypervisor {paused * 1e3:.0f} ms meanwhile'
    )  # a stall of the player shows in its own lag, one of the second recorder does not
    assert p50 < 0.005
    # Messages due while the whole machine was held (steal time) go out late, all of them, and
    # the player catches up after it: that much lateness is the machine's, not the player's.
    # So is the time its publish calls were held inside Fast DDS (it holds a write while it
    # matches a reader, eProsima/Fast-DDS#3566: seen here for ~1/3 s, in the sim's tick as well,
    # caught by a faulthandler watchdog), which the player measures and prints.
    held = float(re.search(r'held in publish calls (\d+) ms', play.output()).group(1)) * 1e-3
    assert p95 < 0.050 + paused + held
    assert worst < 0.5 + paused + held
    assert abs(span2 - span1) < 0.01 * span1 + 0.05
    assert 'Traceback' not in play.output()
