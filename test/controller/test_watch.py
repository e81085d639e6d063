"""The controller's watch over its measurements (heli_smc_controller.watch): skipped stamps and
motors off after a silence. Pure: no DDS."""

from __future__ import annotations

from heli_smc_controller.watch import MeasurementWatch

MS = 1_000_000
T = 5 * MS  # one period


def test_stamps_more_than_a_period_apart_count_the_ones_between_as_skipped():
    w = MeasurementWatch(0.005, 0.5)
    w.answered(0, 0)  # the first: nothing before it to have skipped
    w.answered(T, 1)
    assert w.skipped == 0
    w.answered(4 * T, 2)  # 2T and 3T were never answered
    assert w.skipped == 2
    w.answered(4 * T, 3)  # a repeat, and a stamp from the past, skip nothing
    w.answered(2 * T, 4)
    assert w.skipped == 2
    w.period_s = 0.010  # a live change of control.period
    w.answered(2 * T + 3 * 2 * T, 5)
    assert w.skipped == 4


def test_nothing_to_make_safe_before_the_first_measurement():
    w = MeasurementWatch(0.005, 0.5)
    assert w.check(10_000 * MS) is None


def test_motors_off_after_the_gap_stamped_on_the_sim_time_base_until_a_measurement():
    w = MeasurementWatch(0.005, 0.5)
    w.answered(7 * T, 1_000 * MS)  # plant time 35 ms, node clock 1 s
    assert w.check(1_499 * MS) is None  # 0.499 s: not yet
    off = w.check(1_500 * MS)
    assert off is not None and off.first and w.stale is not False
    assert abs(off.silent_s - 0.5) < 1e-12
    assert off.stamp_ns == 7 * T + 500 * MS  # last stamp + the silence, not the node clock
    again = w.check(1_550 * MS)
    assert again is not None and not again.first  # the controller is reset once per silence
    assert again.stamp_ns == 7 * T + 550 * MS
    assert w.answered(8 * T, 1_600 * MS) is True  # it ends the silence: "resumed" once
    assert w.answered(9 * T, 1_605 * MS) is False
    assert w.check(1_610 * MS) is None
    w.gap_s = 0.001  # a live change of stale.periods
    off = w.check(1_610 * MS)
    assert off is not None and off.first
