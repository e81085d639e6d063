"""heli_common.system.periodic.PeriodicThread: deadlines on a fixed grid (no drift), clean
cancel."""

from __future__ import annotations

import threading
import time

import pytest

from heli_common.system.periodic import PeriodicThread


def test_deadlines_stay_on_the_grid_and_cancel_stops_the_thread():
    seen: list[int] = []
    enough = threading.Event()

    def tick() -> None:
        seen.append(thread.deadline_ns)
        time.sleep(0.0007)  # work that would make a relative timer drift
        if len(seen) >= 40:
            enough.set()

    thread = PeriodicThread(0.002, tick)
    thread.start()
    assert enough.wait(30.0), f'only {len(seen)} ticks in 30 s'
    thread.cancel()
    assert not thread.is_alive()
    n = len(seen)
    time.sleep(0.02)
    assert len(seen) == n  # nothing after cancel
    steps = [b - a for a, b in zip(seen, seen[1:])]
    # every deadline is a grid point: t0 + k * period, k increasing (a late wake-up skips points)
    assert all(s > 0 and s % thread.period_ns == 0 for s in steps), steps


def test_cancel_from_the_callback_does_not_deadlock():
    done = threading.Event()

    def tick() -> None:
        thread.cancel()
        done.set()

    thread = PeriodicThread(0.001, tick)
    thread.start()
    assert done.wait(10.0)
    thread.join(5.0)
    assert not thread.is_alive()


def test_period_must_be_positive():
    with pytest.raises(ValueError, match='period must be > 0'):
        PeriodicThread(0.0, lambda: None)
