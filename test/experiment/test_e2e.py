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
