"""The differentiators' scalar kernels (``heli_smc_controller.differentiator.*_scalar``) against
their NumPy updates, one to one: random states and samples of a batch, with the sample equal to
z₀ (sgn 0), NaN samples and several substeps. Pure (no rclpy, no numba).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from heli_smc_controller import differentiator as diff
from heli_smc_controller.differentiator import FilteredDifference, LevantDifferentiator

RNG = np.random.default_rng(424)
N = 1000


def states(order: int) -> tuple[np.ndarray, np.ndarray]:
    """A differentiator state z (N, 2, order + 1) and samples y (N, 2), with the edge cases."""
    z = RNG.normal(size=(N, 2, order + 1)) * [1.0, 3.0, 30.0][: order + 1]
    y = z[..., 0] + RNG.normal(size=(N, 2)) * 10.0 ** RNG.integers(-6, 0, (N, 2))
    y[:3] = z[:3, :, 0]  # z₀ = f: sgn(0)
    y[3] = [math.nan, 0.0]
    z[4, 0] = 0.0
    y[4, 0] = -0.0
    return z, y


def levant_kernel(order, z, y, g, h, substeps):
    """The kernel's steps on one axis, from the state ``z`` (order + 1 floats)."""
    z = [float(v) for v in z]
    for _ in range(substeps):
        if order == 1:
            z = list(diff.levant1_scalar(z[0], z[1], float(y), g[0], g[1], h))
        else:
            z = list(diff.levant2_scalar(z[0], z[1], z[2], float(y), g[0], g[1], g[2], h))
    return z


@pytest.mark.parametrize('substeps', [1, 3])
@pytest.mark.parametrize('order', [1, 2])
def test_levant_kernels_are_the_update(order, substeps):
    d = LevantDifferentiator([60.0, 35.0], order=order, substeps=substeps)
    z, y = states(order)
    d.z = np.asfortranarray(z)
    rate = d.update(0.005, y)
    h = 0.005 / substeps
    got = np.array(
        [
            [levant_kernel(order, z[i, ax], y[i, ax], [g[ax] for g in d._g], h, substeps)
             for ax in range(2)]
            for i in range(N)
        ]
    )  # fmt: skip
    if order == 1:
        np.testing.assert_array_equal(got, d.z)
    else:  # |d|^(2/3): libm's pow on floats, NumPy's SIMD power on arrays (last bit)
        np.testing.assert_allclose(got, d.z, rtol=1e-14, atol=1e-300)
        assert np.array_equal(np.isnan(got), np.isnan(d.z))
    np.testing.assert_array_equal(rate, d.z[..., 1])  # the estimate is z₁
    assert np.isnan(got[3, 0]).all() and not np.isnan(got[3, 1]).any()


def test_filtered_difference_kernel_is_the_update():
    """The NumPy update evaluates the kernel on arrays; on floats it gives the same numbers."""
    d = FilteredDifference([30.0, 20.0])
    y0 = RNG.normal(size=(N, 2))
    d.update(0.0, y0)  # initialise
    d.rate = RNG.normal(size=(N, 2)) * 5.0
    rate0 = np.array(d.rate)
    y1 = y0 + RNG.normal(size=(N, 2)) * 1e-3
    y1[:2] = y0[:2]  # no change
    y1[2] = [math.nan, 0.0]
    out = d.update(0.005, y1)
    alpha = np.exp(-d.cutoff * 0.005)
    got = np.array(
        [
            [diff.filtered_difference_scalar(
                float(rate0[i, ax]), float(y0[i, ax]), float(y1[i, ax]), float(alpha[ax]),
                float(1.0 - alpha[ax]), 0.005)
             for ax in range(2)]
            for i in range(N)
        ]
    )  # fmt: skip
    np.testing.assert_array_equal(got, out)


def test_every_kernel_is_listed():
    names = {f.__name__ for f in diff.SCALAR_KERNELS}
    assert names == {n for n in diff.__all__ if n.endswith('_scalar')}
