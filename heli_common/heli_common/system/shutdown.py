"""SIGINT and SIGTERM as a stop request that every heli-ftc executable reads at one place.

rclpy's own signal handler shuts the context down from inside the signal: a loop that has just
checked ``context.ok()`` then builds its wait set on a dead context and fails with
``RCLError: the given context is not valid`` (a traceback, a non-zero exit, a bag written by
luck). Here a signal only *records* the request; the executable's loop sees it between two
``spin_once`` calls, leaves, closes its files and shuts rclpy down itself, in that order.

:func:`install` puts the handlers in and unblocks both signals. A parent that starts a heli-ftc
executable with SIGINT/SIGTERM blocked (:class:`heli_common.system.procs.NodeProcess` does)
therefore gets a clean stop even for a signal sent before the interpreter ran a line of the
project: the signal waits, pending, until the handler is there. Console scripts go through
:func:`entry_point` (:func:`batch_entry_point` for the tools that stop by KeyboardInterrupt),
which installs the handlers before the heavy imports (rclpy, NumPy); the script that calls it
(``tools/console_scripts.py``) blocks both signals in its first line, so a Ctrl-C during the
import of the entry module waits as well.

Nothing is left behind when a parent dies. A child that NodeProcess starts (:func:`child_preexec`)
gets SIGTERM when its starter dies, even by SIGKILL (Linux ``PR_SET_PDEATHSIG``), or exits at
once if the starter was gone before that was set; once told to stop it ends within its stop
deadline whatever hangs (SIGALRM, see :meth:`StopRequest.request`). ``heli_experiment`` stops
when the process that started it dies (:func:`stop_with_parent`).

A second SIGINT (Ctrl-C pressed again) raises KeyboardInterrupt: the way out of a start-up that
hangs. Further SIGTERMs only repeat the request. No rclpy import here.
"""

from __future__ import annotations

import importlib
import math
import os
import signal
import sys
import threading
from contextlib import contextmanager
from typing import Callable, Iterator

__all__ = [
    'STOP_SIGNALS',
    'StopRequest',
    'STOP',
    'install',
    'requested',
    'entry_point',
    'batch_entry_point',
    'child_preexec',
    'stop_with_parent',
    'DEADLINE_ENV',
    'interrupt_on_stop',
    'deferred_interrupt',
    'libc_prctl',
]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Environment variable with the seconds a process has to end once told to stop (set for its
#: children by :class:`heli_common.system.procs.NodeProcess`; read and removed by :func:`install`).
DEADLINE_ENV = 'HELI_STOP_DEADLINE'


class StopRequest:
    """Which stop signal arrived first (None: none yet), and who wants to hear of it."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0
        self._callbacks: list[Callable[[], None]] = []
        self._installed = False
        #: seconds from the first request to a SIGALRM that ends the process (None: no limit)
        self.deadline: float | None = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def add_callback(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` (from the main thread, in the signal handler) on a stop request;
        at once if one came already. Keep it short: set an event, cancel a timer."""
        self._callbacks.append(callback)
        if self.signum is not None:
            callback()

    def request(self, signum: int) -> None:
        """What the handler does; also callable by code that wants the same orderly stop.

        With a :attr:`deadline` the first request also sets an alarm: the kernel ends the
        process with SIGALRM that long after, even when a stop hangs in C code (a DDS call)
        where no Python handler runs any more. A parent's own escalation (NodeProcess.stop:
        SIGINT, SIGTERM, SIGKILL after 20 s) comes first; the alarm is for a child whose parent
        died while it was stopping, for which no SIGKILL would ever come."""
        self.count += 1
        first = self.signum is None
        if first:
            self.signum = signum
            if self.deadline:
                signal.setitimer(signal.ITIMER_REAL, float(self.deadline))
        if first or signum == signal.SIGTERM:
            for callback in list(self._callbacks):
                callback()
        elif signum == signal.SIGINT:
            raise KeyboardInterrupt  # Ctrl-C twice: the user wants out now

    def _handle(self, signum, _frame) -> None:
        self.request(signum)

    def install(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread() and not self._installed:
            deadline = _pop_deadline()
            if deadline:
                signal.signal(signal.SIGALRM, signal.SIG_DFL)  # the alarm ends the process
                self.deadline = deadline
            for sig in STOP_SIGNALS:
                signal.signal(sig, self._handle)
            self._installed = True
            signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        return self


def _pop_deadline() -> float | None:
    text = os.environ.pop(DEADLINE_ENV, '')  # not passed on to processes this one starts
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) and value > 0 else None


#: The process-wide stop request.
STOP = StopRequest()


def install() -> StopRequest:
    """Install the stop handlers (idempotent; main thread only) and unblock the signals."""
    return STOP.install()


def requested() -> bool:
    """True once SIGINT or SIGTERM arrived."""
    return STOP.signum is not None


def entry_point(target: str, supervisor: bool = False) -> Callable[[], int]:
    """A console-script ``main`` for ``'package.module:function'``: handlers first, then import.

    The import of a node module (rclpy, NumPy, the message packages) takes a few hundred
    milliseconds; a Ctrl-C in that time would otherwise end in a KeyboardInterrupt traceback
    from somewhere inside an import.

    ``supervisor``: the executable starts and stops processes of its own (heli_experiment):
    the death of its starter is a stop request too (:func:`stop_with_parent`), and it has no
    stop deadline (its stop escalates on each child, and each child has its own).
    """
    module, _, function = target.partition(':')

    def main() -> int:
        install()
        if supervisor:
            STOP.deadline = None
            stop_with_parent()
        return getattr(importlib.import_module(module), function)()

    main.__doc__ = f'Console script running {target} with the stop handlers installed first.'
    main.stop_handlers_first = True  # the console script may hold the signals until then
    return main


def batch_entry_point(target: str, prog: str) -> Callable[[], int]:
    """:func:`entry_point` for a batch tool that stops by KeyboardInterrupt (heli_tune,
    heli_montecarlo, heli_fdi_eval, heli_score): :func:`interrupt_on_stop` first, then the
    import, with the signals held off (:func:`deferred_interrupt`) and raised once it is done.
    A stop the tool does not handle itself (one during its imports or its set-up, or anywhere in
    a tool without handling) ends it with ``PROG: interrupted`` on stderr and exit 130, never a
    traceback; the tools' own handling (heli_tune's message, heli_tune and heli_montecarlo's
    130) is unchanged.

    A KeyboardInterrupt raised inside a C extension's initialisation comes out as another
    error: NumPy's import turns one into ``ImportError: PyCapsule_Import could not import module
    "datetime"`` (a Ctrl-C 0.2 s into heli_fdi_eval, seen). Hence the held-off import, and any
    exception after a stop signal counts as the interruption.
    """
    module, _, function = target.partition(':')

    def main() -> int:
        try:
            interrupt_on_stop()  # a signal held back by the console script is raised here
            with deferred_interrupt():
                tool = getattr(importlib.import_module(module), function)
            return tool()
        except BaseException as err:
            if not (STOP or isinstance(err, KeyboardInterrupt)):
                raise
            print(f'{prog}: interrupted', file=sys.stderr)
            return 130

    main.__doc__ = f'Console script running {target}; Ctrl-C and SIGTERM exit 130.'
    main.stop_handlers_first = True
    return main


def interrupt_on_stop() -> None:
    """For the batch tools that stop by KeyboardInterrupt (heli_tune, heli_montecarlo,
    heli_fdi_eval): SIGINT and SIGTERM raise it (and are recorded in :data:`STOP`), also in a
    process that started with them ignored or blocked. A job started in the background by a
    script inherits SIGINT ignored, and Python then leaves it ignored: ``kill -INT`` would not
    stop it. Main thread only."""
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            signal.signal(sig, _interrupt)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def _interrupt(signum, _frame) -> None:
    STOP.count += 1
    if STOP.signum is None:
        STOP.signum = signum
    raise KeyboardInterrupt


@contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Hold SIGINT and SIGTERM off for a block that must not be cut in two: a write to a
    study's journal (its file lock taken and released), a file replaced. A stop signal that
    arrives inside is recorded and delivered again, to the handler that was in place, when the
    block ends, so a batch tool's KeyboardInterrupt comes out after the block, never in it.

    Only the main thread can change handlers; elsewhere (signals run there anyway) the block
    runs as it is. Nested blocks deliver to the enclosing one.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    previous = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    held = [sig for sig, h in previous.items() if h is not None]  # None: not set from Python
    for sig in held:
        signal.signal(sig, lambda signum, _frame: got.append(signum))
    try:
        yield
    finally:
        for sig in held:
            signal.signal(sig, previous[sig])
        if got:
            signal.raise_signal(got[0])  # the previous handler runs here (KeyboardInterrupt)


_PR_SET_PDEATHSIG = 1


def libc_prctl() -> Callable[..., int] | None:
    """libc's ``prctl`` (None where there is none: not Linux)."""
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (ImportError, OSError, AttributeError):
        return None


def child_preexec() -> Callable[[], None]:
    """A ``preexec_fn`` for a child that is a heli-ftc executable, made in the parent.

    In the child, before its program starts: SIGINT and SIGTERM blocked, so they stay pending
    until its handlers are in (:func:`install` unblocks them); SIGTERM (a clean stop: bag
    closed) when the thread that started it ends, which at the latest is when its process dies,
    even by SIGKILL (Linux ``PR_SET_PDEATHSIG``); and if the parent died before that was set,
    the child exits there and then: a killed heli_experiment leaves no heli_stack behind.

    The parent's pid and libc's ``prctl`` are taken here, in the parent: the child, a fork of a
    process with threads, imports nothing. (The first version imported ctypes in the child and
    never looked at its parent: a parent that died in those 5-30 ms after the fork left the
    child running with no death signal, a lockstep heli_stack paused for good.)
    """
    parent = os.getpid()
    prctl = libc_prctl()
    sigterm = int(signal.SIGTERM)

    def preexec() -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, sigterm, 0, 0, 0)
        if os.getppid() != parent:  # the parent is gone already: no signal would ever come
            os._exit(1)

    return preexec


def stop_with_parent() -> None:
    """Take the death of the process that started this one as a stop request (main thread).

    For heli_experiment: started from a shell, a script or a test that is then killed, it would
    otherwise run its whole scenario on, orphaned, graph after graph. The kernel sends SIGHUP
    when the starter's thread ends (``PR_SET_PDEATHSIG``); the handler requests a stop only if
    the parent process is really gone (its pid changed: the thread that started this one may end
    while its process lives on). Nothing is set for a process started with SIGHUP ignored
    (``nohup``): it is meant to outlive its starter.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGHUP) == signal.SIG_IGN:
        return
    parent = os.getppid()

    def on_hangup(_signum, _frame) -> None:
        if os.getppid() != parent:
            STOP.request(signal.SIGTERM)

    signal.signal(signal.SIGHUP, on_hangup)
    prctl = libc_prctl()
    if prctl is not None:
        prctl(_PR_SET_PDEATHSIG, int(signal.SIGHUP), 0, 0, 0)
    if os.getppid() != parent:  # died before the death signal was set
        STOP.request(signal.SIGTERM)
