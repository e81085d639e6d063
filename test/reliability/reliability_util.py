"""Helpers of the reliability suite: the 2 % band, waiting for a closed loop, process scans."""

from __future__ import annotations

import os
import time
from pathlib import Path

from graphwatch import wait_until  # noqa: F401  (the reliability tests take it from here)

#: The setpoint [θ, ψ] of the default reference (rad) and its 2 % band (rad).
SETPOINT = (1.0, 2.0)
BAND = (0.02 * SETPOINT[0], 0.02 * SETPOINT[1])


def in_band(msg) -> bool:
    """A ground-truth JointState within 2 % of [1, 2] rad on both axes."""
    names = list(msg.name)
    th, ps = msg.position[names.index('pitch')], msg.position[names.index('yaw')]
    return abs(th - SETPOINT[0]) <= BAND[0] and abs(ps - SETPOINT[1]) <= BAND[1]


def wait_loop_closed(probe, truth: list, timeout: float, hold: int = 100, since: int = 0) -> bool:
    """Spin until the last ``hold`` ground-truth samples (0.5 s at 200 Hz) received after index
    ``since`` are all in the band; False on timeout."""

    def settled() -> bool:
        tail = truth[max(since, len(truth) - hold) :]
        return len(tail) >= hold and all(in_band(m) for m in tail)

    return probe.spin_until(settled, timeout=timeout)


def wait_rate(probe, box: list, n: int, timeout: float) -> bool:
    """Spin until ``n`` more messages arrived in ``box``."""
    start = len(box)
    return probe.spin_until(lambda: len(box) - start >= n, timeout=timeout)


# -- processes, without psutil -----------------------------------------------------------------
def _stat(pid: int) -> list[str] | None:
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return None
    # comm may hold spaces: split after the closing parenthesis
    return [text[: text.rindex(')') + 1]] + text[text.rindex(')') + 2 :].split()


def descendants(root: int) -> dict[int, tuple[str, str]]:
    """Every live descendant of ``root``: pid -> (start time in ticks, command line)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            st = _stat(int(entry))
            if st is not None:
                children.setdefault(int(st[2]), []).append(int(entry))
    out: dict[int, tuple[str, str]] = {}
    todo = list(children.get(root, []))
    while todo:
        pid = todo.pop()
        st = _stat(pid)
        if st is None:
            continue
        try:
            cmd = (
                Path(f'/proc/{pid}/cmdline')
                .read_bytes()
                .replace(b'\0', b' ')
                .decode(errors='replace')
            )
        except OSError:
            cmd = ''
        out[pid] = (st[20], cmd.strip())
        todo.extend(children.get(pid, []))
    return out


def process(pid: int) -> dict[int, tuple[str, str]]:
    """``pid`` in the form of :func:`descendants` (empty if it is gone)."""
    st = _stat(pid)
    return {} if st is None else {pid: (st[20], st[0])}


def still_running(procs: dict[int, tuple[str, str]]) -> list[str]:
    """Those of ``procs`` (from :func:`descendants`) that still run: same pid, same start time,
    not a zombie."""
    alive = []
    for pid, (start, cmd) in procs.items():
        st = _stat(pid)
        if st is not None and st[20] == start and st[1] != 'Z':
            alive.append(f'{pid} {cmd}')
    return alive


# -- threads: CPU budgets and scheduling -------------------------------------------------------
#: share of one core a thread of a node may use over a measurement window: a DDS thread
#: (reception, events, the asynchronous writer) wakes for a message and waits again; one over
#: its budget is spinning. Any other thread (the executor, the sim's tick) does the loop's work.
DDS_BUDGET = 0.20
THREAD_BUDGET = 0.50


class ThreadCpuGuard:
    """Per-thread CPU of node processes over a window, against :data:`DDS_BUDGET` and
    :data:`THREAD_BUDGET` (from ``/proc/<pid>/task/*/stat``).

    Create it when the window starts; :meth:`check` returns what is over budget (thread,
    process, share), empty when all is well; :meth:`busiest` names the top threads.
    """

    def __init__(self, procs: dict[str, int]) -> None:
        from heli_common.system.rtsched import thread_table

        self._table = thread_table
        self.procs = dict(procs)  # label -> pid
        self._t0 = time.monotonic()
        self._start = {label: self._ticks(pid) for label, pid in self.procs.items()}

    def _ticks(self, pid: int) -> dict[int, tuple[str, int]]:
        try:
            return {t.tid: (t.name, t.cpu_ticks) for t in self._table(pid)}
        except OSError:  # the process is gone
            return {}

    def shares(self) -> list[tuple[float, str, str]]:
        """(share of a core, process label, thread name) of every thread that lived through
        the window, busiest first."""
        dt = max(time.monotonic() - self._t0, 1e-3)
        tck = os.sysconf('SC_CLK_TCK')
        rows = []
        for label, pid in self.procs.items():
            for tid, (name, ticks) in self._ticks(pid).items():
                if tid in self._start[label]:
                    rows.append(((ticks - self._start[label][tid][1]) / tck / dt, label, name))
        return sorted(rows, reverse=True)

    def check(self) -> list[str]:
        over = []
        for share, label, name in self.shares():
            budget = DDS_BUDGET if name.startswith('dds.') else THREAD_BUDGET
            if share > budget:
                over.append(f'{name} of the {label}: {share:.0%} of a core (budget {budget:.0%})')
        return over

    def busiest(self, n: int = 3) -> str:
        return ', '.join(
            f'{name} of the {label} {share:.0%}' for share, label, name in self.shares()[:n]
        )


def realtime_threads(pid: int, domain_id: int) -> dict[str, list[str]]:
    """Thread names of process ``pid`` under SCHED_FIFO/RR, by kind
    (heli_common.system.rtsched)."""
    from heli_common.system.rtsched import thread_kind, thread_table

    out: dict[str, list[str]] = {}
    for t in thread_table(pid):
        if t.realtime:
            out.setdefault(thread_kind(t.name, domain_id), []).append(t.name)
    return out
