"""The IMU model against closed forms (heli_model.imu); pure, no rclpy."""

import numpy as np
import pytest

from heli_model.imu import (
    ImuModel,
    ImuParams,
    body_rates,
    euler_rates_from_gyro,
    pitch_from_accel,
    specific_force,
)
from heli_robustness.fdi_loop import imu_defaults

G = 9.81


@pytest.mark.parametrize('theta', [-0.7069, 0.0, 0.3, 1.0, 1.4])
def test_at_rest_accelerometer_reads_gravity_in_body_frame(theta):
    x = np.array([theta, 2.0, 0.0, 0.0])
    f = specific_force(x, G)
    np.testing.assert_allclose(f, [G * np.sin(theta), 0.0, -G * np.cos(theta)], atol=1e-12)
    assert np.linalg.norm(f) == pytest.approx(G, rel=1e-12)
    assert pitch_from_accel(f) == pytest.approx(theta, abs=1e-12)


def test_accelerometer_does_not_see_yaw():
    f = [specific_force(np.array([0.4, psi, 0.0, 0.0]), G) for psi in (-3.0, 0.0, 1.0, 2.5)]
    np.testing.assert_allclose(f, np.broadcast_to(f[0], (4, 3)), atol=1e-12)


def test_gyro_is_the_euler_rates_and_inverts():
    x = np.array([0.6, 1.0, 0.3, -0.8])
    w = body_rates(x)
    np.testing.assert_allclose(w, [0.8 * np.sin(0.6), 0.3, -0.8 * np.cos(0.6)], atol=1e-12)
    # |ω| of a yaw about the vertical plus a pitch about the body y axis
    assert np.linalg.norm(w) == pytest.approx(np.hypot(0.3, 0.8), rel=1e-12)
    np.testing.assert_allclose(euler_rates_from_gyro(w, 0.6), [0.3, -0.8], atol=1e-12)


def test_pure_pitch_rate_and_pure_yaw_rate_at_level():
    np.testing.assert_allclose(body_rates([0.0, 0.0, 0.5, 0.0]), [0.0, 0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(body_rates([0.0, 0.0, 0.0, 0.7]), [0.0, 0.0, 0.7], atol=1e-15)


def test_lever_arm_centripetal_closed_form():
    # level body spinning in yaw at ω about z, IMU at ρ = [a, 0, 0] along the boom:
    # centripetal acceleration ω² a towards the axis (−x in the body frame)
    a, w = 0.3, 2.0
    f = specific_force(np.array([0.0, 0.0, 0.0, w]), G, lever_arm=[a, 0, 0], acc=[0.0, 0.0])
    np.testing.assert_allclose(f, [-w * w * a, 0.0, -G], atol=1e-12)
    # pitch acceleration α about y at ρ = [a, 0, 0]: tangential α × ρ = [0, 0, −α a] (nose up)
    f = specific_force(np.array([0.0, 0.0, 0.0, 0.0]), G, lever_arm=[a, 0, 0], acc=[1.5, 0.0])
    np.testing.assert_allclose(f, [0.0, 0.0, -G - 1.5 * a], atol=1e-12)


def test_noise_and_bias_are_seeded_and_sized():
    v = dict(imu_defaults())
    v['imu.gyro_bias'] = [0.01, -0.02, 0.03]
    v['imu.gyro_noise'] = [0.002, 0.002, 0.002]
    imu = ImuModel(ImuParams.from_mapping(v))
    x = np.zeros((20000, 4))
    s1 = imu.measure(x)
    imu.reset()
    s2 = imu.measure(x)
    np.testing.assert_array_equal(s1.gyro, s2.gyro)
    np.testing.assert_allclose(s1.gyro.mean(axis=0), [0.01, -0.02, 0.03], atol=1e-4)
    np.testing.assert_allclose(s1.gyro.std(axis=0), 0.002, rtol=0.03)
    np.testing.assert_allclose(s1.accel.mean(axis=0), [0.0, 0.0, -G], atol=2e-3)


def test_bad_parameters_refused():
    v = dict(imu_defaults())
    v['imu.gyro_noise'] = [0.1, -1.0, 0.0]
    with pytest.raises(ValueError, match='gyro_noise'):
        ImuParams.from_mapping(v)
    v = dict(imu_defaults())
    del v['imu.seed']
    with pytest.raises(KeyError, match='imu.seed'):
        ImuParams.from_mapping(v)
