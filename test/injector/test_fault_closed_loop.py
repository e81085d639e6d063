"""Acceptance (issue 5): the three nodes in lockstep, an additive sensor fault of 0.2
from heli_fault.

The controller tracks the biased reading, so the measured pitch converges to the reference 1.0
while the true pitch settles 0.2 below it (SPEC 7.4); a NaN request is refused meanwhile.
(Clearing and the return to 1.0 are not run here, to keep it to 12 s of sim time, ~30 s of wall.)
"""

from __future__ import annotations

import numpy as np
import pytest
from test_injector_node import run_cli

pytestmark = pytest.mark.ros

FAULT_AT, STOP = 4.0, 12.0


def test_additive_sensor_fault_moves_truth_not_measurement(graph, probe, ros_env):
    from sensor_msgs.msg import JointState

    truth: dict[int, list[float]] = {}
    meas: dict[int, list[float]] = {}
    stamp = lambda m: m.header.stamp.sec * 10**9 + m.header.stamp.nanosec  # noqa: E731
    # deep reader histories: a lockstep sim outruns a Python reader on a loaded machine, and a
    # keep-last 10 reader drops what it has not taken yet
    probe.node.create_subscription(
        JointState,
        '/heli/ground_truth',
        lambda m: truth.__setitem__(stamp(m), list(m.position)),
        5000,
    )
    meas_sub = probe.node.create_subscription(
        JointState,
        '/heli/measured_joint_states',
        lambda m: meas.__setitem__(stamp(m), list(m.position)),
        5000,
    )
    inj = graph.start('heli_fault_injector', params={'use_sim_time': True})
    ctl = graph.start('heli_smc_controller', params={'use_sim_time': True})
    sensor = ('inject', '--target', 'sensor', '--model', 'additive', '--magnitude')
    res = run_cli(ros_env, '--timeout', '20', *sensor, '0.2', '0.2', '--start', str(FAULT_AT))
    assert res.returncode == 0, res.stdout + res.stderr
    res = run_cli(ros_env, *sensor, 'nan', '0.2')
    assert res.returncode == 1 and 'finite' in res.stderr, res.stderr
    # the first sample waits for the probe on ground_truth (and the injector on joint_states);
    # the probe is matched with the injector's output before the sim starts
    assert probe.spin_until(lambda: meas_sub.get_publisher_count() >= 1, 60), inj.output()
    sim = graph.start(
        'heli_sim_node',
        params={'mode': 'lockstep', 'stop_time': STOP, 'lockstep.min_subscribers': 1},
    )
    end = round(STOP * 1e9)
    assert probe.spin_until(lambda: end in truth and end in meas, 120), (
        f'{len(truth)} samples\n{sim.output()[-1500:]}\n{inj.output()[-1500:]}\n'
        f'{ctl.output()[-1500:]}'
    )

    def window(box, t0, t1):
        return np.array([v for k, v in box.items() if t0 * 1e9 <= k <= t1 * 1e9])

    before_t, before_m = (
        window(truth, FAULT_AT - 0.5, FAULT_AT - 0.005),
        window(meas, FAULT_AT - 0.5, FAULT_AT - 0.005),
    )
    after_t, after_m = window(truth, STOP - 1.0, STOP), window(meas, STOP - 1.0, STOP)
    assert len(before_t) and len(after_t) and len(after_m)
    # before the fault: truth and measurement at the reference [1, 2]
    np.testing.assert_allclose(before_t.mean(axis=0), [1.0, 2.0], atol=0.02)
    np.testing.assert_allclose(before_m.mean(axis=0), [1.0, 2.0], atol=0.02)
    # after: the measurement tracks the reference, the truth sits 0.2 below it
    np.testing.assert_allclose(after_m.mean(axis=0), [1.0, 2.0], atol=0.02)
    np.testing.assert_allclose(after_t.mean(axis=0), [0.8, 1.8], atol=0.02)
    np.testing.assert_allclose(after_m - after_t, 0.2, atol=0.005)  # bias (plus encoder quantum)
    codes = {p.name: p.stop() for p in (sim, ctl, inj)}
    assert codes == {'heli_sim_node': 0, 'heli_smc_controller': 0, 'heli_fault_injector': 0}
