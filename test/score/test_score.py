"""heli_score against hand-computed values on synthetic bags (both storages)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bagmaker import STORE, controller_state, fault_state, joint_state, voltages, write_bag  # noqa: E402
from heli_bag.errors import BagError  # noqa: E402
from heli_common.contract import graph  # noqa: E402
from heli_score import metrics  # noqa: E402
from heli_score.accumulate import decode_stamped  # noqa: E402
from heli_score.score import score_bag  # noqa: E402

BASE = 100_000_000_000  # runs need not start at t = 0: 100 s
DT = 100_000_000  # 0.1 s
N = 11  # t = 0 .. 1 s


def _run_messages(fault=True):
    msgs = []
    if fault:  # listed at t0 (start in the future: 0.5 s after t0 -> post-fault k = 5..10)
        msgs.append(
            (
                '/heli/fault_state',
                graph.FAULT_STATE,
                BASE,
                fault_state(
                    BASE,
                    [(3, 'sensor', 'additive', [0.2, 0.0], (BASE + 5 * DT) / 1e9, 0.0, False)],
                ),
            )
        )
    for k in range(N):
        ns = BASE + k * DT
        frame = 'x' * (k % 3)  # different lengths -> several fast-path groups
        names = ('yaw', 'pitch') if k == 4 else ('pitch', 'yaw')
        truth = (1.0 - 0.5, 2.0 + 0.2)  # e = [0.5, -0.2]
        msgs.append(
            (
                '/heli/ground_truth',
                graph.JOINT_STATE,
                ns,
                joint_state(ns, truth, frame=frame, names=names),
            )
        )
        msgs.append(
            (
                '/heli/measured_joint_states',
                graph.JOINT_STATE,
                ns,
                joint_state(ns, (truth[0] + 0.1, truth[1]), frame=frame),
            )
        )  # e_m = [0.4, -0.2]
        sat = k in (2, 3, 7)
        u = (1.0 if k % 2 else -1.0, 0.5)
        msgs.append(
            (
                '/heli/controller_state',
                graph.CONTROLLER_STATE,
                ns,
                controller_state(
                    ns,
                    (1.0, 2.0),
                    sliding=(0.1 * k, 0.0),
                    cmd=u,
                    raw=(u[0] * (3 if sat else 1), 0.5),
                ),
            )
        )
        msgs.append(('/heli/voltage_cmd', graph.MOTOR_VOLTAGES, ns, voltages(ns, u, frame)))
        msgs.append(
            ('/heli/motor_voltages', graph.MOTOR_VOLTAGES, ns, voltages(ns, (0.7 * u[0], u[1])))
        )
    return msgs


@pytest.fixture(params=['mcap', 'sqlite3'])
def bag(request, tmp_path):
    return write_bag(tmp_path / 'bag', _run_messages(), request.param)


def test_hand_computed(bag):
    res = score_bag(bag, case='c1')
    assert res['case'] == 'c1' and res['law'] == 'reaching_law'
    assert res['samples'] == N and res['dt'] == pytest.approx(0.1)
    p, y = res['axes']['pitch'], res['axes']['yaw']
    # e = 0.5 constant over 1 s: ∫e² = 0.25, ∫|e| = 0.5, ∫t e² = 0.25/2, ∫t|e| = 0.5/2
    assert p['truth'] == pytest.approx({'ISE': 0.25, 'IAE': 0.5, 'ITSE': 0.125, 'ITAE': 0.25})
    # sample sums: 11 samples, Σk = 55
    assert p['truth_samples'] == pytest.approx(
        {'ISE': 2.75, 'IAE': 5.5, 'ITSE': 13.75, 'ITAE': 27.5}
    )
    assert p['measured'] == pytest.approx({'ISE': 0.16, 'IAE': 0.4, 'ITSE': 0.08, 'ITAE': 0.2})
    assert y['truth'] == pytest.approx({'ISE': 0.04, 'IAE': 0.2, 'ITSE': 0.02, 'ITAE': 0.1})
    # post-fault (t >= 0.5 s, k = 5..10): ∫ over 0.5 s; Σk = 45
    assert p['truth_post_fault'] == pytest.approx(
        {'ISE': 0.125, 'IAE': 0.25, 'ITSE': 0.25 * 0.375, 'ITAE': 0.5 * 0.375}
    )
    assert p['truth_samples_post_fault'] == pytest.approx(
        {'ISE': 1.5, 'IAE': 3.0, 'ITSE': 11.25, 'ITAE': 22.5}
    )
    assert 'measured_samples_post_fault' in y
    assert res['fault'] == {
        'id': 3,
        'target': 'sensor',
        'model': 'additive',
        'magnitude': [0.2, 0.0],
        'start': 100.5,
        'duration': 0.0,
        'seed': 0,
        'effective_start': 100.5,
        'count': 1,
    }
    c = res['control']
    assert c['pitch']['total_variation'] == pytest.approx(2.0 * (N - 1))  # ±1 alternating
    assert c['pitch']['saturated_fraction'] == pytest.approx(3 / 11)
    assert c['yaw'] == {'total_variation': 0.0, 'hf_share': None, 'saturated_fraction': 0.0}
    # ±1 at 5 Hz sampling: all energy at the 5 Hz Nyquist bin, not above 10 Hz
    assert c['pitch']['hf_share'] == pytest.approx(0.0)
    json.dumps(res, allow_nan=False)  # undefined values are null, the dict is strict JSON


def test_fault_free_has_no_post_fault_keys(tmp_path):
    res = score_bag(write_bag(tmp_path / 'b', _run_messages(fault=False)))
    assert res['fault'] == {} and 'truth_post_fault' not in res['axes']['pitch']
    assert res['case'] == 'b'


def test_step_info_first_order():
    tau = 0.5
    t = np.linspace(0, 10, 200001)
    y = 1 - np.exp(-t / tau)
    info = metrics.step_info(t, y, 1.0, y_final=1.0)
    assert info['rise_time'] == pytest.approx(tau * math.log(9), abs=1e-3)
    assert info['settling_time'] == pytest.approx(tau * math.log(50), abs=1e-3)
    assert info['overshoot'] == 0.0 and info['steady_state_error'] == 0.0


def test_step_info_overshoot_and_offset():
    t = np.arange(6) * 0.1
    y = 2.0 + np.array([0.0, 0.5, 1.2, 1.05, 1.0, 1.0])  # starts at 2, step +1, peak 20 %
    info = metrics.step_info(t, y, 3.1)
    assert info['overshoot'] == pytest.approx(20.0)
    assert info['rise_time'] == pytest.approx(0.1)  # 10 % reached at k=1, 90 % at k=2
    assert info['settling_time'] == pytest.approx(0.4)  # last outside ±2 % at k=3
    assert info['steady_state_error'] == pytest.approx(0.1)
    assert math.isnan(metrics.step_info(t, np.ones(6))['rise_time'])  # no step


def test_hf_share():
    dt = 0.005
    t = np.arange(2000) * dt
    assert metrics.hf_share(np.sin(2 * np.pi * 1.0 * t), dt) == pytest.approx(0.0, abs=1e-3)
    assert metrics.hf_share(np.sin(2 * np.pi * 40.0 * t), dt) == pytest.approx(1.0, abs=1e-3)
    mix = np.sin(2 * np.pi * 1.0 * t) + np.sin(2 * np.pi * 40.0 * t) + 3 * t  # trend removed
    assert metrics.hf_share(mix, dt) == pytest.approx(0.5, abs=1e-2)


def test_fast_path_matches_typestore():
    rng = np.random.default_rng(1)
    raws, want = [], []
    for k in range(300):
        ns = int(rng.integers(0, 10**12))
        pos = rng.normal(size=2)
        msg = joint_state(
            ns,
            pos,
            rng.normal(size=2),
            frame='f' * int(rng.integers(0, 4)),
            names=('yaw', 'pitch') if k % 7 == 0 else ('pitch', 'yaw'),
        )
        raws.append(bytes(STORE.serialize_cdr(msg, graph.JOINT_STATE)))
        want.append((ns, pos))
    s = decode_stamped(graph.JOINT_STATE, raws, STORE)
    want.sort(key=lambda w: w[0])
    np.testing.assert_array_equal(s.t, [w[0] for w in want])
    np.testing.assert_array_equal(s.fields['position'], [w[1] for w in want])


def test_missing_topics_is_bag_error(tmp_path):
    b = write_bag(tmp_path / 'b', [m for m in _run_messages() if m[0] != '/heli/controller_state'])
    with pytest.raises(BagError, match='controller_state'):
        score_bag(b)


def _cli(*args, cwd=None):
    return subprocess.run(
        ['heli_score', *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd,
        env=dict(os.environ),
    )


def test_cli_corrupt_bag_one_line_error_others_scored(tmp_path):
    good = write_bag(tmp_path / 'good', _run_messages())
    cut = write_bag(tmp_path / 'cut', _run_messages())
    f = cut / 'cut.mcap'
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'metadata.yaml').write_text('not: [valid')
    res = _cli(str(cut), str(good), str(junk), str(tmp_path / 'missing'), '--json')
    assert res.returncode == 1
    err = res.stderr.strip().splitlines()
    assert len(err) == 3 and all(line.startswith('heli_score: ') for line in err), res.stderr
    assert 'Traceback' not in res.stderr
    objs = [json.loads(line) for line in res.stdout.splitlines()]
    assert [o['case'] for o in objs] == ['good']


def test_cli_tables_and_plots(tmp_path, bag):
    res = _cli(
        str(bag),
        '--csv',
        str(tmp_path / 't.csv'),
        '--markdown',
        str(tmp_path / 't.md'),
        '--plots',
        str(tmp_path / 'plots'),
        '--convention',
        'samples',
        '--case',
        'c9',
    )
    assert res.returncode == 0, res.stderr
    csv = (tmp_path / 't.csv').read_text().splitlines()
    assert csv[0].startswith('case,law,fault,axis,truth_samples.ISE')
    assert csv[1].startswith('c9,reaching_law,"sensor/additive[0.2,0]@100.5s",pitch,2.75,')
    assert '| c9 | reaching_law |' in (tmp_path / 't.md').read_text()
    pngs = sorted(p.name for p in (tmp_path / 'plots').glob('*.png'))
    assert pngs == ['c9_angles.png', 'c9_sliding.png', 'c9_voltages.png']
    assert all((tmp_path / 'plots' / p).stat().st_size > 10_000 for p in pngs)


def test_core_is_pure():
    code = (
        'import sys, heli_score.metrics, heli_score.bagio, heli_score.score, heli_score.report; '
        'assert "rclpy" not in sys.modules'
    )
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_many_chunks_match_generic_reader(tmp_path):
    """The vectorised MCAP path over many chunks equals rosbags' own reader + typestore."""
    from rosbags.highlevel import AnyReader

    from heli_bag.writer import BagWriter
    from heli_score.bagio import read_run

    sink = BagWriter(tmp_path / 'b', 'mcap', STORE)
    for i, (topic, msgtype, ts, msg) in enumerate(_run_messages()):
        if topic not in sink.connections:
            sink.add_topic(topic, msgtype)
        sink.write(topic, ts, STORE.serialize_cdr(msg, msgtype))
        if i % 4 == 3:
            sink.flush()
    sink.close()
    run = read_run(tmp_path / 'b')
    with AnyReader([tmp_path / 'b']) as r:
        truth = [
            r.deserialize(d, c.msgtype)
            for c, _, d in r.messages()
            if c.topic == '/heli/ground_truth'
        ]
    want = [[m.position[list(m.name).index(j)] for j in ('pitch', 'yaw')] for m in truth]
    np.testing.assert_array_equal(run.series['truth'].fields['position'], want)
    assert run.counts['/heli/controller_state'] == N


def test_definitions_missing_falls_back_to_msg_files(tmp_path):
    """A bag without embedded definitions still decodes (heli_interfaces .msg as fallback)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = tmp_path / 'nodefs'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, msgtype, ts, msg in _run_messages():
            if topic not in conns:
                conns[topic] = w.add_connection(
                    topic, msgtype, msgdef='', rihs01='RIHS01_' + '0' * 64
                )
            w.write(conns[topic], ts, STORE.serialize_cdr(msg, msgtype))
    res = score_bag(path)
    assert res['axes']['pitch']['truth']['ISE'] == pytest.approx(0.25)
    assert res['fault']['id'] == 3


def test_step_metrics_smoothed_step_and_square_wave(tmp_path):
    """Step metrics on a smoothed step (reference moves) until the fault;
    square wave: first half."""
    msgs = []
    dt = 5_000_000
    for k in range(2001):  # 10 s at 200 Hz
        ns = k * dt
        t = ns / 1e9
        ref = (1 - math.exp(-t / 0.2), 2.0 if t < 5.0 else -2.0)  # pitch smoothed step, yaw square
        y = (1 - math.exp(-t / 0.5), 2.0 * (1 - math.exp(-t / 0.5)) if t < 5.0 else -1.0)
        msgs.append(('/heli/ground_truth', graph.JOINT_STATE, ns, joint_state(ns, y)))
        msgs.append(
            ('/heli/controller_state', graph.CONTROLLER_STATE, ns, controller_state(ns, ref))
        )
    res = score_bag(write_bag(tmp_path / 'b', msgs))
    p, y = res['axes']['pitch']['step'], res['axes']['yaw']['step']
    yf = 1 - math.exp(-10.0 / 0.5)
    assert p['rise_time'] == pytest.approx(0.5 * math.log(9), abs=0.006)
    assert p['steady_state_error'] == pytest.approx((1 - math.exp(-10 / 0.2)) - yf)
    # yaw: window ends at the reversal at 5 s; response relative to its final value there
    assert y['rise_time'] == pytest.approx(0.5 * math.log(9), abs=0.006)
    assert y['steady_state_error'] == pytest.approx(
        2.0 - 2.0 * (1 - math.exp(-5.0 / 0.5)), abs=0.02
    )
    assert res['control']['pitch']['total_variation'] is None  # no voltage topics
