"""The issue-10 wiring pieces: IMU faults (validation, effect), the controller's FDI mode on the
pure core, the IMU published by the sim and relayed by the injector over DDS (same stamps)."""

from __future__ import annotations

import numpy as np
import pytest

from heli_fault_injector.faults import MODELS, FaultError, FaultSet, FaultSpec
from heli_model.imu import ImuModel, ImuParams


@pytest.mark.parametrize(
    'model,mag,match',
    [
        ('dropout', [0.1, 0.0], 'does not apply to target imu'),
        ('noise', [-0.1, 0.0], 'imu noise'),
        ('multiplicative', [1.5, 0.0], r'\[-1, 1\]'),
        ('frozen', [0.5, 0.0], 'mask'),
        ('additive', [float('nan'), 0.0], 'finite'),
    ],
)
def test_imu_faults_are_validated_as_the_others(model, mag, match):
    with pytest.raises(FaultError, match=match):
        FaultSpec.create('imu', model, mag, 1.0)


def test_imu_faults_act_on_the_gyro_pitch_and_yaw_rates_only_inside_their_window():
    assert 'dropout' not in MODELS['imu'] and 'additive' in MODELS['imu']
    fs = FaultSet([24.0, 15.0])
    fs.add(FaultSpec.create('imu', 'additive', [0.1, 0.0], 2.0, 1.0))
    fs.add(FaultSpec.create('imu', 'drift', [0.0, 0.5], 2.0))
    g = np.array([0.3, 1.0, -1.0])
    np.testing.assert_array_equal(fs.measure_imu(1.999, g), g)
    np.testing.assert_allclose(fs.measure_imu(2.5, g), [0.3, 1.1, -0.75])
    np.testing.assert_allclose(fs.measure_imu(3.0, g), [0.3, 1.0, -0.5])  # additive ended
    # sensor faults (encoders) do not touch the IMU and the other way round
    assert fs.measure(2.5, [1.0, 2.0]).tolist() == [1.0, 2.0]


def _nominal():
    from heli_smc_controller.core import build_nominal, controller_defaults

    return build_nominal(controller_defaults())


def test_controller_default_is_off_and_monitor_never_changes_the_control():
    from heli_smc_controller.core import controller_defaults
    from heli_smc_controller.fdi_mode import FdiMode

    assert controller_defaults()['fdi.mode'] == 'disabled'
    from heli_common.contract.params import package_defaults

    imu = ImuModel(
        ImuParams.from_mapping(package_defaults('heli_sim_node', 'sim.yaml', 'heli_sim_node'))
    )
    mon, act = FdiMode('monitor', _nominal()), FdiMode('active', _nominal())
    from heli_model.model import equilibrium_voltages

    x = np.array([0.5, 0.2, 0.0, 0.0])
    u_eq = np.asarray(equilibrium_voltages(_nominal(), 0.5), dtype=float)  # holds it at rest
    for k in range(400):  # a standing encoder bias of 0.2 rad on pitch from 1 s
        y = x[:2] + (np.array([0.2, 0.0]) if k >= 200 else 0.0)
        s = imu.measure(x)
        for m in (mon, act):
            m.observe(k * 0.005, y, s)
            m.sent(u_eq)
    assert mon.out.isolated and act.out.isolated
    np.testing.assert_array_equal(mon.measurement([0.7, 0.2]), [0.7, 0.2])
    assert mon.command([30.0, 1.0], [24.0, 1.0])[1].tolist() == [24.0, 1.0]
    np.testing.assert_allclose(act.measurement([0.7, 0.2]), [0.5, 0.2], atol=0.01)
    from heli_common.wire.conversions import stamp_to_ns
    from heli_fdi.fdi_msg import fdi_state_message

    msg = fdi_state_message(act.out, 123, mode=act.mode, compensating=act.compensating)
    assert stamp_to_ns(msg.header.stamp) == 123 and msg.mode == 'active'
    assert msg.location == 'sensor' and list(msg.axes) == [True, False]
    assert msg.compensating and act.compensating
    assert not mon.compensating
    assert not fdi_state_message(
        mon.out, 1, mode=mon.mode, compensating=mon.compensating
    ).compensating


@pytest.mark.ros
def test_sim_imu_is_relayed_with_the_measurement_stamps_and_faulted(graph, probe, tmp_path):
    from sensor_msgs.msg import Imu, JointState

    sched = tmp_path / 'schedule.yaml'
    sched.write_text(
        'heli_fault_injector:\n  ros__parameters:\n    schedule:\n'
        '      - "imu additive 0.25 0 0.1 0"\n'
    )
    # realtime: the plant steps without a controller (motors off), stamps are plant time
    graph.start(
        'heli_sim_node', params={'initial_state': [0.3, 0.0, 0.0, 0.0], 'end_stops.enable': True}
    )
    graph.start('heli_fault_injector', '--ros-args', '--params-file', str(sched))
    imu = probe.collect(Imu, '/heli/imu')
    raw = probe.collect(Imu, '/heli/imu_raw')
    js = probe.collect(JointState, '/heli/joint_states')
    gt = probe.collect(JointState, '/heli/ground_truth')
    stamp = lambda m: m.header.stamp.sec * 10**9 + m.header.stamp.nanosec

    def pairs() -> list:
        by_raw = {stamp(m) for m in raw}
        common = {stamp(m) for m in js} & {stamp(m) for m in gt}
        return [m for m in imu if stamp(m) in by_raw and stamp(m) in common]

    # realtime IMU flows only while read, and each of the probe's four readers is matched on its
    # own time: wait until 30 samples were seen on all four topics, not for counts on each
    assert probe.spin_until(lambda: len(pairs()) >= 30, timeout=30.0), (
        len(imu),
        len(raw),
        len(js),
        len(gt),
    )
    by_raw = {stamp(m): m for m in raw}
    paired = pairs()
    for m in paired:
        r = by_raw[stamp(m)]
        bias = 0.25 if stamp(m) >= 100_000_000 else 0.0
        assert m.angular_velocity.y == pytest.approx(r.angular_velocity.y + bias, abs=1e-12)
        assert m.angular_velocity.z == r.angular_velocity.z
        assert m.linear_acceleration.x == r.linear_acceleration.x
    # the accelerometer sees gravity at the true pitch (IMU at the pivot, noise 0.05 m/s²), the
    # gyro the true pitch rate (noise 0.002 rad/s)
    truth = {stamp(m): m for m in gt}
    both = [(by_raw[s_], truth[s_]) for s_ in by_raw if s_ in truth]
    assert len(both) >= 30
    res_a = [r.linear_acceleration.x - 9.81 * np.sin(g.position[0]) for r, g in both]
    res_q = [r.angular_velocity.y - g.velocity[0] for r, g in both]
    assert np.max(np.abs(res_a)) < 0.3 and abs(np.mean(res_a)) < 0.05
    assert np.max(np.abs(res_q)) < 0.012
