"""Reference profiles (consistent derivatives) and the rate estimators."""

from __future__ import annotations

import numpy as np
import pytest

from heli_smc_controller.core import build_reference, controller_defaults
from heli_smc_controller.differentiator import (
    FilteredDifference,
    LevantDifferentiator,
    make_differentiator,
)
from heli_smc_controller.reference import ExternalReference, Reference, filtered_step


def ref(**over) -> Reference:
    values = {k: v for k, v in controller_defaults().items() if k.startswith('reference.')}
    values.update({'reference.' + k: v for k, v in over.items()})
    return build_reference(values)


def test_default_is_the_papers_step_prefiltered():
    r = ref()
    assert r.profile == 'step'
    np.testing.assert_allclose(r.final_value(), [1.0, 2.0])
    np.testing.assert_allclose(r(-1.0)[0], [0.0, 0.0])
    np.testing.assert_allclose(r(30.0)[0], [1.0, 2.0], atol=1e-12)


def test_plain_step_when_prefilter_is_zero():
    r = ref(prefilter_omega=[0.0, 0.0])
    for t in (0.0, 0.001, 3.0):
        pos, vel, acc = r(t)
        np.testing.assert_array_equal(pos, [1.0, 2.0])
        np.testing.assert_array_equal(vel, [0.0, 0.0])
        np.testing.assert_array_equal(acc, [0.0, 0.0])
    np.testing.assert_array_equal(r(-1e-9)[0], [0.0, 0.0])


@pytest.mark.parametrize(
    'over',
    [
        dict(profile='step'),
        dict(profile='square', offset=[1.0, 2.0], amplitude=[0.3, 0.5], period=4.0),
        dict(profile='sine', offset=[1.0, 2.0], amplitude=[0.3, 0.5], period=4.0),
        dict(profile='ramp', offset=[0.2, 0.0], slope=[0.1, -0.2]),
        dict(
            profile='square',
            offset=[1.0, 2.0],
            amplitude=[0.3, 0.5],
            period=4.0,
            prefilter_omega=[3.0, 0.0],
        ),
    ],
    ids=['step', 'square', 'sine', 'ramp', 'square-mixed'],
)
def test_derivatives_are_consistent(over):
    r = ref(**over)
    t = np.linspace(0.01, 11.0, 4000)
    pos, vel, acc = r.sample(t)
    h = 1e-6
    for k in range(0, len(t), 37):
        p1, v1, _ = r(t[k] + h)
        p0, v0, _ = r(t[k] - h)
        if np.any(np.abs(p1 - p0) > 1e-3):  # a plain (unfiltered) jump lies in between
            continue
        np.testing.assert_allclose((p1 - p0) / (2 * h), vel[k], atol=2e-5, err_msg=f't={t[k]}')
        np.testing.assert_allclose((v1 - v0) / (2 * h), acc[k], atol=2e-4, err_msg=f't={t[k]}')


def test_prefilter_closed_form_and_square_levels():
    h, hd, hdd = filtered_step(np.array([0.0, 1.0]), 2.0)
    np.testing.assert_allclose(h, [0.0, 1 - 3 * np.exp(-2)])
    np.testing.assert_allclose(hd, [0.0, 4 * np.exp(-2)])
    np.testing.assert_allclose(hdd, [4.0, -4 * np.exp(-2)])
    sq = ref(
        profile='square',
        offset=[1.0, 2.0],
        amplitude=[0.3, 0.5],
        period=4.0,
        prefilter_omega=[0.0, 0.0],
    )
    np.testing.assert_allclose(sq(1.0)[0], [1.3, 2.5])
    np.testing.assert_allclose(sq(3.0)[0], [0.7, 1.5])
    np.testing.assert_allclose(sq(401.0)[0], [1.3, 2.5])
    # filtered square far from its start: only recent edges matter, value settles at the level
    sqf = ref(profile='square', offset=[1.0, 2.0], amplitude=[0.3, 0.5], period=40.0)
    np.testing.assert_allclose(sqf(1019.9)[0], [1.3, 2.5], atol=1e-9)


def test_reference_is_a_function_of_time_only():
    r = ref(profile='square', offset=[1.0, 2.0], amplitude=[0.3, 0.5], period=4.0)
    a = [r(t) for t in (5.0, 1.0, 5.0)]
    for x, y in zip(a[0], a[2]):
        np.testing.assert_array_equal(x, y)


def test_invalid_reference_is_refused():
    with pytest.raises(ValueError, match='profile'):
        ref(profile='zigzag')
    with pytest.raises(ValueError, match='period'):
        ref(period=0.0)
    with pytest.raises(ValueError, match='2 finite'):
        ref(amplitude=[1.0, float('nan')])


def test_external_reference():
    ext = ref(profile='topic')
    assert isinstance(ext, ExternalReference)
    np.testing.assert_array_equal(ext(3.0)[0], [0.0, 0.0])
    ext.set([0.5, 1.0], [0.1, 0.2])
    np.testing.assert_array_equal(ext(0.0)[1], [0.1, 0.2])
    with pytest.raises(ValueError):
        ext.set([np.inf, 1.0])


@pytest.mark.parametrize(
    'd',
    [
        LevantDifferentiator([30.0, 30.0], order=2),
        LevantDifferentiator([30.0, 30.0], order=1),
        FilteredDifference([40.0, 40.0]),
    ],
    ids=['levant2', 'levant1', 'filtered'],
)
def test_differentiators_track_a_quantised_sine(d):
    dt = 0.005
    t = np.arange(0, 6, dt)
    res = 2 * np.pi / np.array([4096, 8192])
    y = np.stack([np.sin(2 * t), 2 * np.sin(1.5 * t)], -1)
    yq = np.round(y / res) * res
    true = np.stack([2 * np.cos(2 * t), 3 * np.cos(1.5 * t)], -1)
    est = np.array([d.update(dt, yk) for yk in yq])
    late = t > 2
    err = np.sqrt(np.mean((est[late] - true[late]) ** 2, axis=0))
    assert np.all(err < 0.15), err
    np.testing.assert_array_equal(est[0], [0.0, 0.0])  # initialised at the first sample
    d.reset()
    np.testing.assert_array_equal(d.update(dt, yq[100]), [0.0, 0.0])


def test_make_differentiator_refuses_nonsense():
    with pytest.raises(ValueError, match='unknown'):
        make_differentiator('magic')
    with pytest.raises(ValueError, match='order'):
        make_differentiator('levant', lipschitz=[1, 1], order=3)
    with pytest.raises(ValueError, match='cutoff'):
        make_differentiator('filtered_difference', cutoff=[0.0, 1.0])
