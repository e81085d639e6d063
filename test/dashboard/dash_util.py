"""Constants and helpers of the dashboard tests, in a module of their own: tests import from
here, never ``from conftest import``, which names whichever conftest was imported last."""

from __future__ import annotations

import time

SETPOINT = (1.0, 2.0)
BAND = (0.02, 0.04)  # rad: 2 % of [1, 2]


def wait_for(predicate, timeout: float, period: float = 0.05) -> bool:
    """Poll ``predicate`` until true or ``timeout`` s; its last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(period)
    return bool(predicate())
