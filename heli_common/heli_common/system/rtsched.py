"""Realtime priority for the loop's own threads, and nothing else. No rclpy.

A node process holds about fifteen threads: the executor thread that runs the loop's callbacks,
the sim's tick thread, Fast DDS's reception threads (one per listening port and transport),
and threads that must never run at realtime priority because they may poll or spin: Fast DDS's
asynchronous writer (``dds.asyn``, which busy-waits while a writer removes a queued sample),
its event thread (``dds.ev``: heartbeats, lease checks), the shared-memory watchdog, rmw's
discovery listener, rcl's log flusher, OpenBLAS's and LTTng's threads. One of those spinning
at SCHED_FIFO takes a whole core from everything else on the machine (a fresh-clone CI run
saw ``dds.asyn.0.0`` of two nodes at 70 % of a core for 13 minutes, load 50).

So, as ros2_control's controller manager puts only its update loop under SCHED_FIFO:

* :func:`promote_loop_threads` (called by the node, after its entities exist) puts the
  *calling* thread (the one that spins the executor) and the Fast DDS reception threads of the
  participant's **user-data** ports under SCHED_FIFO; a loop thread of the node's own (the sim's
  tick) calls :func:`promote_current_thread` when it starts.
* Every promotion carries ``SCHED_RESET_ON_FORK``: a thread created later by a promoted
  thread (a Python thread, a DDS thread made for a new entity) starts under normal scheduling.
* Fast DDS's housekeeping threads are also pinned to normal scheduling by the participant
  profile of :mod:`heli_common.system.ddsconfig` (thread settings, honoured by Fast DDS 2.14).

The housekeeping threads hold locks the loop's threads need: the sim's tick, a SCHED_FIFO
thread, was seen (perf, sched_switch with user stacks) blocked inside ``publish`` in
``RTPSWriter::send_nts``/``LocatorSelectorSender::send`` and ``ResourceEvent::notify``, woken by
the process's ``dds.asyn`` and ``dds.ev`` threads: a priority inversion, for as long as the
scheduler leaves such a thread preempted by other normal-priority work (a viewer's Python
start-up): publishes held up to 94 ms, tick gaps of 45-100 ms while viewers joined and left. So
:func:`promote_loop_threads` also gives them a **nice value** (``realtime.housekeeping_nice``,
-15 by default): still SCHED_OTHER, fair-shared with everything else (a thread that spins
takes no more than its CFS weight and freezes nothing), but seldom preempted by nice-0 work
while it holds a lock (same machine, same churn, three runs each: longest tick gap 100, 45,
90 ms at nice 0; 15, 30, 10 ms at -15; ``benchmarks/results.md`` section 0.3c).

Which reception thread is which comes from its name, ``dds.udp.<port>`` or ``dds.shm.<port>``,
and the RTPS well-known ports (DDSI-RTPS 2.2, section 9.6.1.1): with ``PB = 7400``, ``DG = 250``,
``PG = 2`` and ``off = port - PB - DG·domain``, ``off = 0`` is the discovery multicast port,
``off = 1`` user-data multicast, ``off = 10 + 2·p`` participant ``p``'s discovery unicast,
``off = 11 + 2·p`` its user-data unicast. Discovery reception is housekeeping: it matches new
readers and writers, which is where a joining viewer's cost belongs.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from pathlib import Path

from heli_common.system.shutdown import libc_prctl

__all__ = [
    'ThreadInfo',
    'thread_table',
    'thread_kind',
    'promote',
    'promote_current_thread',
    'promote_loop_threads',
    'set_nice',
    'name_os_thread',
    'PORT_BASE',
    'DOMAIN_GAIN',
]

PORT_BASE = 7400
DOMAIN_GAIN = 250
_PR_SET_NAME = 15
_FIFO = os.SCHED_FIFO | getattr(os, 'SCHED_RESET_ON_FORK', 0)

#: thread kinds (:func:`thread_kind`)
USER_RX = 'dds user-data reception'
DISCOVERY_RX = 'dds discovery reception'
DDS_HOUSEKEEPING = 'dds housekeeping'
OTHER = 'other'


@dataclass(frozen=True)
class ThreadInfo:
    """One thread of a process as /proc shows it."""

    tid: int
    name: str
    policy: int  # os.SCHED_OTHER, os.SCHED_FIFO, ... (without the reset-on-fork flag)
    priority: int
    cpu_ticks: int  # user + system time, clock ticks (os.sysconf('SC_CLK_TCK') a second)
    nice: int = 0  # the nice value (SCHED_OTHER's weight)

    @property
    def realtime(self) -> bool:
        return self.policy in (os.SCHED_FIFO, os.SCHED_RR)


def thread_table(pid: int | str = 'self') -> list[ThreadInfo]:
    """Every thread of process ``pid``: name, scheduling policy and priority, CPU ticks.

    Threads that end while being read are left out.
    """
    out = []
    task = Path(f'/proc/{pid}/task')
    for entry in sorted(os.listdir(task), key=int):
        try:
            name = (task / entry / 'comm').read_text().strip()
            stat = (task / entry / 'stat').read_text()
        except OSError:
            continue
        # comm may hold spaces and parentheses: the fields start after the last ')'
        fields = stat[stat.rindex(')') + 2 :].split()
        # fields[0] is field 3 of proc(5): utime 14, stime 15, nice 19, rt_priority 40, policy 41
        out.append(
            ThreadInfo(
                tid=int(entry),
                name=name,
                policy=int(fields[38]) & ~getattr(os, 'SCHED_RESET_ON_FORK', 0),
                priority=int(fields[37]),
                cpu_ticks=int(fields[11]) + int(fields[12]),
                nice=int(fields[16]),
            )
        )
    return out


def thread_kind(name: str, domain_id: int) -> str:
    """What a thread named ``name`` is, for a participant on ``domain_id`` (module docstring)."""
    if not name.startswith('dds.'):
        return OTHER
    parts = name.split('.')
    if len(parts) == 3 and parts[1] in ('udp', 'shm') and parts[2].isdigit():
        off = int(parts[2]) - PORT_BASE - DOMAIN_GAIN * domain_id
        if off == 1 or (off >= 11 and off % 2 == 1):
            return USER_RX
        return DISCOVERY_RX
    return DDS_HOUSEKEEPING


def promote(tid: int, priority: int) -> None:
    """Thread ``tid`` (0: the calling one) under SCHED_FIFO ``priority``, reset on fork.

    Raises:
        PermissionError: no CAP_SYS_NICE and no ``rtprio`` limit that allows ``priority``.
    """
    os.sched_setscheduler(tid, _FIFO, os.sched_param(int(priority)))


def promote_current_thread(priority: int) -> str | None:
    """The calling thread under SCHED_FIFO ``priority`` (0: leave it); None on success, else
    why it was refused."""
    if priority <= 0:
        return None
    try:
        promote(0, priority)
    except OSError as err:
        return str(err)
    return None


def promote_loop_threads(
    priority: int, domain_id: int, housekeeping_nice: int = 0
) -> tuple[list[str], str | None]:
    """The calling thread and the participant's user-data reception threads under SCHED_FIFO;
    the DDS housekeeping and discovery threads at nice ``housekeeping_nice`` (module docstring).

    Returns:
        The names of the threads promoted, and None or why the promotion was refused (then
        nothing is promoted: the calling thread is tried first).
    """
    if priority <= 0:
        return [], None
    refused = promote_current_thread(priority)
    if refused:
        return [], refused
    names = [f'{_own_name()} (this thread)']
    for info in thread_table():
        kind = thread_kind(info.name, domain_id)
        if kind in (DDS_HOUSEKEEPING, DISCOVERY_RX) and housekeeping_nice:
            set_nice(info.tid, housekeeping_nice)
            continue
        if kind == USER_RX:
            try:
                promote(info.tid, priority)
            except OSError as err:  # a thread gone meanwhile, or a limit below priority
                if not isinstance(err, ProcessLookupError):
                    return names, str(err)
                continue
            names.append(info.name)
    return names, None


def set_nice(tid: int, nice: int) -> None:
    """Thread ``tid`` at nice ``nice`` (SCHED_OTHER stays); nothing if refused or gone (the
    thread keeps its weight, :attr:`ThreadInfo.nice` shows it)."""
    try:
        os.setpriority(os.PRIO_PROCESS, tid, int(nice))
    except OSError:
        pass


def name_os_thread(name: str) -> None:
    """Give the calling thread ``name`` (first 15 bytes) where ``top -H`` and /proc show it
    (Python 3.11 names only its own Thread objects); nothing where prctl is missing."""
    prctl = libc_prctl()
    if prctl is not None:
        prctl(_PR_SET_NAME, name.encode()[:15] + b'\0', 0, 0, 0)


def _own_name() -> str:
    try:
        return Path(f'/proc/self/task/{threading.get_native_id()}/comm').read_text().strip()
    except OSError:
        return 'thread'
