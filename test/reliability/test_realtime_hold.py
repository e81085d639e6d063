"""The main use: the three nodes in realtime, started as the README says, hold the setpoint.

Default parameters (realtime, reference [1, 2] rad, super_twisting), heli_record recording, a
probe reading the ground truth. Behaviour, not timing: the true angles stay in the 2 % band of
[1, 2] rad from 5 s of plant time on, on a quiet machine, while a busy loop hogs a core (5 %
band there) and without realtime privileges (the nodes started with CAP_SYS_NICE dropped), and
a controller killed with kill -9 and restarted takes the helicopter back into the band. The bag
is read back to check that it recorded the run it was started for.

Every run also checks the nodes' threads: no thread over its CPU budget over the run
(reliability_util.ThreadCpuGuard: a DDS thread over 20 % of a core is spinning), and realtime
priority only on the loop's threads (the executor thread, the sim's tick, DDS user-data
reception), never on DDS housekeeping or discovery threads.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from heli_common.system.procs import NodeProcess, find_executable
from heli_common.system.rtsched import (
    DDS_HOUSEKEEPING,
    OTHER,
    USER_RX,
    thread_kind,
    thread_table,
)
from heli_common.wire.conversions import stamp_to_ns
from reliability_util import ThreadCpuGuard, realtime_threads, wait_loop_closed

pytestmark = pytest.mark.ros

SETPOINT = np.array([1.0, 2.0])
RUN_S = 20.0  # s of plant time
SETTLE_S = 5.0  # s of plant time before the band applies


NODES = ('heli_sim_node', 'heli_fault_injector', 'heli_smc_controller')
#: drop the privilege to raise scheduling priority, as in a normal user's shell
UNPRIVILEGED = ('setpriv', '--bounding-set=-sys_nice', '--inh-caps=-sys_nice')


def _start_graph(graph, tmp_path, unprivileged: bool = False):
    if unprivileged:
        nodes = []
        for exe in NODES:
            proc = NodeProcess(
                UNPRIVILEGED[0],
                [*UNPRIVILEGED[1:], find_executable(exe)],
                env=graph.env,
                log_path=tmp_path / f'{exe}.log',
                hold_signals=True,
            )
            graph.procs.append(proc)
            nodes.append(proc)
    else:
        nodes = [graph.start(exe) for exe in NODES]
    rec = graph.start('heli_record', '-o', str(tmp_path / 'bag'))
    return nodes, rec


def _check_scheduling(nodes, domain_id: int, privileged: bool) -> None:
    """Realtime priority on the loop's threads only (none at all without the privilege)."""
    for proc, exe in zip(nodes, NODES):
        kinds = realtime_threads(proc.pid, domain_id)
        if not privileged:
            assert not kinds, (exe, kinds)
            continue
        assert set(kinds) <= {OTHER, USER_RX}, f'{exe}: realtime threads {kinds}'
        assert kinds.get(USER_RX), f'{exe}: no user-data reception thread promoted: {kinds}'
        # the executor thread, and the sim's tick thread
        assert len(kinds.get(OTHER, [])) == (2 if exe == 'heli_sim_node' else 1), (exe, kinds)
        # the housekeeping threads at normal scheduling, at the configured nice value
        keep = {
            t.name: (t.policy, t.nice)
            for t in thread_table(proc.pid)
            if thread_kind(t.name, domain_id) == DDS_HOUSEKEEPING
        }
        assert keep and all(v == (os.SCHED_OTHER, -15) for v in keep.values()), (exe, keep)


def _truth(probe):
    from sensor_msgs.msg import JointState

    return probe.collect(JointState, '/heli/ground_truth')


def _series(truth) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([stamp_to_ns(m.header.stamp) for m in truth]) * 1e-9
    x = np.array([list(m.position) for m in truth])
    return t, x


def _worst_error(truth, since: float) -> np.ndarray:
    t, x = _series(truth)
    late = t >= since
    assert late.sum() > 100, f'only {late.sum()} samples after t = {since} s'
    return np.abs(x[late] - SETPOINT).max(axis=0)


def _run_and_check(graph, probe, tmp_path, band: float, privileged: bool = True) -> None:
    nodes, rec = _start_graph(graph, tmp_path, unprivileged=not privileged)
    truth = _truth(probe)
    started = lambda: truth and stamp_to_ns(truth[-1].header.stamp) >= 2e9  # noqa: E731
    assert probe.spin_until(started, timeout=40), nodes[0].output()[-2000:]
    guard = ThreadCpuGuard(dict(zip(('sim', 'injector', 'controller'), (p.pid for p in nodes))))
    _check_scheduling(nodes, graph.domain_id, privileged)
    done = lambda: truth and stamp_to_ns(truth[-1].header.stamp) >= RUN_S * 1e9  # noqa: E731
    assert probe.spin_until(done, timeout=RUN_S + 40), nodes[0].output()[-2000:]
    over, busiest = guard.check(), guard.busiest()
    worst = _worst_error(truth, SETTLE_S)
    print(
        f'\nworst true |e| from {SETTLE_S:g} s to {RUN_S:g} s: pitch {worst[0]:.4f} rad, '
        f'yaw {worst[1]:.4f} rad ({len(truth)} samples); band {band:.0%}; busiest threads: '
        f'{busiest}'
    )
    assert not over, f'threads over their CPU budget: {over}'
    assert rec.stop() == 0
    codes = [p.stop() for p in reversed(nodes)]
    sim_log = nodes[0].output()
    assert np.all(worst <= band * SETPOINT), (worst, sim_log[-3000:])
    assert codes == [0, 0, 0], codes
    # the bag holds the run: ground truth from the sim at about 200 Hz
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([tmp_path / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
    assert counts.get('/heli/ground_truth', 0) > 150 * (RUN_S - 8), counts
    print(sim_log.splitlines()[-1])


def test_three_nodes_hold_the_setpoint_in_realtime(graph, probe, tmp_path):
    _run_and_check(graph, probe, tmp_path, band=0.02)


def test_three_nodes_hold_the_setpoint_while_a_core_is_hogged(graph, probe, tmp_path):
    hog = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    try:
        _run_and_check(graph, probe, tmp_path, band=0.05)
    finally:
        hog.kill()
        hog.wait()


def test_three_nodes_hold_the_setpoint_without_realtime_privileges(graph, probe, tmp_path):
    _run_and_check(graph, probe, tmp_path, band=0.02, privileged=False)
    for proc, exe in zip(graph.procs, NODES):
        out = proc.output()
        # the warning says what is lost and how to grant it
        assert 'SCHED_FIFO 30 refused' in out and 'late' in out and 'rtprio' in out, (exe, out)


def _motors_off(msg) -> bool:
    return list(msg.effort) == [0.0, 0.0]  # ground truth effort = the voltages applied


def test_controller_killed_and_restarted_takes_the_setpoint_back(graph, probe, tmp_path):
    nodes, rec = _start_graph(graph, tmp_path)
    truth = _truth(probe)
    assert wait_loop_closed(probe, truth, timeout=40), nodes[0].output()[-2000:]
    nodes[2].kill()  # kill -9 the controller
    assert nodes[0].wait_for_output('applying safe voltages', 10), nodes[0].output()[-2000:]
    assert probe.spin_until(lambda: any(map(_motors_off, truth[-50:])), 10)
    graph.start('heli_smc_controller')
    assert nodes[0].wait_for_output('commands are back', 20), nodes[0].output()[-2000:]
    # the samples after the last one the plant got with its motors off (the probe's list fills
    # only while it spins, so an index taken before the restart could point before the kill)
    assert probe.spin_until(lambda: not _motors_off(truth[-1]), 10)
    since = max(i for i, m in enumerate(truth) if _motors_off(m)) + 1
    # back in the band, and held there for 5 s of plant time
    assert wait_loop_closed(probe, truth, timeout=30, since=since), truth[-1].position
    t_back = stamp_to_ns(truth[-1].header.stamp) * 1e-9
    assert probe.spin_until(
        lambda: stamp_to_ns(truth[-1].header.stamp) * 1e-9 >= t_back + 5.0, timeout=20
    )
    worst = _worst_error(truth[since:], t_back)
    print(
        f'\nafter the restart: worst true |e| over 5 s '
        f'pitch {worst[0]:.4f}, yaw {worst[1]:.4f} rad'
    )
    assert np.all(worst <= 0.02 * SETPOINT), worst
    assert rec.stop() == 0
