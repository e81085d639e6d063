"""The scalar kernels of heli_model (``heli_model.scalar``, ``heli_model.model.*_scalar``) against
the NumPy functions they mirror, one to one, on random floats and the edge cases (0, -0, NaN, inf,
saturation bounds, rounding ties). Each kernel is called on Python floats, element by element;
the NumPy function on the whole array, as the batched loops call it. Pure (no rclpy, no numba).
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from heli_model import model, scalar
from heli_model.plant import plant_params
from heli_sim_node.defaults import sim_defaults

RNG = np.random.default_rng(24)
N = 2000
EDGE = [0.0, -0.0, math.nan, math.inf, -math.inf, 0.5, -0.5, 1.5, 2.5, -2.5, 1.0, -1.0]
EDGE += [2.0**52 - 0.5, 2.0**52, 2.0**53 + 2.0, -(2.0**52) + 0.5, 5e-324, 1e300, -1e300]


def floats(n: int = N, scale: float = 10.0) -> np.ndarray:
    """Random floats of several magnitudes, then :data:`EDGE`."""
    x = RNG.normal(size=n) * scale * 10.0 ** RNG.integers(-3, 4, n)
    return np.concatenate([x, EDGE])


def assert_same(kernel_values, numpy_values, err_msg: str = '') -> None:
    """Bit for bit: equal values with equal sign bits (so ±0 too), NaN where NaN."""
    a = np.asarray(kernel_values, dtype=float)
    b = np.asarray(numpy_values, dtype=float)
    assert a.shape == b.shape, err_msg
    nan = np.isnan(b)
    np.testing.assert_array_equal(np.isnan(a), nan, err_msg=err_msg)
    np.testing.assert_array_equal(a[~nan], b[~nan], err_msg=err_msg)
    np.testing.assert_array_equal(np.signbit(a[~nan]), np.signbit(b[~nan]), err_msg=err_msg)


def each(kernel, *columns) -> np.ndarray:
    """``kernel`` on Python floats, one call per element of the columns."""
    return np.array([kernel(*(float(c) for c in row)) for row in zip(*columns)])


@pytest.fixture(scope='module')
def params():
    return plant_params(sim_defaults())


# -- NumPy's element-wise functions -------------------------------------------------------------
def test_sign_is_np_sign():
    x = floats()
    assert_same(each(scalar.sign, x), np.sign(x))


@pytest.mark.parametrize(
    ('kernel', 'ufunc'), [(scalar.maximum, np.maximum), (scalar.minimum, np.minimum)]
)
def test_maximum_and_minimum_are_numpys(kernel, ufunc):
    a, b = floats(), floats()
    pairs = [(a, b), (a, a), (-a, a), (a, np.full_like(a, math.nan)), (a, np.zeros_like(a))]
    pairs.append((np.array([-0.0, 0.0, -0.0, 0.0]), np.array([0.0, -0.0, -0.0, 0.0])))
    for x, y in pairs:
        assert_same(each(kernel, x, y), ufunc(x, y))


def test_clip_is_minimum_of_maximum():
    x = floats()
    lo, hi = -np.abs(floats()), np.abs(floats())
    assert_same(each(scalar.clip, x, lo, hi), np.minimum(np.maximum(x, lo), hi))
    ones = np.ones_like(x)
    assert_same(each(scalar.clip, x, -ones, ones), np.minimum(np.maximum(x, -1.0), 1.0))


def test_rint_is_np_rint_ties_to_even():
    halves = np.arange(-200, 201) * 0.5  # every tie between -100 and 100
    near = np.nextafter(halves, np.inf)
    for x in (floats(), floats(scale=1e-3), halves, near, np.nextafter(halves, -np.inf)):
        assert_same(each(scalar.rint, x), np.rint(x))


# -- the model's equations ----------------------------------------------------------------------
def _states(n: int = N, inf: bool = True):
    """Random states and voltages, with zeros and NaN (and inf: math.sin(inf) raises on floats,
    where NumPy and the compiled kernels give NaN, so not where a kernel takes a sine)."""
    x = RNG.normal(size=(n, 4)) * [1.0, 2.0, 3.0, 3.0]
    x[:8] = 0.0
    x[8, 0] = x[9, 2] = x[10, 3] = math.nan  # NaN reaches every output it enters
    if inf:
        x[11, 0] = x[12, 2] = math.inf
    u = RNG.normal(size=(n, 2)) * 15.0
    u[:4] = 0.0
    u[13] = math.nan
    return x, u


def test_torques_and_accelerations_are_dynamics(params):
    """accel_scalar and torques_scalar on floats give the accelerations of dynamics()'s
    array path (sin and cos of the same angle taken once, so only the kernels are compared)."""
    x, u = _states()
    k = params.terms
    with np.errstate(invalid='ignore'):  # sin and cos of inf
        ref = model.dynamics(params, x, u)
        s, c = np.sin(x[:, 0]), np.cos(x[:, 0])
        j_ref = model.inertia(params, x[:, 0])[1]
        q_ref = np.stack(model.generalized_forces(params, x), -1)
    t_th, t_ps = each(lambda up, uy: model.torques_scalar(k, up, uy), u[:, 0], u[:, 1]).T
    got = each(lambda *a: model.accel_scalar(k, *a), s, c, x[:, 2], x[:, 3], t_th, t_ps)
    assert_same(got, ref[:, 2:])
    assert_same(each(lambda cc: model.inertia_scalar(k, cc), c)[:, 1], j_ref)
    assert_same(each(lambda *a: model.forces_scalar(k, *a), s, c, x[:, 2], x[:, 3]), q_ref)


@pytest.mark.parametrize('substeps', [1, 2])
def test_rk4_kernel_is_rk4_step(params, substeps):
    """rk4_scalar on floats (math's sin and cos) against rk4_step's array path (NumPy's)."""
    x, u = _states(400, inf=False)
    k, h = params.terms, 0.005 / substeps
    with np.errstate(all='ignore'):
        ref = model.rk4_step(params, x, u, 0.005, substeps=substeps)
        got = np.array(
            [
                model.rk4_scalar(
                    k, *map(float, xi), *model.torques_scalar(k, *map(float, ui)), h, substeps
                )
                for xi, ui in zip(x, u)
            ]
        )
    if np.array_equal(np.sin(x[:, 0]), [math.sin(v) for v in x[:, 0]], equal_nan=True):
        assert_same(got, ref)  # NumPy's sin is libm's here: bit for bit
    else:  # pragma: no cover - a NumPy with its own SIMD sin
        np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13, equal_nan=True)


def test_inverse_kernels_are_inverse_dynamics_and_equilibrium(params):
    x, _ = _states(inf=False)
    acc = RNG.normal(size=(x.shape[0], 2)) * 5.0
    acc[:3] = 0.0
    acc[14] = math.nan
    k = params.terms
    with np.errstate(all='ignore'):
        ref = model.inverse_dynamics(params, x, acc)
        s, c = np.sin(x[:, 0]), np.cos(x[:, 0])
        got = each(lambda *a: model.inverse_scalar(k, *a), s, c, x[:, 2], x[:, 3], *acc.T)
        assert_same(got, ref)
        at = each(lambda *a: model.inverse_at_scalar(k, *a), x[:, 0], x[:, 2], x[:, 3], *acc.T)
        np.testing.assert_allclose(at, ref, rtol=1e-12, atol=1e-12, equal_nan=True)
        eq = each(lambda th: model.equilibrium_scalar(k, th), x[:, 0])
        np.testing.assert_allclose(
            eq, model.equilibrium_voltages(params, x[:, 0]), rtol=1e-12, atol=1e-12
        )
    # one state and one pitch take the kernels' float path: the same numbers as arrays
    for i in range(0, 200, 7):
        assert_same(
            model.inverse_dynamics_at(params, x[i, :2], x[i, 2:], acc[i]),
            model.inverse_dynamics_at(params, x[i : i + 1, :2], x[i : i + 1, 2:], acc[i : i + 1])[
                0
            ],
        )


def test_saturation_kernel_is_saturate(params):
    """Inside, on, beyond the bounds ±V_p, ±V_y, and NaN/inf, on floats and on arrays."""
    vp, vy = float(params.v_max_p), float(params.v_max_y)
    u = np.stack([floats(), floats()], -1)
    u[:5] = [[vp, vy], [-vp, -vy], [vp + 1e-12, -vy - 1e-12], [0.0, -0.0], [math.inf, -math.inf]]
    u[5] = [math.nan, math.nan]
    got = np.stack([each(lambda v: model.saturate_scalar(v, vp), u[:, 0])], -1)
    got = np.concatenate([got, each(lambda v: model.saturate_scalar(v, vy), u[:, 1])[:, None]], 1)
    assert_same(got, model.saturate(params, u))
    for row in u[:50]:  # one command: saturate's float path is the kernel
        assert_same(model.saturate(params, row), model.saturate(params, row[None])[0])


def test_quantize_kernel_is_quantize():
    counts = np.array([4096.0, 8192.0])
    res = 2.0 * np.pi / counts
    ticks = np.arange(-3000, 3000)[:, None] * 0.5  # on the ticks and half-way between them
    for angles in (np.stack([floats(), floats()], -1), ticks * res, np.full((3, 2), math.nan)):
        got = np.stack(
            [each(lambda a, r=r: model.quantize_scalar(a, r), angles[:, i]) for i, r in
             enumerate(res)],
            -1,
        )  # fmt: skip
        assert_same(got, model.quantize(angles, counts))


def test_every_kernel_is_listed_and_pure():
    """SCALAR_KERNELS names every public ``*_scalar`` (what the compiled loop registers), and
    the kernels' modules import neither numba nor rclpy."""
    names = {f.__name__ for f in model.SCALAR_KERNELS}
    assert names == {n for n in model.__all__ if n.endswith('_scalar')}
    assert set(scalar.SCALAR_KERNELS) == {getattr(scalar, n) for n in scalar.__all__[:-1]}
    code = (
        'import sys, heli_model.model, heli_model.scalar; '
        "assert 'numba' not in sys.modules and 'rclpy' not in sys.modules"
    )
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
