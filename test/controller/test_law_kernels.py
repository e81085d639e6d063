"""The laws' scalar kernels (``heli_smc_controller.laws.*_scalar``) against the NumPy laws, one
to one: each kernel on Python floats, element by element, against the law's NumPy code on a batch
of random states with the edge cases (s = 0, -0 and NaN, the boundary layer's |s| = φ, raw
voltages on and beyond ±v_max). Pure (no rclpy, no numba).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from heli_model.model import equilibrium_scalar
from heli_smc_controller import laws
from heli_smc_controller.core import build_nominal, controller_defaults
from heli_smc_controller.laws import (
    PID,
    BoundaryLayer,
    PaperSuperTwisting,
    ReachingLaw,
    SuperTwisting,
)

RNG = np.random.default_rng(2424)
N = 1000
V_MAX = np.array([24.0, 15.0])


@pytest.fixture(scope='module')
def nominal():
    return build_nominal(controller_defaults())


def assert_same(kernel_values, numpy_values) -> None:
    """Bit for bit (NaN where NaN; -0 and 0 compare equal)."""
    np.testing.assert_array_equal(np.asarray(kernel_values), np.asarray(numpy_values))


def each(kernel, *columns) -> np.ndarray:
    """``kernel`` on Python floats per element of the (N, 2) columns (scalars broadcast)."""
    cols = np.broadcast_arrays(*(np.asarray(c, dtype=float) for c in columns))
    out = [kernel(*(float(c[idx]) for c in cols)) for idx in np.ndindex(cols[0].shape)]
    return np.array(out).reshape(cols[0].shape + np.shape(out[0]))


def sliding_variables(n: int = N) -> np.ndarray:
    """Random s (rad/s) of several sizes, with 0, -0, NaN, ±inf, ±1 and tiny values."""
    s = RNG.normal(size=(n, 2)) * 10.0 ** RNG.integers(-4, 3, (n, 2))
    s[:8] = [[0.0, -0.0], [math.nan, 1.0], [math.inf, -math.inf], [1.0, -1.0]] * 2
    s[8:10] = [[5e-324, -5e-324], [1e-300, -1e300]]
    return s


def per_axis(gain, shape=(N, 2)) -> np.ndarray:
    return np.broadcast_to(np.asarray(gain, dtype=float), shape)


def test_surface_and_acceleration_kernels_are_the_laws_own():
    """Eq 21 and the brackets of eqs 27–28: the NumPy laws evaluate these very kernels on arrays;
    on floats they give the same numbers."""
    c = np.array([8.0, 6.0])
    e, e_dot, r_ddot, v = (RNG.normal(size=(N, 2)) for _ in range(4))
    e[0], e_dot[1], v[2] = math.nan, math.nan, math.nan
    surface = laws.SlidingSurface(c)
    assert_same(each(laws.sliding_variable_scalar, per_axis(c), e, e_dot), surface(e, e_dot))
    law = ReachingLaw(None, c, [10.0, 5.0])
    assert_same(
        each(laws.acceleration_scalar, per_axis(c), e_dot, r_ddot, v),
        law.acceleration(e_dot, r_ddot, v),
    )


def test_reaching_law_kernel(nominal):
    law = ReachingLaw(nominal, [8.0, 6.0], [10.0, 0.0])  # ξ = 0 on yaw: 0 · sgn(s)
    s = sliding_variables()
    assert_same(each(laws.reaching_law_scalar, per_axis(law.xi), s), law.switching(s, 0.005))


def test_paper_super_twisting_kernel(nominal):
    law = PaperSuperTwisting(nominal, [8.0, 6.0], [10.0, 2.0])
    s = sliding_variables()
    got = each(laws.paper_super_twisting_scalar, per_axis(law._a), per_axis(law._b), s)
    assert_same(got, law.switching(s, 0.005))


def test_super_twisting_kernels(nominal):
    """The switching term with its state z, and z's update: conditional integration on, just
    inside and beyond ±v_max in both directions, the ±z_max bound, NaN."""
    law = SuperTwisting(nominal, [8.0, 6.0], [6.0, 6.0], [20.0, 30.0], [4.0, 3.0], V_MAX)
    law.reset((N,))
    s = sliding_variables()
    law.z = RNG.uniform(-5.0, 5.0, (N, 2))
    law.z[:4] = [[4.0, -3.0], [-4.0, 3.0], [0.0, -0.0], [math.nan, 0.0]]
    z = np.array(law.z)
    got_v = each(laws.super_twisting_scalar, per_axis(law.k1), z, s)
    assert_same(got_v, law.switching(s, 0.005))
    u = RNG.normal(size=(N, 2)) * 30.0
    bounds = [V_MAX, -V_MAX, V_MAX + 1e-9, -V_MAX - 1e-9, np.nextafter(V_MAX, 0), [0.0, -0.0]]
    u[10:16] = bounds
    u[16] = [math.nan, math.inf]
    for dt in (0.0, 0.005):
        law.z = np.array(z)
        law._after(s, u, dt)
        got_z = each(
            laws.super_twisting_integral_scalar,
            z, s, u, dt, per_axis(law.k2), per_axis(law.z_max), per_axis(law.v_max),
        )  # fmt: skip
        assert_same(got_z, law.z)
    moving = np.isfinite(s) & (s != 0)
    assert np.any((got_z == z) & moving)  # held by the conditional integration
    assert np.any((np.abs(got_z) == law.z_max) & (np.abs(z) != law.z_max))  # bounded


def test_boundary_layer_kernels(nominal):
    law = BoundaryLayer(nominal, [8.0, 6.0], [10.0, 5.0], [0.5, 2.0])
    s = sliding_variables()
    s[20:24] = [[0.5, 2.0], [-0.5, -2.0], [0.5 + 1e-12, 2.0 - 1e-12], [0.25, -1.0]]  # |s| = φ
    got = each(laws.boundary_layer_scalar, per_axis(law.xi), per_axis(law.phi), s)
    assert_same(got, law.switching(s, 0.005))
    x = sliding_variables()[:, 0]
    x[:4] = [1.0, -1.0, np.nextafter(1.0, 2.0), -np.nextafter(1.0, 2.0)]
    assert_same(each(laws.sat_scalar, x), laws.sat(x))


@pytest.mark.parametrize('gravity_ff', [False, True])
def test_pid_kernels(nominal, gravity_ff):
    """The voltage and the stored integral, the integral frozen on and beyond ±v_max, the
    ±i_max/k_i bound, k_i = 0 on one axis."""
    law = PID(nominal, [30.0, 20.0], [8.0, 0.0], [15.0, 10.0], [4.0, 3.0], V_MAX, gravity_ff)
    law.reset((N,))
    integral = RNG.uniform(-1.0, 1.0, (N, 2))
    integral[:2] = [[0.5, 0.0], [-0.5, -0.0]]  # k_i ∫e = ±i_max
    e = RNG.normal(size=(N, 2)) * 0.8
    e_dot = RNG.normal(size=(N, 2)) * 2.0
    e[2], e_dot[3] = [0.0, -0.0], [math.nan, 0.0]
    y = np.stack([RNG.uniform(-1.2, 1.4, N), RNG.uniform(-3, 3, N)], -1)
    law.integral = np.array(integral)
    u = law.step(0.005, e, e_dot, None, y, None)
    raw = each(
        laws.pid_scalar,
        per_axis(law.kp), per_axis(law.ki), per_axis(law.kd), per_axis(law.i_max),
        integral, e, e_dot,
    )  # fmt: skip
    if gravity_ff:  # the feed-forward is added between the two kernels, as PID.step does
        k = nominal.terms
        ff = each(lambda th: equilibrium_scalar(k, th), y[:, 0])
        raw = raw + ff
        np.testing.assert_allclose(raw, u, rtol=1e-13, atol=1e-12)  # math's sin, NumPy's
        raw = np.array(u)  # the integral from the NumPy voltages: one kernel at a time
    else:
        assert_same(raw, u)
    got = each(
        laws.pid_integral_scalar,
        integral, e, raw, 0.005, per_axis(law.v_max), per_axis(law._int_max),
    )  # fmt: skip
    assert_same(got, law.integral)
    assert np.any(np.abs(u) > law.v_max)  # the anti-windup's frozen case occurs


def test_every_kernel_is_listed():
    names = {f.__name__ for f in laws.SCALAR_KERNELS}
    assert names == {n for n in laws.__all__ if n.endswith('_scalar')}
