"""FDI and compensation on the pure core (heli_fdi.fdi, .compensation, .loop); no rclpy.

The paper's additive sensor fault (0.2 rad on both encoders at 25 s, SPEC 6): passive, the true
error equals the bias (SPEC 7.4); active, it is removed within 3 s and the fault is isolated to the
encoders within 1 s. Ten minutes of fault-free running with sensor noise raise no alarm.
"""

import math

import numpy as np
import pytest

from heli_fdi.compensation import Compensator, compensate_command, compensate_measurement
from heli_fdi.fdi import CHANNELS, LOCATIONS, FdiConfig, normal_quantile, threshold
from heli_fdi.metrics import (
    detection_delay,
    false_alarms_per_hour,
    isolation_correct,
    recovery_time,
    tracking_after_fault,
    true_fault,
)
from heli_robustness.fdi_loop import build_fdi, build_imu, fdi_defaults, run_loop

SENSOR_ADDITIVE = {'target': 'sensor', 'model': 'additive', 'magnitude': [0.2, 0.2], 'start': 25.0}


@pytest.fixture(scope='module')
def sensor_active():
    return run_loop(30.0, faults=[SENSOR_ADDITIVE], compensate=True)


@pytest.fixture(scope='module')
def sensor_passive():
    return run_loop(30.0, faults=[SENSOR_ADDITIVE], compensate=False)


def test_active_mode_removes_the_sensor_bias_within_3_s(sensor_active):
    r = sensor_active
    e = np.abs(r.r[:, 0] - r.x[:, 0])
    late = r.t >= 28.0
    assert np.max(e[late]) < 0.02, f'true pitch error after 28 s up to {np.max(e[late]):.4f} rad'
    assert recovery_time(r.t, r.r[:, 0] - r.x[:, 0], 25.0, tol=0.02) <= 3.0
    # yaw too (relative yaw from the gyro: the onset of the bias is observable)
    assert np.max(np.abs(r.r[late, 1] - r.x[late, 1])) < 0.02


def test_sensor_fault_isolated_to_the_encoders_within_1_s(sensor_active):
    r = sensor_active
    delay = detection_delay(float(r.t_detect), 25.0)
    assert 0.0 <= delay < 1.0
    first = int(np.argmax(r.isolated))
    assert r.isolated[first] and r.t[first] - 25.0 < 1.0
    assert LOCATIONS[int(r.location[first])] == 'sensor'
    assert r.axes[first].tolist() == [True, True]
    state = r.final.element()
    assert isolation_correct(state['fault'], true_fault([SENSOR_ADDITIVE]))
    np.testing.assert_allclose(state['fault']['estimate']['bias'], [0.2, 0.2], atol=0.01)
    np.testing.assert_allclose(state['fault']['estimate']['additive'], [0.2, 0.2], atol=0.01)
    assert not r.alarm[r.t < 25.0].any()


def test_passive_mode_keeps_the_bias_as_true_error(sensor_passive):
    # SPEC 7.4: output feedback tracks the biased reading; the FDI still isolates it
    r = sensor_passive
    late = r.t >= 28.0
    np.testing.assert_allclose(np.abs(r.r[late, 0] - r.x[late, 0]).mean(), 0.2, atol=0.01)
    assert LOCATIONS[int(r.final.location)] == 'sensor'


def test_ten_minutes_fault_free_with_noise_raise_no_alarm():
    # 10 independent loops x 60 s = 10 min, each with its initial step transient and IMU noise
    fdi = build_fdi(shape=(10,))
    r = run_loop(60.0, fdi=fdi, imu=build_imu(seed=11), x0=np.zeros((10, 4)), record_every=20)
    assert not r.alarm.any(), f'alarms in loops {np.nonzero(r.alarm.any(axis=0))[0].tolist()}'
    assert not r.detected[-1].any()
    worst = float(np.max(r.statistic))
    assert worst < fdi.h, (worst, fdi.h)
    assert false_alarms_per_hour(0, 600.0) == 0.0


def test_actuator_loss_isolated_and_estimated():
    f = {'target': 'actuator', 'model': 'multiplicative', 'magnitude': [0.3, 0.0], 'start': 6.0}
    r = run_loop(8.0, faults=[f])
    st = r.final.element()['fault']
    assert st['location'] == 'actuator' and st['model'] == 'multiplicative'
    assert st['axes'] == ['pitch']
    assert st['estimate']['loss'][0] == pytest.approx(0.3, abs=0.03)
    assert detection_delay(float(r.t_detect), 6.0) < 0.5


def test_threshold_is_the_union_bound():
    assert normal_quantile(0.975) == pytest.approx(1.959964, abs=1e-6)
    assert normal_quantile(1 - 1e-9) == pytest.approx(5.997807, abs=1e-5)
    h = threshold(0.01, 200.0, 6)
    alpha = 0.01 / (3600 * 200 * 6)
    assert math.erfc(h / math.sqrt(2)) == pytest.approx(alpha, rel=1e-6)
    assert build_fdi().h == pytest.approx(threshold(0.01, 200.0))


def test_bad_input_is_refused_not_absorbed():
    fdi = build_fdi()
    g, a = np.zeros(3), np.array([0.0, 0.0, -9.81])
    fdi.update(0.0, [0.0, 0.0], g, a)
    with pytest.raises(ValueError, match='non-finite'):
        fdi.update(0.005, [math.nan, 0.0], g, a, [0.0, 0.0])
    with pytest.raises(ValueError, match='not after'):
        fdi.update(0.0, [0.0, 0.0], g, a, [0.0, 0.0])
    out = fdi.update(0.005, [0.0, 0.0], g, a, [0.0, 0.0])  # still usable
    assert not out.detected


def test_config_refuses_missing_and_bad_values():
    v = dict(fdi_defaults())
    v['fdi.window'] = -1.0
    with pytest.raises(ValueError, match='fdi.window'):
        FdiConfig.from_mapping(v)
    v = dict(fdi_defaults())
    del v['fdi.sigma.model_yaw']
    with pytest.raises(KeyError, match='model_yaw'):
        FdiConfig.from_mapping(v)


def test_compensator_from_published_state(sensor_active):
    from heli_fdi.fdi_msg import fdi_state_message
    from heli_interfaces.msg import FdiState

    state = fdi_state_message(sensor_active.final, 30_000_000_000)
    comp = Compensator(enable=False)
    comp.update(state)
    np.testing.assert_array_equal(comp.measurement([1.2, 2.2]), [1.2, 2.2])  # off: identity
    comp = Compensator(enable=True)
    comp.update(state)
    np.testing.assert_allclose(comp.measurement([1.2, 2.2]), [1.0, 2.0], atol=0.01)
    np.testing.assert_array_equal(comp.command([5.0, -2.0]), [5.0, -2.0])
    act = FdiState(
        location='actuator',
        model='multiplicative',
        axes=[True, False],
        loss=[0.3, 0.2],
        compensating=True,
    )
    comp.update(act)
    np.testing.assert_allclose(comp.command([7.0, -2.0]), [10.0, -2.0])
    add = FdiState(
        location='actuator',
        model='additive',
        axes=[True, True],
        loss=[0.1, 0.2],
        compensating=True,
    )
    comp.update(add)
    np.testing.assert_allclose(comp.command([1.0, 1.0]), [1.0 + 2.4, 1.0 + 3.0])
    with pytest.raises(ValueError):
        comp.update({'nothing': 1})


def test_array_compensation_matches(sensor_active):
    out = sensor_active.final
    np.testing.assert_allclose(compensate_measurement(out, [1.2, 2.2]), [1.0, 2.0], atol=0.01)
    np.testing.assert_array_equal(compensate_command(out, [3.0, 1.0], [24.0, 15.0]), [3.0, 1.0])


def test_tracking_metrics_closed_form():
    t = np.arange(0, 10, 0.01)
    r = np.ones((t.size, 2))
    x = np.where(t[:, None] >= 5.0, 0.8, 1.0) * np.ones((1, 2))
    m = tracking_after_fault(t, r, x, 5.0, settle=1.0)
    assert m['pitch']['steady_abs'] == pytest.approx(0.2)
    assert m['pitch']['IAE'] == pytest.approx(0.2 * 5.0, rel=1e-2)
    assert math.isnan(m['pitch']['recovery_time'])
    assert len(CHANNELS) == 6
