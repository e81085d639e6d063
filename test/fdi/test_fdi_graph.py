"""Active FTC through the real node graph (issue 10): heli_experiment runs lockstep cases with the
sim's IMU, the injector's relay and the controller's in-loop FDI (fdi.mode active / monitor).

The paper's additive sensor fault (0.2 rad on both encoders) at 4 s: in the bag's /heli/fdi_state
it is isolated to the encoders (sensor, pitch+yaw) within 1 s; with compensation the true pitch
error is below 0.02 rad within 3 s of the fault and stays there; without it stays about 0.2 rad.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
T_FAULT = 4.0

SCENARIO = f"""
name: active_test
defaults: {{mode: lockstep}}
faults:
  sensor_additive: [{{target: sensor, model: additive, magnitude: [0.2, 0.2], start: {T_FAULT}}}]
cases:
  - {{name: active, law: super_twisting, fault: sensor_additive, duration: 8.0,
     tags: {{ftc: active}}, params: {{heli_smc_controller: {{fdi.mode: active}}}}}}
  - {{name: passive, law: super_twisting, fault: sensor_additive, duration: 6.5,
     tags: {{ftc: passive}}, params: {{heli_smc_controller: {{fdi.mode: monitor}}}}}}
"""


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('active')
    scen = tmp / 'active_test.yaml'
    scen.write_text(SCENARIO)
    out = tmp / 'out'
    run = subprocess.run(
        ['heli_experiment', str(scen), '--out', str(out), '--no-plots'],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return out


def _truth_error(bag: Path):
    from heli_score.bagio import read_run

    run = read_run(bag)
    truth, ctrl = run.series['truth'], run.series['controller']
    common, it, ic = np.intersect1d(truth.t, ctrl.t, return_indices=True)
    e = ctrl.fields['setpoint'][ic] - truth.fields['position'][it]
    return common / 1e9, e, run


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.mark.ros
def test_sensor_fault_isolated_within_1s_and_compensated_within_3s(runs):
    t, e, run = _truth_error(runs / 'active' / 'bag')
    msgs = run.fdi
    assert msgs and msgs[-1].mode == 'active'
    assert len(msgs) >= 0.95 * len(t)  # one FDI state per controlled sample
    # no alarm before the fault, detection and isolation to the encoders within 1 s
    assert all(not m.detected for m in msgs if _ns(m.header.stamp) < T_FAULT * 1e9)
    iso = next(m for m in msgs if m.isolated)
    delay = _ns(iso.header.stamp) / 1e9 - T_FAULT
    print(
        f'isolated {iso.location} {list(iso.axes)} {delay:.3f} s after the '
        f'fault; bias estimate {list(msgs[-1].bias)}'
    )
    assert 0.0 <= delay <= 1.0
    assert iso.location == 'sensor'
    assert list(iso.axes) == [True, True]
    assert msgs[-1].compensating
    np.testing.assert_allclose(msgs[-1].bias, [0.2, 0.2], atol=0.01)
    # true pitch error below 0.02 rad from 3 s after the fault to the end
    late = t >= T_FAULT + 3.0
    print(f'active: max |e_pitch| from fault+3 s {np.abs(e[late, 0]).max():.4f} rad')
    assert np.abs(e[late, 0]).max() < 0.02
    # the metrics' fdi section says the same
    m = json.loads((runs / 'active' / 'metrics.json').read_text())['fdi']
    assert m['isolation_correct'] is True and m['false_alarms'] == 0
    assert m['tracking_after_fault']['pitch']['recovery_time'] <= 3.0


@pytest.mark.ros
def test_without_compensation_the_true_error_stays_at_the_bias(runs):
    t, e, run = _truth_error(runs / 'passive' / 'bag')
    assert run.fdi and run.fdi[-1].mode == 'monitor'
    assert run.fdi[-1].isolated and not run.fdi[-1].compensating
    late = t >= T_FAULT + 2.0
    print(f'passive: mean |e_pitch| from fault+2 s {np.abs(e[late, 0]).mean():.4f} rad')
    assert abs(np.abs(e[late, 0]).mean() - 0.2) < 0.03
    report = (runs / 'report.md').read_text()
    assert 'Passive vs active' in report
