"""The laws against the paper's closed-form expressions (eqs 27-28, 31-32) on random states."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from heli_model.model import HeliParams, dynamics
from heli_smc_controller.core import build_nominal, controller_defaults
from heli_smc_controller.laws import (
    PID,
    BoundaryLayer,
    PaperSuperTwisting,
    ReachingLaw,
    SlidingSurface,
    SuperTwisting,
)

RNG = np.random.default_rng(20240601)
N = 500


@pytest.fixture(scope='module')
def nominal() -> HeliParams:
    return build_nominal(controller_defaults())


def random_states(n=N):
    y = np.stack([RNG.uniform(-1.2, 1.4, n), RNG.uniform(-3, 3, n)], axis=-1)
    y_dot = RNG.uniform(-2, 2, (n, 2))
    e = RNG.uniform(-1, 1, (n, 2))
    e_dot = RNG.uniform(-2, 2, (n, 2))
    r_ddot = RNG.uniform(-5, 5, (n, 2))
    return e, e_dot, r_ddot, y, y_dot


def paper_voltages(p: HeliParams, y, y_dot, bracket_th, bracket_ps):
    """Eqs 27-28 (and 31-32) written out term by term as printed, with K_1 of eq 29."""
    th, thd, psd = y[:, 0], y_dot[:, 0], y_dot[:, 1]
    ml2 = p.m_heli * p.l_cm**2
    j_th = p.j_eq_p + ml2  # eq 11
    j_ps = p.j_eq_y + ml2 * np.cos(th) ** 2  # eq 12
    q_th = (
        p.b_p * thd + p.m_heli * p.g * p.l_cm * np.cos(th) + ml2 * np.sin(th) * np.cos(th) * psd**2
    )  # eq 13
    q_ps = p.b_y * psd - 2 * ml2 * np.sin(th) * np.cos(th) * thd * psd  # eq 14
    k1 = 1.0 / (p.k_pp * p.k_yy - p.k_py * p.k_yp)  # eq 29
    v_p = k1 * (
        p.k_yy * j_th * bracket_th + p.k_yy * q_th - p.k_py * j_ps * bracket_ps - p.k_py * q_ps
    )
    v_y = -k1 * (
        p.k_yp * j_th * bracket_th + p.k_yp * q_th - p.k_pp * j_ps * bracket_ps - p.k_pp * q_ps
    )
    return np.stack([v_p, v_y], axis=-1)


def test_reaching_law_is_eqs_27_28(nominal):
    c, xi = np.array([4.0, 3.0]), np.array([10.0, 5.0])
    e, e_dot, r_ddot, y, y_dot = random_states()
    law = ReachingLaw(nominal, c, xi)
    u = law.step(0.005, e, e_dot, r_ddot, y, y_dot)
    s = c * e + e_dot  # eq 21
    br = c * e_dot + r_ddot + xi * np.sign(s)  # brackets of eqs 27-28
    np.testing.assert_allclose(
        u,
        paper_voltages(nominal, y, y_dot, br[:, 0], br[:, 1]),
        rtol=1e-12,
        atol=1e-9,
        err_msg='reaching law != eqs 27-28',
    )
    np.testing.assert_allclose(law.s, s, rtol=1e-14)


def test_paper_super_twisting_is_eqs_31_32(nominal):
    c, xi = np.array([4.0, 3.0]), np.array([10.0, 5.0])
    e, e_dot, r_ddot, y, y_dot = random_states()
    u = PaperSuperTwisting(nominal, c, xi).step(0.005, e, e_dot, r_ddot, y, y_dot)
    s = c * e + e_dot
    br = c * e_dot + r_ddot + 1.1 * xi * np.sign(s) + np.sqrt(xi) * np.sqrt(np.abs(s)) * np.sign(s)
    np.testing.assert_allclose(
        u,
        paper_voltages(nominal, y, y_dot, br[:, 0], br[:, 1]),
        rtol=1e-12,
        atol=1e-9,
        err_msg='paper super-twisting != eqs 31-32',
    )


def test_super_twisting_is_levant_with_integral_state(nominal):
    c, k1, k2 = np.array([4.0, 3.0]), np.array([6.5, 4.5]), np.array([20.0, 10.0])
    law = SuperTwisting(nominal, c, k1, k2, z_max=[1e9, 1e9], v_max=[1e9, 1e9])
    e, e_dot, r_ddot, y, y_dot = random_states()
    law.reset((N,))
    z0 = RNG.uniform(-3, 3, (N, 2))
    law.load_state({'z': z0})
    dt = 0.005
    u = law.step(dt, e, e_dot, r_ddot, y, y_dot)
    s = c * e + e_dot
    br = c * e_dot + r_ddot + k1 * np.sqrt(np.abs(s)) * np.sign(s) - z0
    np.testing.assert_allclose(
        u, paper_voltages(nominal, y, y_dot, br[:, 0], br[:, 1]), rtol=1e-12, atol=1e-9
    )
    np.testing.assert_allclose(law.z, z0 - k2 * np.sign(s) * dt, rtol=1e-14)  # z_dot = -k2 sgn(s)


def test_boundary_layer_and_surface(nominal):
    c, xi, phi = np.array([4.0, 3.0]), np.array([10.0, 5.0]), np.array([0.2, 0.3])
    e, e_dot, r_ddot, y, y_dot = random_states()
    u = BoundaryLayer(nominal, c, xi, phi).step(0.005, e, e_dot, r_ddot, y, y_dot)
    s = SlidingSurface(c)(e, e_dot)
    br = c * e_dot + r_ddot + xi * np.clip(s / phi, -1, 1)
    np.testing.assert_allclose(
        u, paper_voltages(nominal, y, y_dot, br[:, 0], br[:, 1]), rtol=1e-12, atol=1e-9
    )
    np.testing.assert_allclose(SlidingSurface.error([1.0, 2.0], [0.25, 0.5]), [0.75, 1.5])


def test_sign_convention_gives_s_dot_minus_switching(nominal):
    """With plant = nominal and exact rates the law's voltages make s_dot = -xi sgn(s) (eq 26)."""
    c, xi = np.array([4.0, 3.0]), np.array([10.0, 5.0])
    e, e_dot, r_ddot, y, y_dot = random_states()
    u = ReachingLaw(nominal, c, xi).step(0.005, e, e_dot, r_ddot, y, y_dot)
    y_ddot = dynamics(nominal, np.concatenate([y, y_dot], axis=-1), u)[:, 2:]
    s = c * e + e_dot
    s_dot = c * e_dot + r_ddot - y_ddot  # eq 23
    np.testing.assert_allclose(s_dot, -xi * np.sign(s), atol=1e-9)


def test_pid_per_axis_with_gravity_feed_forward(nominal):
    from heli_model.model import equilibrium_voltages

    kp, ki, kd = np.array([30.0, 10.0]), np.array([10.0, 3.0]), np.array([10.0, 6.0])
    pid = PID(nominal, kp, ki, kd, i_max=[100, 100], v_max=[1e9, 1e9], gravity_ff=True)
    e, e_dot, r_ddot, y, y_dot = random_states()
    pid.reset((N,))
    u1 = pid.step(0.005, e, e_dot, r_ddot, y, y_dot)
    np.testing.assert_allclose(
        u1, kp * e + kd * e_dot + equilibrium_voltages(nominal, y[:, 0]), rtol=1e-12
    )
    u2 = pid.step(0.005, e, e_dot, r_ddot, y, y_dot)
    np.testing.assert_allclose(u2 - u1, ki * e * 0.005, rtol=1e-9, atol=1e-12)


def test_pid_integral_is_bounded_and_frozen_in_saturation(nominal):
    pid = PID(
        nominal, [1, 1], [10, 10], [0, 0], i_max=[2.0, 2.0], v_max=[24, 15], gravity_ff=False
    )
    for _ in range(2000):
        u = pid.step(
            0.005, np.array([0.5, 0.5]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
        )
    assert np.all(np.abs(u - 0.5) <= 2.0 + 1e-12)
    pid.reset()
    for _ in range(100):
        pid.step(
            0.005, np.array([100.0, 100.0]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
        )
    assert np.all(pid.integral == 0.0), 'integral grew while the output was saturated'


def test_vectorised_batch_equals_loop(nominal):
    c, k1, k2 = [4.0, 3.0], [6.5, 4.5], [20.0, 10.0]
    batch = SuperTwisting(nominal, c, k1, k2, [40, 25], [24, 15])
    batch.reset((8,))
    e, e_dot, r_ddot, y, y_dot = random_states(8)
    ub = [batch.step(0.005, e, e_dot, r_ddot, y, y_dot) for _ in range(3)]
    for i in range(8):
        one = SuperTwisting(nominal, c, k1, k2, [40, 25], [24, 15])
        for k in range(3):
            np.testing.assert_allclose(
                one.step(0.005, e[i], e_dot[i], r_ddot[i], y[i], y_dot[i]), ub[k][i], rtol=1e-13
            )


def test_bad_gains_are_refused(nominal):
    with pytest.raises(ValueError, match='c must be > 0'):
        ReachingLaw(nominal, [0.0, 1.0], [1, 1])
    with pytest.raises(ValueError, match='2 values'):
        ReachingLaw(nominal, [1.0, 1.0, 1.0], [1, 1])
    with pytest.raises(ValueError, match='finite'):
        SuperTwisting(nominal, [1, 1], [np.nan, 1], [1, 1], [1, 1], [24, 15])


@pytest.mark.parametrize('module', ['laws', 'differentiator', 'reference', 'core', 'closed_loop'])
def test_core_modules_do_not_import_rclpy(module):
    code = (
        f'import sys, heli_smc_controller.{module}; '
        "assert 'rclpy' not in sys.modules, 'rclpy imported'"
    )
    subprocess.run([sys.executable, '-c', code], check=True)


def test_anti_windup_freezes_exactly_as_written_out(nominal):
    """The integral states move as the conditional integration reads, written out in full:
    SuperTwisting (with a k2 = 0 axis) and PID, voltages around and beyond the limits, inf."""
    rng = np.random.default_rng(5)
    v_max = np.array([24.0, 15.0])
    for k2 in ([20.0, 10.0], [20.0, 0.0]):
        law = SuperTwisting(nominal, [4.0, 3.0], [6.5, 4.5], k2, [40.0, 25.0], v_max)
        law.reset((500,))
        z0 = rng.uniform(-30, 30, (500, 2))
        law.z = z0.copy()
        s = rng.choice([-1.0, 0.0, 1.0], (500, 2)) * rng.uniform(0.1, 2, (500, 2))
        u = rng.uniform(-40, 40, (500, 2))
        u[0] = [np.inf, -np.inf]
        law._after(s, u, 0.005)
        z_dot = -np.asarray(k2) * np.sign(s)
        frozen = ((u > v_max) & (z_dot < 0)) | ((u < -v_max) & (z_dot > 0))
        want = np.clip(z0 + np.where(frozen, 0.0, z_dot) * 0.005, -law.z_max, law.z_max)
        np.testing.assert_array_equal(law.z, want)
    pid = PID(nominal, [60, 40], [20, 15], [12, 15], [10, 8], v_max, gravity_ff=False)
    pid.reset((500,))
    i0 = rng.uniform(-0.3, 0.3, (500, 2))
    pid.integral = i0.copy()
    e = rng.choice([-1.0, 0.0, 1.0], (500, 2)) * rng.uniform(0.01, 1, (500, 2))
    e_dot = rng.uniform(-5, 5, (500, 2))
    y = np.zeros((500, 2))
    u = pid.step(0.005, e, e_dot, None, y, y)
    grow = e * 0.005
    frozen = ((u > v_max) & (grow > 0)) | ((u < -v_max) & (grow < 0))
    lim = pid.i_max / pid.ki
    np.testing.assert_array_equal(
        pid.integral, np.clip(i0 + np.where(frozen, 0.0, grow), -lim, lim)
    )
