"""Intervals and paired comparisons of heli_robustness.stats against published values."""

import numpy as np
import pytest

from heli_robustness.stats import (
    FAILS,
    MEETS,
    UNDECIDED,
    compare_verdict,
    fmt_share,
    paired_bootstrap,
    poisson_interval,
    share_verdict,
    wilson,
)


@pytest.mark.parametrize(
    'k, n, lo, hi',
    [
        # R. G. Newcombe, Statistics in Medicine 17 (1998) 857-872, Table I, method 3 (Wilson)
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_wilson_interval_matches_newcombe(k, n, lo, hi):
    got = wilson(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)


def test_wilson_at_the_ends_and_the_99_percent_threshold():
    assert wilson(400, 400)[1] == 1.0 and wilson(0, 400)[0] == 0.0
    # 400 of 400: the whole interval at or above 99 %; 399 of 400 cannot tell; 390 fails
    assert wilson(400, 400)[0] == pytest.approx(400 / (400 + 1.959963984540054**2))
    assert share_verdict(400, 400, 0.99) == MEETS
    assert share_verdict(399, 400, 0.99) == UNDECIDED
    assert share_verdict(390, 400, 0.99) == FAILS
    assert share_verdict(200, 200, 0.99) == UNDECIDED  # 200 plants cannot show 99 %
    assert fmt_share(399, 400) == '99.8 % [98.6, 100.0]'
    with pytest.raises(ValueError, match='0 <= k <= n'):
        wilson(5, 4)


@pytest.mark.parametrize(
    'k, lo, hi',
    # exact (Garwood) 95 % limits of a Poisson count, e.g. Ulm, Am. J. Epidemiol. 131 (1990)
    [(0, 0.0, 3.689), (1, 0.0253, 5.572), (5, 1.6235, 11.668), (10, 4.7954, 18.390)],
)
def test_poisson_interval_matches_the_exact_limits(k, lo, hi):
    assert poisson_interval(k) == pytest.approx((lo, hi), abs=2e-3)
    # a rate: 0 alarms in 10 min of runs is at most 22.1 per hour
    assert poisson_interval(k, 1 / 6)[1] == pytest.approx(6 * hi, abs=2e-2)


def test_paired_bootstrap_pairs_the_plants():
    """Plant-to-plant spread far larger than the difference of the laws: paired, a shift of
    0.01 is clear; the same numbers unpaired (shuffled) are not."""
    rng = np.random.default_rng(3)
    plant = rng.lognormal(0.0, 1.0, 400)  # the plant's own difficulty, shared by both laws
    a = plant + 0.01 + rng.normal(0, 0.001, 400)
    cmp = paired_bootstrap(a, plant, resamples=1000, seed=1)
    assert compare_verdict(cmp) == 'higher'
    assert 0.009 < cmp['low'] <= cmp['median'] <= cmp['high'] < 0.011
    shuffled = paired_bootstrap(a, rng.permutation(plant), resamples=1000, seed=1)
    assert compare_verdict(shuffled) == UNDECIDED
    # deterministic for a seed; a diverged run (inf, NaN) is the worse side of its pair
    assert paired_bootstrap(a, plant, resamples=1000, seed=1) == cmp
    b = plant.copy()
    b[:300] = np.nan
    assert compare_verdict(paired_bootstrap(a, b, resamples=500, seed=2)) == 'lower'
