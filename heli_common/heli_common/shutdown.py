"""SIGINT and SIGTERM as a stop request that every heli-ftc executable reads at one place.

rclpy's own signal handler shuts the context down from inside the signal: a loop that has just
checked ``context.ok()`` then builds its wait set on a dead context and fails with
``RCLError: the given context is not valid`` (a traceback, a non-zero exit, a bag written by
luck). Here a signal only *records* the request; the executable's loop sees it between two
``spin_once`` calls, leaves, closes its files and shuts rclpy down itself, in that order.

:func:`install` puts the handlers in and unblocks both signals. A parent that starts a heli-ftc
executable with SIGINT/SIGTERM blocked (:class:`heli_common.procs.NodeProcess` does) therefore
gets a clean stop even for a signal sent before the interpreter ran a line of the project:
the signal waits, pending, until the handler is there. Console scripts go through
:func:`entry_point`, which installs the handlers before the heavy imports (rclpy, NumPy).

A second SIGINT (Ctrl-C pressed again) raises KeyboardInterrupt: the way out of a start-up that
hangs. Further SIGTERMs only repeat the request. No rclpy import here.
"""

from __future__ import annotations

import importlib
import signal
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
    'block_in_child',
    'interrupt_on_stop',
    'deferred_interrupt',
]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """Which stop signal arrived first (None: none yet), and who wants to hear of it."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0
        self._callbacks: list[Callable[[], None]] = []
        self._installed = False

    def __bool__(self) -> bool:
        return self.signum is not None

    def add_callback(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` (from the main thread, in the signal handler) on a stop request;
        at once if one came already. Keep it short: set an event, cancel a timer."""
        self._callbacks.append(callback)
        if self.signum is not None:
            callback()

    def request(self, signum: int) -> None:
        """What the handler does; also callable by code that wants the same orderly stop."""
        self.count += 1
        first = self.signum is None
        if first:
            self.signum = signum
        if first or signum == signal.SIGTERM:
            for callback in list(self._callbacks):
                callback()
        elif signum == signal.SIGINT:
            raise KeyboardInterrupt  # Ctrl-C twice: the user wants out now

    def _handle(self, signum, _frame) -> None:
        self.request(signum)

    def install(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread() and not self._installed:
            for sig in STOP_SIGNALS:
                signal.signal(sig, self._handle)
            self._installed = True
            signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        return self


#: The process-wide stop request.
STOP = StopRequest()


def install() -> StopRequest:
    """Install the stop handlers (idempotent; main thread only) and unblock the signals."""
    return STOP.install()


def requested() -> bool:
    """True once SIGINT or SIGTERM arrived."""
    return STOP.signum is not None


def entry_point(target: str) -> Callable[[], int]:
    """A console-script ``main`` for ``'package.module:function'``: handlers first, then import.

    The import of a node module (rclpy, NumPy, the message packages) takes a few hundred
    milliseconds; a Ctrl-C in that time would otherwise end in a KeyboardInterrupt traceback
    from somewhere inside an import.
    """
    module, _, function = target.partition(':')

    def main() -> int:
        install()
        return getattr(importlib.import_module(module), function)()

    main.__doc__ = f'Console script running {target} with the stop handlers installed first.'
    return main


def interrupt_on_stop() -> None:
    """For the batch tools that stop by KeyboardInterrupt (heli_tune, heli_montecarlo,
    heli_fdi_eval): SIGINT and SIGTERM raise it, also in a process that started with them
    ignored or blocked. A job started in the background by a script inherits SIGINT ignored,
    and Python then leaves it ignored: ``kill -INT`` would not stop it. Main thread only."""
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.default_int_handler)  # raises KeyboardInterrupt
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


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


def block_in_child() -> None:
    """``preexec_fn`` for a child that is a heli-ftc executable: its stop signals stay pending
    until its handlers are in (:func:`install` unblocks them), and it gets SIGTERM (a clean
    stop: bag closed) if the process that started it dies, even by SIGKILL (Linux
    ``PR_SET_PDEATHSIG``): a killed heli_experiment leaves no paused heli_stack behind."""
    signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    _parent_death_signal(signal.SIGTERM)


def _parent_death_signal(sig: int) -> None:
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(sig), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: nothing to do
        pass
