"""Pairing the loop's streams by stamp (pure: no rclpy; stamps in ns, wall times in s, passed in).

The sim stamps the encoder sample and the IMU sample of one step with the same plant time and
publishes the IMU first (SPEC 2); they travel on different topics and may arrive in either order,
late, or not at all. Both consumers pair them here, in stamp order:

* the controller in fault-tolerant mode (``fdi.mode`` monitor/active) must answer every
  measurement, so a measurement that has no IMU sample goes **without** it once a later stamp
  arrived on either stream, once it waited ``wait_s`` wall seconds, or at once while no IMU
  sample was ever seen (nothing publishes ``/heli/imu``);
* the standalone FDI node only ever processes complete pairs (``wait_s=None``): an unpaired
  measurement is dropped once a later pair went, and a pair also waits for the command that
  answered the previous one (:class:`CommandedPairs`).

A stamp more than ``jump_back_ns`` before the last one processed means a restarted sim: the pair
carries ``reset`` and the consumer starts over. Repeated stamps are processed again in the
controller's mode (the sim re-publishes sample 0 in lockstep until it is answered) and dropped in
the FDI node's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ['CommandedPairs', 'Pair', 'StampPairer']

#: a stamp this far before the last processed one is a restarted sim, not reordering
JUMP_BACK_NS = 1_000_000_000


@dataclass(frozen=True)
class Pair:
    """One measurement and the partner sample of its stamp (``None``: it went without)."""

    stamp: int
    key: Any
    partner: Any | None
    #: stamps jumped back by more than ``jump_back_ns``: the consumer resets before this one
    reset: bool = False


class StampPairer:
    """Measurements (``key``) paired with partner samples (``partner``, the IMU) by stamp.

    ``wait_s``: how long a measurement waits for its partner before it goes without (the
    controller); ``None``: it never goes without (the FDI node). ``max_pending``: samples kept
    per stream while waiting; the oldest are dropped beyond it.
    """

    def __init__(
        self, *, wait_s: float | None, max_pending: int = 200, jump_back_ns: int = JUMP_BACK_NS
    ) -> None:
        if wait_s is not None and wait_s < 0.0:
            raise ValueError(f'wait_s must be >= 0 or None, got {wait_s}')
        if max_pending < 1:
            raise ValueError(f'max_pending must be >= 1, got {max_pending}')
        self.wait_s = wait_s
        self.max_pending = int(max_pending)
        self.jump_back_ns = int(jump_back_ns)
        self._keys: dict[int, tuple[Any, float]] = {}  # stamp -> (value, wall time of arrival)
        self._partners: dict[int, Any] = {}
        self.partner_seen = False  # a partner ever arrived: before that, measurements do not wait
        self.last: int | None = None  # the stamp processed last
        self.dropped = 0  # samples dropped unpaired (stale, overflow)

    # -- inputs -------------------------------------------------------------------------------
    def add_key(self, stamp: int, value: Any, now: float = 0.0) -> None:
        """A measurement; ``now``: its wall time of arrival, s (used only with ``wait_s``)."""
        self._keys[stamp] = (value, now)
        self._cap(self._keys)

    def add_partner(self, stamp: int, value: Any) -> None:
        self._partners[stamp] = value
        self.partner_seen = True
        self._cap(self._partners)

    def _cap(self, buf: dict) -> None:
        while len(buf) > self.max_pending:
            del buf[min(buf)]
            self.dropped += 1

    # -- output -------------------------------------------------------------------------------
    @property
    def pending(self) -> int:
        """Measurements waiting."""
        return len(self._keys)

    def complete(self) -> list[int]:
        """The stamps whose measurement and partner are both in, oldest first."""
        return sorted(s for s in self._keys if s in self._partners)

    def peek(self, now: float) -> Pair | None:
        """The next pair to process (not removed: :meth:`take` it), or ``None`` to wait."""
        while True:
            if self.wait_s is None:
                ready = self.complete()
                if not ready:
                    return None
                stamp = ready[0]
            else:
                if not self._keys:
                    return None
                stamp = min(self._keys)
            reset = self.last is not None and self.last - stamp > self.jump_back_ns
            if self.wait_s is None and not reset and self.last is not None and stamp <= self.last:
                self._keys.pop(stamp)  # a repeat or a reordered sample: processed already
                self._partners.pop(stamp, None)
                self.dropped += 1
                continue
            value, arrived = self._keys[stamp]
            partner = self._partners.get(stamp)
            if partner is None and self._waits(stamp, arrived, now):
                return None
            return Pair(stamp, value, partner, reset)

    def _waits(self, stamp: int, arrived: float, now: float) -> bool:
        later = len(self._keys) > 1 or any(s > stamp for s in self._partners)
        return self.partner_seen and not later and now - arrived < self.wait_s

    def take(self, pair: Pair) -> None:
        """Remove ``pair``'s samples and whatever can no longer be paired."""
        self._keys.pop(pair.stamp, None)
        self._partners.pop(pair.stamp, None)
        self.last = pair.stamp
        if self.wait_s is None:
            # measurements without a partner older than this pair: their partner never came
            self._drop_before(self._keys, pair.stamp)
            self._drop_before(self._partners, pair.stamp)
        else:
            # a partner older than every waiting measurement pairs with none of them
            oldest = min(self._keys) if self._keys else pair.stamp + 1
            self._drop_before(self._partners, oldest)

    def _drop_before(self, buf: dict, stamp: int) -> None:
        for s in [s for s in buf if s < stamp]:
            del buf[s]
            self.dropped += 1

    def pop(self, now: float) -> list[Pair]:
        """Every pair ready now, in stamp order (the controller's use)."""
        out = []
        while (pair := self.peek(now)) is not None:
            self.take(pair)
            out.append(pair)
        return out


class CommandedPairs:
    """The FDI node's input: complete pairs in stamp order, each with the command used over
    ``[t_{k-1}, t_k)``: the one stamped ``t_{k-1}`` (the lockstep answer), from
    ``/heli/voltage_cmd`` or else the controller state's copy. A pair waits for that command
    while it is the only complete one and fewer than ``max_pending`` measurements wait; then the
    previous command is held (counted in ``held``)."""

    def __init__(self, max_pending: int = 50) -> None:
        self.pairs = StampPairer(wait_s=None, max_pending=max_pending)
        self.max_pending = int(max_pending)
        self._cmd: dict[int, Any] = {}
        self._fallback: dict[int, Any] = {}
        self.last: int | None = None  # the stamp processed last
        self.last_u: Any | None = None
        self.held = 0

    def add_command(self, stamp: int, u: Any, *, fallback: bool = False) -> None:
        buf = self._fallback if fallback else self._cmd
        buf[stamp] = u
        while len(buf) > self.max_pending:
            del buf[min(buf)]

    def next(self) -> tuple[Pair, Any | None, bool] | None:
        """``(pair, u, held)`` to process now (taken from the buffers), or ``None`` to wait.
        ``u`` is ``None`` for the first pair (and the first after a reset)."""
        pair = self.pairs.peek(0.0)  # complete pairs only: the wall time is not used
        if pair is None:
            return None
        if pair.reset:
            self.last = None
            self.last_u = None
        u, held = None, False
        if self.last is not None:
            u = self._cmd.get(self.last, self._fallback.get(self.last))
            if u is None:
                if len(self.pairs.complete()) < 2 and self.pairs.pending < self.max_pending:
                    return None
                u, held = self.last_u, True
                self.held += 1
        self.pairs.take(pair)
        return pair, u, held

    def done(self, stamp: int, u: Any | None) -> None:
        """The pair stamped ``stamp`` was processed with ``u``: answers before it are spent."""
        self.last = stamp
        if u is not None:
            self.last_u = u
        for buf in (self._cmd, self._fallback):
            for s in [s for s in buf if s < stamp]:
                del buf[s]
