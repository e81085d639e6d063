"""Runs that repeat exactly, graphs that do not see each other, broken bags, private discovery.

* Repeatability: ``heli_experiment config/scenarios/smoke.yaml`` twice (lockstep, a sensor fault
  at 2 s): metrics.json identical bit for bit (every float as written) except the bag path (and
  the message counts, by the start-up re-sends of sample 0 only), and every recorded topic
  identical message for message (CDR bytes).
* Isolation: two cases of different references run at once (``--jobs 2``, each on its leased
  domain): each bag holds only its own graph (its own setpoint, one message per stamp).
* A truncated MCAP, a garbage file, a missing metadata.yaml, an empty folder, a non-existent
  path: ``heli_score`` gives one line each on stderr, exit 1, no traceback.
* ``run_node`` defaults ROS_AUTOMATIC_DISCOVERY_RANGE to LOCALHOST when it is unset.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE = 'sensor_additive__super_twisting'
#: metrics.json fields that legitimately differ between two runs (where the run was written)
WALL_FIELDS = ('bag',)


def _experiment(scenario: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    res = subprocess.run(
        ['heli_experiment', str(scenario), '--out', str(out), '--no-plots', *extra],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return res


def _messages(bag: Path, topic: str) -> list[tuple[int, bytes]]:
    """(header stamp ns, CDR bytes) of every message on ``topic``, in bag order."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            out.append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, bytes(raw)))
    return out


@pytest.fixture(scope='module')
def smoke_twice(tmp_path_factory):
    base = tmp_path_factory.mktemp('repeat')
    for run in ('run1', 'run2'):
        _experiment(ROOT / 'config/scenarios/smoke.yaml', base / run)
    return base


def _sample0_copies(msgs: list[tuple[int, bytes]]) -> tuple[list[tuple[int, bytes]], int]:
    """Drop exact re-sends of stamp-0 messages: (the rest, how many were dropped)."""
    seen, out = set(), []
    for m in msgs:
        if m[0] == 0 and m in seen:
            continue
        seen.add(m)
        out.append(m)
    return out, len(msgs) - len(out)


@pytest.mark.ros
def test_same_lockstep_case_twice_is_bit_identical(smoke_twice):
    """Bit-identical metrics and messages. The one wall-clock dependence left: until the first
    command arrives the lockstep sim re-sends sample 0 every lockstep.timeout (1 s of wall time;
    discovery may have lost it), so on a loaded machine a bag may hold exact copies of the stamp-0
    messages, and metrics.json's per-topic message counts differ by exactly those copies."""
    runs = [smoke_twice / r / CASE for r in ('run1', 'run2')]
    m1, m2 = (json.loads((r / 'metrics.json').read_text()) for r in runs)
    for f in WALL_FIELDS:
        assert m1.pop(f) != m2.pop(f)
    counts = [m1.pop('topics'), m2.pop('topics')]
    assert m1 == m2  # JSON floats round-trip exactly: equal means bit-identical
    assert set(counts[0]) == set(counts[1])
    copies = [{}, {}]
    # the fault log keeps its history for late joiners (heli_common.contract.graph.LOGGED): both
    # bags hold every state; their stamps are the injector's clock at publication, so not compared
    assert counts[0]['/heli/fault_state'] == counts[1]['/heli/fault_state'] == 3
    for topic in counts[0]:
        if topic == '/heli/fault_state':
            continue
        seqs = []
        for i, r in enumerate(runs):
            msgs, n_copies = _sample0_copies(_messages(r / 'bag', topic))
            copies[i][topic] = n_copies
            assert counts[i][topic] - n_copies == len(msgs), (topic, i)
            seqs.append(msgs)
        assert seqs[0] == seqs[1], topic  # byte for byte, stamp for stamp
    g = _messages(runs[0] / 'bag', '/heli/ground_truth')
    assert len(g) >= 0.95 * 4.0 / 0.005
    print(
        f'\nrepeatability: every recorded topic identical byte for byte ({len(g)} ground-truth '
        f'samples); metrics.json identical but for the bag path and counts; stamp-0 re-sends '
        f'{sum(copies[0].values())} / {sum(copies[1].values())}'
    )


@pytest.mark.ros
def test_broken_bags_one_line_error_each(smoke_twice, tmp_path):
    good = smoke_twice / 'run1' / CASE / 'bag'
    cut = tmp_path / 'cut'
    shutil.copytree(good, cut)
    mcap = next(cut.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 3])
    garbage = tmp_path / 'garbage'
    shutil.copytree(good, garbage)
    g = next(garbage.glob('*.mcap'))
    g.write_bytes(os.urandom(g.stat().st_size))
    garbage_file = tmp_path / 'not_a_bag.mcap'
    garbage_file.write_bytes(os.urandom(4096))
    no_meta = tmp_path / 'no_meta'
    shutil.copytree(good, no_meta)
    (no_meta / 'metadata.yaml').unlink()
    empty = tmp_path / 'empty'
    empty.mkdir()
    bad = [cut, garbage, garbage_file, no_meta, empty, tmp_path / 'does_not_exist']
    for b in bad:
        res = subprocess.run(['heli_score', str(b)], capture_output=True, text=True, timeout=120)
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 1, (b, res.stderr)
        assert len(lines) == 1 and lines[0].startswith('heli_score: '), (b, res.stderr)
        assert 'Traceback' not in res.stderr
    ok = subprocess.run(
        ['heli_score', str(good), '--json'], capture_output=True, text=True, timeout=120
    )
    assert ok.returncode == 0, ok.stderr


ISOLATION = """\
name: isolation
defaults: {mode: lockstep, duration: 2.0}
faults: {none: []}
cases:
  - {name: ref_a, law: super_twisting, fault: none,
     params: {heli_smc_controller: {reference.amplitude: [0.5, 1.0]}}}
  - {name: ref_b, law: super_twisting, fault: none,
     params: {heli_smc_controller: {reference.amplitude: [-0.3, -1.5]}}}
"""


@pytest.mark.ros
def test_two_graphs_side_by_side_see_only_their_own(tmp_path):
    from rosbags.highlevel import AnyReader

    scen = tmp_path / 'isolation.yaml'
    scen.write_text(ISOLATION)
    out = tmp_path / 'out'
    _experiment(scen, out, '--jobs', '2')
    setpoints = {'ref_a': [0.5, 1.0], 'ref_b': [-0.3, -1.5]}
    for name, sp in setpoints.items():
        with AnyReader([out / name / 'bag']) as reader:
            conns = [c for c in reader.connections if c.topic == '/heli/controller_state']
            stamps, seen = [], set()
            for conn, _t, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
                seen.add(tuple(round(float(v), 9) for v in msg.setpoint))
            pubs = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert seen == {tuple(sp)}, (name, seen)
        assert len(stamps) == len(set(stamps)) >= 0.95 * 2.0 / 0.005, name  # one graph only
        assert '/heli/joint_states' in pubs
    logs = {n: (out / n / 'logs' / 'heli_stack.log').read_text() for n in setpoints}  # composed
    assert all('stop time reached' in t for t in logs.values())


def test_run_node_defaults_discovery_to_localhost(tmp_path):
    """In a fresh interpreter without the variable: run_node makes the participant
    localhost-only before rclpy.init (rmw's SUBNET range with the UDP-on-loopback profile,
    heli_common.system.ddsconfig); a SUBNET range the user set is kept, with Fast DDS's
    transports."""
    code = r"""
import os, sys
import rclpy
from heli_common.runtime import node_main
seen = []
def fake_init(*a, **k):
    seen.append((os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'),
                 os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE')))
    raise SystemExit(0)
rclpy.init = fake_init
try:
    node_main.run_node(lambda: None, ['x'], 'test')
except SystemExit:
    pass
print(*seen[0])
"""
    from heli_common.system.ddsconfig import profile_path

    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE')
    }
    res = subprocess.run(
        [sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=60
    )
    last = res.stdout.strip().splitlines()[-1]
    assert last == f'SUBNET {profile_path("udp")}', res.stdout + res.stderr
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    res = subprocess.run(
        [sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=60
    )
    last = res.stdout.strip().splitlines()[-1]
    assert last == f'SUBNET {profile_path("fastdds")}', res.stdout + res.stderr
