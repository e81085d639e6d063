"""The recorder and the runner stop: nothing is lost, nothing is left running.

* ``heli_experiment`` interrupted with Ctrl-C (SIGINT to its process): every process it started
  stops, the finished case keeps its metrics.json, the cut case gets an INTERRUPTED marker, it
  prints "cut short: <case>" and exits with 130.
* ``heli_record`` killed with kill -9 while recording the real graph: ``heli_record --reindex``
  recovers the bag up to about the last second, and ``heli_score`` scores the recovered bag.
  (Ctrl-C and SIGTERM leaving a complete bag, and kill -9 recovery of a probe's messages, are
  test/record/test_recorder_process.py: test_record_then_read_with_plain_rosbags,
  test_kill9_then_reindex.)
"""

from __future__ import annotations

import json
import signal
import subprocess
import time

import pytest

from reliability_util import descendants, still_running, wait_until

pytestmark = pytest.mark.ros

SCENARIO = """\
name: interrupt
defaults: {mode: lockstep, duration: 1.0}
faults: {none: []}
cases:
  - {name: a_short, law: super_twisting, fault: none, duration: 1.0}
  - {name: b_long, law: super_twisting, fault: none, duration: 120.0}
"""


@pytest.mark.parametrize('mode', ['composed', 'isolated'])
def test_heli_experiment_ctrl_c_stops_everything_keeps_finished_cases(tmp_path, ros_env, mode):
    scen = tmp_path / 'interrupt.yaml'
    scen.write_text(SCENARIO)
    out = tmp_path / 'out'
    log = open(tmp_path / 'experiment.log', 'wb')
    extra = ['--isolated'] if mode == 'isolated' else []
    proc = subprocess.Popen(
        ['heli_experiment', str(scen), '--out', str(out), '--no-plots', *extra],
        env=ros_env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        # interrupt while the second (long) case is running: its sim has stepped for a while
        sim_log = (
            out
            / 'b_long'
            / 'logs'
            / ('heli_sim_node.log' if mode == 'isolated' else 'heli_stack.log')
        )
        assert wait_until(
            lambda: (
                (out / 'a_short' / 'metrics.json').is_file()
                and sim_log.is_file()
                and 'parameters set: paused = False' in sim_log.read_text()
            ),
            timeout=120,
        ), (tmp_path / 'experiment.log').read_text()
        kids = descendants(proc.pid)
        heli = {pid: v for pid, v in kids.items() if 'heli_' in v[1]}
        # sim, injector, controller, recorder: as processes, or in one heli_stack
        assert len(heli) >= (4 if mode == 'isolated' else 1), kids
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(60)
        stop_s = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    text = (tmp_path / 'experiment.log').read_text()
    assert rc == 130, text[-3000:]
    assert 'cut short: b_long' in text, text[-3000:]
    assert (out / 'b_long' / 'INTERRUPTED').is_file()
    assert not (out / 'b_long' / 'metrics.json').exists()
    metrics = json.loads((out / 'a_short' / 'metrics.json').read_text())
    assert metrics['case'] == 'a_short' and metrics['samples'] >= 190
    assert not (out / 'a_short' / 'INTERRUPTED').exists()
    left = still_running(kids)
    assert not left, f'still running after heli_experiment exited: {left}'
    print(
        f'\nheli_experiment SIGINT: exit 130 after {stop_s:.1f} s, {len(heli)} heli_* children '
        f'all gone, a_short/metrics.json kept, b_long/INTERRUPTED written'
    )


def test_recorder_kill9_on_the_live_graph_reindex_then_score(graph, probe, tmp_path):
    from sensor_msgs.msg import JointState

    bag = tmp_path / 'bag'
    graph.start('heli_sim_node')
    graph.start('heli_fault_injector')
    graph.start('heli_smc_controller')
    rec = graph.start('heli_record', '-o', str(bag))
    truth = probe.collect(JointState, '/heli/ground_truth', 50)

    def recording() -> bool:
        return all(
            any(
                i.node_name == 'heli_record' for i in probe.node.get_subscriptions_info_by_topic(t)
            )
            for t in ('/heli/ground_truth', '/heli/controller_state')
        )

    assert probe.spin_until(lambda: recording() and len(truth) > 0, timeout=30), rec.output()
    n0 = len(truth)
    assert probe.spin_until(lambda: len(truth) - n0 >= 600, timeout=30)  # 3 s at 200 Hz
    sent = len(truth) - n0
    rec.kill()
    assert not (bag / 'metadata.yaml').exists()
    res = subprocess.run(
        ['heli_record', '--reindex', str(bag)],
        env=graph.env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    score = subprocess.run(
        ['heli_score', str(bag), '--json'],
        env=graph.env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert score.returncode == 0, score.stderr
    m = json.loads(score.stdout.splitlines()[0])
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        got = sum(1 for c, _t, _r in reader.messages() if c.topic == '/heli/ground_truth')
    # everything older than about one flush period (1 s) is back (2 s margin on a loaded machine)
    assert got >= sent - 200 * 2.0, (got, sent, res.stdout)
    assert m['samples'] > 0
    print(
        f'\nrecorder kill -9 after {sent} ground-truth samples seen by the probe: {got} recovered '
        f'by --reindex ({res.stdout.strip()}), heli_score scored {m["samples"]} samples'
    )
