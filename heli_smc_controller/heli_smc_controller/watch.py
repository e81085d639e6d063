"""The controller's watch over its measurements (pure: no rclpy; times in ns, passed in).

Two things the node decides from the stamps and its clock alone:

* **skipped measurements** (SPEC 2, freshest sample wins): a stamp more than one period after
  the one answered last means the stamps between were never answered, overtaken by a newer one
  or lost on the way; they are counted;
* **the safe action**: when no valid measurement came for ``gap_s`` (``stale.periods`` x
  ``control.period``) the node sends 0 V on both motors ("motors off") at every check and resets
  the controller once; the command is stamped on the sim's time base, the last stamp plus the
  silence since by the node's clock (in realtime the node clock is the wall clock, and a stamp of
  ~1.7e9 s would end every fault window in the injector, which evaluates windows at relayed
  stamps). The next valid measurement ends it.

And, in realtime, the age of an answered measurement (:func:`measurement_age`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['MeasurementWatch', 'MotorsOff', 'measurement_age']


@dataclass(frozen=True)
class MotorsOff:
    """0 V on both motors now: ``silent_s`` without a measurement, stamped ``stamp_ns``."""

    silent_s: float
    stamp_ns: int
    #: the first of this silence: the controller's states are reset once
    first: bool


class MeasurementWatch:
    """Skipped stamps and the motors-off rule; ``period_s`` and ``gap_s`` may change live."""

    def __init__(self, period_s: float, gap_s: float) -> None:
        self.period_s = float(period_s)
        self.gap_s = float(gap_s)
        self.last_valid_ns: int | None = None  # node-clock time of the last valid measurement
        self.last_stamp_ns = 0  # its stamp (the sim's plant time)
        self.stale = False
        self.skipped = 0

    def answered(self, stamp_ns: int, now_ns: int) -> bool:
        """A valid measurement stamped ``stamp_ns`` was answered at ``now_ns``; True when it
        ends a silence that had turned the motors off."""
        self.last_valid_ns = now_ns
        if self.last_stamp_ns and stamp_ns > self.last_stamp_ns:
            periods = (stamp_ns - self.last_stamp_ns) / (self.period_s * 1e9)
            self.skipped += max(0, round(periods) - 1)
        self.last_stamp_ns = stamp_ns
        resumed, self.stale = self.stale, False
        return resumed

    def check(self, now_ns: int) -> MotorsOff | None:
        """What the periodic check at ``now_ns`` must send: motors off, or nothing."""
        if self.last_valid_ns is None:
            return None  # nothing commanded yet: nothing to make safe
        silent_ns = now_ns - self.last_valid_ns
        if silent_ns * 1e-9 < self.gap_s:
            return None
        first, self.stale = not self.stale, True
        return MotorsOff(silent_ns * 1e-9, self.last_stamp_ns + silent_ns, first)


def measurement_age(now_ns: int, stamp_ns: int, time_ref: tuple[int, int] | None) -> float:
    """Seconds from when the sample stamped ``stamp_ns`` was due at the sim to ``now_ns`` (wall
    time), by ``time_ref`` = (wall ns, plant ns) of one due sample (the sim's
    /heli_sim_node/time_reference); NaN before the first reference."""
    if time_ref is None:
        return math.nan
    wall, plant = time_ref
    return (now_ns - wall - (stamp_ns - plant)) * 1e-9
