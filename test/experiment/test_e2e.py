"""End to end: heli_experiment runs a short lockstep case through the real node graph.

Checks the SPEC 8 layout (bag, metrics.json, report.md, plots), that the bag decodes with plain
rosbags, and that metrics.json's truth ISE agrees with an independent scoring of that bag.
"""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _independent_truth_ise(bag: Path):
    """ISE = ∫(r − θ_true)² dt (trapezoidal, SPEC 6) per axis,
    from the bag alone, by header stamp."""
    from rosbags.highlevel import AnyReader

    truth, ref = {}, {}
    with AnyReader([bag]) as reader:
        conns = [
            c
            for c in reader.connections
            if c.topic in ('/heli/ground_truth', '/heli/controller_state')
        ]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if conn.topic == '/heli/ground_truth':
                names = list(msg.name)
                truth[ns] = [msg.position[names.index('pitch')], msg.position[names.index('yaw')]]
            else:
                ref[ns] = list(msg.setpoint)
    stamps = sorted(set(truth) & set(ref))
    assert len(stamps) > 100
    e = np.array([ref[s] for s in stamps]) - np.array([truth[s] for s in stamps])
    t = (np.array(stamps) - stamps[0]) * 1e-9
    dt = float(np.median(np.diff(t)))
    return np.trapezoid(e**2, t, axis=0), len(stamps), dt


@pytest.mark.ros
def test_smoke_scenario_end_to_end(tmp_path):
    out = tmp_path / 'runs'
    run = subprocess.run(
        ['heli_experiment', str(ROOT / 'config/scenarios/smoke.yaml'), '--out', str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    case = out / 'sensor_additive__super_twisting'
    assert (case / 'bag' / 'metadata.yaml').is_file()
    metrics = json.loads((case / 'metrics.json').read_text())
    assert metrics['law'] == 'super_twisting' and metrics['case'] == case.name
    for axis in ('pitch', 'yaw'):
        for kind in ('truth', 'measured', 'truth_samples', 'measured_samples'):
            assert set(metrics['axes'][axis][kind]) >= {'ISE', 'IAE', 'ITSE', 'ITAE'}
        assert set(metrics['axes'][axis]['step']) >= {
            'rise_time',
            'settling_time',
            'overshoot',
            'steady_state_error',
        }
        assert set(metrics['control'][axis]) >= {
            'total_variation',
            'hf_share',
            'saturated_fraction',
        }
    ise, n, dt = _independent_truth_ise(case / 'bag')
    assert dt == pytest.approx(0.005, rel=1e-6)
    assert metrics['samples'] == pytest.approx(n, abs=5)
    np.testing.assert_allclose(
        [metrics['axes']['pitch']['truth']['ISE'], metrics['axes']['yaw']['truth']['ISE']],
        ise,
        rtol=1e-9,
    )
    assert (out / 'report.md').is_file() and 'sensor_additive__super_twisting' in (
        out / 'report.md'
    ).read_text()
    assert list((out / 'plots').glob('*.png'))
    # the run reached its end: 4 s at 200 Hz
    assert n >= 0.95 * 4.0 / 0.005


@pytest.mark.ros
def test_lockstep_timeouts_are_reported_not_hidden(tmp_path):
    """A lockstep case whose sim stepped on a held command is flagged: progress line,
    summary.json, report.md (the run is no longer the deterministic one)."""
    from heli_experiment.runner import lockstep_timeouts

    line = (
        'heli_sim_node: shutdown at t = 4.000 s after 800 steps; missed periods: 0; late answers:'
        ' 0; lockstep timeouts: 17; dropped messages: 0'
    )
    assert lockstep_timeouts('start\n' + line + '\n') == 17
    assert lockstep_timeouts('no shutdown line') == 0
    scenario = tmp_path / 'rushed.yaml'
    # one process per node and 1 ms for an answer that takes a few: the sim times out
    scenario.write_text(
        'name: rushed\n'
        'defaults:\n  mode: lockstep\n  duration: 2.0\n'
        '  params: {heli_sim_node: {lockstep.timeout: 0.001}}\n'
        'faults:\n  none: []\n'
        'matrix:\n  fault: [none]\n  law: [super_twisting]\n'
    )
    out = tmp_path / 'runs'
    run = subprocess.run(
        ['heli_experiment', str(scenario), '--out', str(out), '--isolated', '--no-plots'],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert 'WARNING:' in run.stdout and 'lockstep timeout(s)' in run.stdout, run.stdout
    summary = json.loads((out / 'summary.json').read_text())
    assert 'lockstep timeout(s)' in summary[0]['warning']
    assert '## Cases to repeat' in (out / 'report.md').read_text()


def test_a_lockstep_bag_missing_samples_is_not_scored():
    """A lockstep bag must hold every sample of the sim's topics (0..N for the N steps the sim
    reported): one that lacks some (the recorder starved, ``--isolated`` on a loaded machine)
    fails the case with the reason instead of scoring what is left."""
    from heli_experiment.runner import lockstep_steps
    from heli_experiment.scoring import missing_samples

    line = (
        'heli_sim_node: shutdown at t = 4.000 s after 800 steps; missed periods: 0; late answers:'
        ' 0; lockstep timeouts: 0; dropped messages: 0'
    )
    assert lockstep_steps('start\n' + line + '\n') == 800
    assert lockstep_steps('no shutdown line') is None
    full = {'/heli/joint_states': 801, '/heli/ground_truth': 802, '/heli/voltage_cmd': 700}
    assert missing_samples(800, full) is None  # sample 0 twice, commands held: fine
    why = missing_samples(800, {**full, '/heli/ground_truth': 254})
    assert why and '/heli/ground_truth 254 of 801' in why and '--resume' in why
    assert '/heli/joint_states' not in why
    assert 'of 401' in missing_samples(400, {'/heli/joint_states': 400, '/heli/ground_truth': 401})
    assert missing_samples(None, {}) is None  # realtime: no step count


@pytest.mark.ros
def test_isolated_case_whose_recorder_was_starved_fails_with_the_reason(tmp_path):
    """The recorder of an ``--isolated`` lockstep case stopped for 2.5 s (what a loaded machine
    can do to a process): its writers' keep-last 200 overwrite what it did not get, and the
    case fails saying so, with no metrics.json, instead of a score of what was left."""
    import os
    import signal
    import time

    out = tmp_path / 'runs'
    proc = subprocess.Popen(
        [
            'heli_experiment',
            str(ROOT / 'config/scenarios/smoke.yaml'),
            '--out',
            str(out),
            '--isolated',
            '--no-plots',
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        sim_log = None
        end = time.monotonic() + 120
        while time.monotonic() < end:  # the sim unpaused: the loop runs
            logs = list(out.glob('*/logs/heli_sim_node.log'))
            if logs and 'paused = False' in logs[0].read_text():
                sim_log = logs[0]
                break
            time.sleep(0.01)
        assert sim_log is not None, 'the sim never unpaused'
        rec = subprocess.run(
            ['pgrep', '-f', f'heli_record/heli_record -o {out}'],
            capture_output=True,
            text=True,
        ).stdout.split()
        assert len(rec) == 1, rec
        os.kill(int(rec[0]), signal.SIGSTOP)
        time.sleep(2.5)
        os.kill(int(rec[0]), signal.SIGCONT)
        stdout, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    case_dir = out / 'sensor_additive__super_twisting'
    assert proc.returncode != 0, stdout[-3000:]
    assert not (case_dir / 'metrics.json').exists()
    failed = (case_dir / 'FAILED').read_text()
    assert 'the bag misses samples' in failed and 'recorder fell behind' in failed, failed
    assert 'misses samples' in stdout, stdout[-3000:]
