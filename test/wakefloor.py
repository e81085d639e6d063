"""The machine's floor for a periodic loop: how late a bare SCHED_FIFO thread wakes up.

Run as a process of its own beside the graph (``python test/wakefloor.py``): one thread, the
sim's priority (SCHED_FIFO 30) and period (5 ms) on absolute deadlines, nothing else (no DDS,
no GIL shared with anything). Once a second it prints ``<monotonic s> <latest wake-up in that
second, ms> <wake-ups over 2 ms>``. What such a thread suffers the sim's tick suffers too, for
reasons outside the graph: in this VM, steal time (the host running other guests while a vCPU
wants to run) holds every thread of the guest, whatever its priority. A tick gap beyond the
floor of the same second is the graph's own.

Stdlib only; a refused priority is said on the first line (``refused: ...``) and the thread
runs at normal priority (its floor is then that of a normal thread).
"""

from __future__ import annotations

import os
import sys
import time

PERIOD_NS = 5_000_000


def main() -> int:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(30))
        print('fifo 30', flush=True)
    except OSError as err:
        print(f'refused: {err}', flush=True)
    t0 = time.monotonic_ns()
    k, worst, over, second = 1, 0, 0, t0 // 1_000_000_000
    while True:
        due = t0 + k * PERIOD_NS
        wait = due - time.monotonic_ns()
        if wait > 0:
            time.sleep(wait * 1e-9)
        now = time.monotonic_ns()
        late = now - due
        worst = max(worst, late)
        over += late > 2_000_000
        if now // 1_000_000_000 != second:
            print(f'{now * 1e-9:.3f} {worst * 1e-6:.2f} {over}', flush=True)
            worst, over, second = 0, 0, now // 1_000_000_000
        k = max(k + 1, (now - t0) // PERIOD_NS + 1)


if __name__ == '__main__':
    try:
        sys.exit(main())
    except (KeyboardInterrupt, BrokenPipeError):
        sys.exit(0)
