"""A periodic callback on absolute monotonic deadlines, in a thread of its own. No rclpy.

rclpy's timers (both executors) start each period from the moment the last callback ran, so
their phase drifts against the wall clock, and they fire only when the executor gets round to
them. A plant that steps "as many periods as the wall clock says" then sees a double step every
few hundred ticks that was no real lateness. This thread sleeps until ``t0 + k·period`` for
k = 1, 2, ...: no drift, and under SCHED_FIFO a prompt wake-up (drift and wake-up latency as
measured: ``benchmarks/results.md``, section 2 and "Figures moved out of docstrings"). A wake-up
later than a whole period skips the deadlines already past (the callback sees the lateness
itself); it never fires a burst.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

from heli_common.system.rtsched import name_os_thread, promote_current_thread

__all__ = ['PeriodicThread']


class PeriodicThread(threading.Thread):
    """Call ``callback()`` every ``period`` s until :meth:`cancel` (daemon thread).

    Args:
        period: s, > 0.
        callback: runs in this thread; it must take what locks the shared state needs.
        name: thread name.
        priority: SCHED_FIFO priority the thread takes for itself when it starts (0: normal
            scheduling); a refusal is kept in :attr:`priority_refused`, the thread runs on.
    """

    def __init__(
        self,
        period: float,
        callback: Callable[[], None],
        name: str = 'periodic',
        priority: int = 0,
    ) -> None:
        if not period > 0:
            msg = f'period must be > 0 s, got {period}'
            raise ValueError(msg)
        super().__init__(name=name, daemon=True)
        self.period_ns = int(round(period * 1e9))
        self._callback = callback
        self._cancelled = threading.Event()
        #: monotonic ns at which the running callback was due (a grid point, not when it ran)
        self.deadline_ns = 0
        self._priority = int(priority)
        #: why the thread could not take its priority (None: taken, or none asked)
        self.priority_refused: str | None = None

    def run(self) -> None:
        name_os_thread(self.name)
        self.priority_refused = promote_current_thread(self._priority)
        period = self.period_ns
        t0 = time.monotonic_ns()
        k = 1
        while not self._cancelled.is_set():
            self.deadline_ns = t0 + k * period
            wait = self.deadline_ns - time.monotonic_ns()
            if wait > 0:
                # Event.wait, not time.sleep: cancel() wakes it at once
                if self._cancelled.wait(wait * 1e-9):
                    return
            self._callback()
            now = time.monotonic_ns()
            k = max(k + 1, (now - t0) // period + 1)

    def cancel(self, timeout: float | None = 1.0) -> None:
        """Stop; waits up to ``timeout`` s for a running callback unless called from it."""
        self._cancelled.set()
        if self.is_alive() and threading.current_thread() is not self:
            self.join(timeout)
