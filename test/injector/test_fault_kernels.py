"""The fault models' scalar kernels (``heli_fault_injector.faults.*_scalar``) against the
FaultSet's NumPy effects, one to one: every batchable model on a batch of random readings and
commands (per-run magnitudes), the time window at its edges, the held values of frozen/stuck, the
damping's clip at 0, NaN. Pure (no rclpy, no numba).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from heli_fault_injector import faults
from heli_fault_injector.faults import FaultSet, FaultSpec

RNG = np.random.default_rng(2404)
N = 500
V_MAX = [24.0, 15.0]


def values(scale: float) -> np.ndarray:
    x = RNG.normal(size=(N, 2)) * scale
    x[:3] = [[0.0, -0.0], [math.nan, 1.0], [math.inf, -math.inf]]
    return x


def fault(target, model, mag, start=1.0, duration=0.0):
    fs = FaultSet(V_MAX)
    f = fs.add(FaultSpec.create(target, model, [0.0, 0.0], start, duration))
    f._mag = np.asarray(mag, dtype=float)  # per-run magnitudes, as a batch's fault set holds
    return fs, f


def each(kernel, *columns) -> np.ndarray:
    cols = np.broadcast_arrays(*(np.asarray(c, dtype=float) for c in columns))
    return np.array([kernel(*(float(c[i]) for c in cols)) for i in np.ndindex(cols[0].shape)])


@pytest.mark.parametrize(
    ('model', 'kernel', 'scale'),
    [
        ('additive', faults.sensor_additive_scalar, 1.0),
        ('multiplicative', faults.sensor_multiplicative_scalar, 1.0),
        ('drift', faults.sensor_drift_scalar, 0.1),
    ],
)
def test_sensor_kernels(model, kernel, scale):
    mag = np.abs(values(scale))
    mag[:3] = [[0.0, 1.0], [0.5, 0.0], [1.0, 0.25]]
    fs, f = fault('sensor', model, mag)
    y = values(2.0)
    t = 3.5
    ref = fs.measure(t, y)
    args = (y, mag, t, f.spec.start) if model == 'drift' else (y, mag)
    np.testing.assert_array_equal(each(kernel, *args).reshape(N, 2), ref)


@pytest.mark.parametrize(
    ('model', 'kernel'),
    [
        ('additive', faults.actuator_additive_scalar),
        ('multiplicative', faults.actuator_multiplicative_scalar),
    ],
)
def test_actuator_kernels(model, kernel):
    mag = RNG.uniform(0.0, 1.0, (N, 2))
    mag[:2] = [[0.0, 1.0], [1.0, 0.0]]
    fs, _ = fault('actuator', model, mag)
    u = values(20.0)
    ref = fs.actuate(2.0, u)
    args = (u, mag, np.broadcast_to(V_MAX, (N, 2))) if model == 'additive' else (u, mag)
    np.testing.assert_array_equal(each(kernel, *args).reshape(N, 2), ref)


@pytest.mark.parametrize(('target', 'model'), [('sensor', 'frozen'), ('actuator', 'stuck')])
def test_hold_kernel(target, model):
    """The first active message is held where the mask is 1; later ones pass elsewhere."""
    mask = RNG.integers(0, 2, (N, 2)).astype(float)
    fs, f = fault(target, model, mask)
    apply = fs.measure if target == 'sensor' else fs.actuate
    first, later = values(1.0), values(1.0)
    apply(1.0, first)
    ref = apply(1.5, later)
    got = each(faults.hold_scalar, later, f._held, mask).reshape(N, 2)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(f._held, first)


def test_damping_kernels():
    """Component faults in composition order, then the clip at 0 (NaN kept, -0 to 0)."""
    b_nom = np.abs(values(0.05))
    b_nom[:3] = [[0.0, -0.0], [math.nan, 0.02], [0.01, 0.03]]
    phi = RNG.normal(size=(N, 2)) * 0.05
    loss = RNG.uniform(0.0, 1.0, (N, 2))
    fs = FaultSet(V_MAX)
    fa = fs.add(FaultSpec.create('component', 'additive', [0.0, 0.0], 1.0), require_nominal=False)
    fm = fs.add(FaultSpec.create('component', 'multiplicative', [0.0, 0.0], 2.0))
    fa._mag, fm._mag = phi, loss
    ref = fs.damping(3.0, b_nom)
    added = each(faults.component_additive_scalar, b_nom, phi)
    lost = each(faults.component_multiplicative_scalar, added, loss.ravel())
    got = each(faults.damping_scalar, lost).reshape(N, 2)
    np.testing.assert_array_equal(got, ref)
    assert not np.signbit(got[np.isfinite(got) & (got == 0)]).any()  # np.maximum's +0
    assert np.any(added.reshape(N, 2) < 0) and np.all(got[np.isfinite(got)] >= 0)


@pytest.mark.parametrize('duration', [0.0, 2.0])
def test_active_window_kernel(duration):
    spec = FaultSpec.create('sensor', 'additive', [0.1, 0.1], 1.0, duration)
    times = [0.0, np.nextafter(1.0, 0.0), 1.0, 2.0, np.nextafter(3.0, 0.0), 3.0, 1e9, math.nan]
    for t in times:
        assert faults.active_scalar(t, spec.start, spec.end) == spec.active_at(t), t
    assert spec.active_at(3.0) == (duration == 0.0)


def test_every_kernel_is_listed():
    names = {f.__name__ for f in faults.SCALAR_KERNELS}
    assert names == {n for n in faults.__all__ if n.endswith('_scalar')}
