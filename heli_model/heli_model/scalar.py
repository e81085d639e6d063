"""NumPy's element-wise functions on one float, for the scalar kernels (pure Python, no rclpy).

The scalar kernels of :mod:`heli_model.model`, :mod:`heli_smc_controller.laws`,
:mod:`heli_smc_controller.differentiator` and :mod:`heli_fault_injector.faults` mirror NumPy code
operation for operation; these are the NumPy functions they need, with NumPy's results on every
float (NaN, ±0, ±inf), written with :mod:`math` only so that ``numba.njit`` compiles them as they
are (:mod:`heli_robustness.compiled`). ``test/model/test_scalar_kernels.py`` checks each one
against its ufunc, bit for bit.
"""

from __future__ import annotations

import math

__all__ = ['sign', 'maximum', 'minimum', 'clip', 'rint', 'SCALAR_KERNELS']

#: 2^52: from there on every float is an integer (the spacing of floats is 1 or more).
_TWO_52 = 4503599627370496.0


def sign(x: float) -> float:
    """``np.sign(x)``: 1.0, −1.0, 0.0 at ±0, NaN for NaN."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x * 0.0 if x != x else 0.0


def maximum(a: float, b: float) -> float:
    """``np.maximum(a, b)``: the larger, NaN if either is NaN, ``b`` when they compare equal
    (``maximum(-0.0, 0.0)`` is ``0.0`` and ``maximum(0.0, -0.0)`` is ``-0.0``, as NumPy's)."""
    return a if (a > b or a != a) else b


def minimum(a: float, b: float) -> float:
    """``np.minimum(a, b)``: the smaller, NaN if either is NaN, ``b`` when they compare equal."""
    return a if (a < b or a != a) else b


def clip(x: float, lo: float, hi: float) -> float:
    """``np.minimum(np.maximum(x, lo), hi)``, the form the NumPy code writes for ``np.clip``:
    :func:`minimum` of :func:`maximum`, written out (no call per bound on the controller's
    one-state path)."""
    m = x if (x > lo or x != x) else lo  # maximum(x, lo)
    return m if (m < hi or m != m) else hi  # minimum(m, hi)


def rint(x: float) -> float:
    """``np.rint(x)``: the nearest integer, ties to even, as a float (±0, ±inf and NaN kept).

    Below 2^52, adding 2^52 leaves no fraction bits, so the addition itself rounds to the
    nearest integer in the hardware's round-half-to-even mode; subtracting 2^52 is exact.
    """
    a = abs(x)
    if not a < _TWO_52:  # an integer already, or inf, or NaN
        return x
    return math.copysign((a + _TWO_52) - _TWO_52, x)


#: The kernels of this module (what :mod:`heli_robustness.compiled` compiles).
SCALAR_KERNELS = (sign, maximum, minimum, clip, rint)
