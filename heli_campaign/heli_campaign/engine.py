"""Where independent work units run: this process, a local process pool, or a Dask cluster.

``heli_montecarlo`` and ``heli_tune`` hand their work units (one Monte-Carlo batch, one tuning
candidate's envelope) to :meth:`Engine.map`. Every unit is a pure function of its arguments (the
same plants, seeds and gains wherever it runs), and results come back in the order the units
were given, so a study's result is the same bit for bit whatever engine and number of workers
run it; only the wall time changes.

``heli_experiment --scheduler`` hands it its graph cases, one unit each: it turns a unit's
failure into that case's result (``on_error``) and stops the running cases on Ctrl-C
(``stop``): the units poll a :class:`StopFlag` of the engine, which :meth:`Engine.map` sets.

Engines:

* ``dask`` (default): a ``dask.distributed`` client, on a :class:`~distributed.LocalCluster` of
  ``workers`` single-threaded worker processes unless ``scheduler`` names an existing cluster
  (``tcp://HOST:8786``, started with ``dask scheduler`` and ``dask worker``; every worker needs
  this workspace installed and sourced, see the README).
* ``pool``: :class:`concurrent.futures.ProcessPoolExecutor` with forked workers (the engine
  before Dask, kept for the benchmarks).
* one worker and no scheduler: the units run in this process, one after the other.

No module here imports rclpy.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
import uuid
from typing import Any, Callable, Iterator, Sequence

__all__ = ['ENGINES', 'EngineError', 'open_engine', 'connect_timeout', 'Engine', 'StopFlag']

ENGINES = ('dask', 'pool')


class EngineError(RuntimeError):
    """An engine that cannot be started or reached (bad scheduler address, missing package)."""


#: The flags of engines of this process that run their units here (``local``): name -> event.
_LOCAL_FLAGS: dict[str, threading.Event] = {}


class StopFlag:
    """A flag set in the process that maps the units, read by the units wherever they run.

    Made by :meth:`Engine.stop_flag` and passed to the units among their arguments (it pickles
    as its name); :meth:`Engine.map` sets it when its ``stop`` event is set. On a Dask worker it
    is a :class:`distributed.Event` of the scheduler, in this process a :class:`threading.Event`.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._event = None

    def __getstate__(self) -> dict[str, Any]:
        return {'name': self.name}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state['name'])

    def _get(self):
        if self._event is None:
            local = _LOCAL_FLAGS.get(self.name)
            if local is None:
                from distributed import Event

                local = Event(self.name)  # on a worker: its client's
            self._event = local
        return self._event

    def is_set(self) -> bool:
        return bool(self._get().is_set())

    def wait(self, timeout: float) -> bool:
        """True once the flag is set, False after ``timeout`` s without."""
        return bool(self._get().wait(timeout=timeout))

    @contextlib.contextmanager
    def watch(self, event: threading.Event, interval: float = 0.5) -> Iterator[None]:
        """Within the block, a thread sets ``event`` (what the unit's own code polls) once the
        flag is set, looking every ``interval`` s."""
        finished = threading.Event()

        def run() -> None:
            while not finished.is_set():
                if self.wait(timeout=interval):
                    event.set()
                    return

        watcher = threading.Thread(target=run, daemon=True, name=f'watch {self.name}')
        watcher.start()
        try:
            yield
        finally:
            finished.set()
            watcher.join(timeout=2.0 * interval + 1.0)


class Engine:
    """A started engine: :meth:`map` runs units, returning their results in the given order.

    Attributes:
        kind: ``'local'`` (this process), ``'pool'`` or ``'dask'``.
        workers: worker processes (or Dask worker threads in total) available.
        address: the Dask scheduler's address ('' for the others).
    """

    def __init__(self, kind: str, workers: int, client=None, pool=None, address: str = '') -> None:
        self.kind = kind
        self.workers = workers
        self.client = client
        self.pool = pool
        self.address = address
        self._flags: list[StopFlag] = []

    def stop_flag(self) -> StopFlag:
        """A new :class:`StopFlag`, set by :meth:`map` when its ``stop`` is set.

        Raises:
            EngineError: the ``pool`` engine (its forked workers do not see a later flag).
        """
        if self.kind == 'pool':
            raise EngineError('stop flags need the dask engine or this process, not the pool')
        flag = StopFlag(f'heli-stop-{uuid.uuid4().hex}')
        if self.kind == 'local':
            _LOCAL_FLAGS[flag.name] = threading.Event()
        else:
            from distributed import Event

            flag._event = Event(flag.name, client=self.client)
        self._flags.append(flag)
        return flag

    def _set_flags(self) -> None:
        for flag in self._flags:
            flag._get().set()

    def close(self) -> None:
        """Forget this engine's local flags (:func:`open_engine` calls it at the end)."""
        for flag in self._flags:
            _LOCAL_FLAGS.pop(flag.name, None)

    def map(
        self,
        fn: Callable[..., Any],
        args: Sequence[tuple],
        *,
        order: Sequence[int] | None = None,
        done: Callable[[int, Any], None] | None = None,
        on_error: Callable[[int, Exception], Any] | None = None,
        stop: threading.Event | None = None,
        grace: float = 120.0,
    ) -> list[Any]:
        """``[fn(*a) for a in args]``, run by the engine.

        Args:
            fn: a module-level function (pickled by reference for other processes).
            args: one argument tuple per unit.
            order: submission order (e.g. largest unit first); default: as given. The result
                list is in the order of ``args`` whatever this is.
            done: called as ``done(i, result)`` in this process when unit ``i`` finishes (in
                completion order), e.g. for a progress line.
            on_error: called as ``on_error(i, err)`` in this process when unit ``i`` raised (on
                Dask also a lost worker); what it returns is unit ``i``'s result. Without it the
                error propagates and the units not finished are cancelled.
            stop: an event of this process (e.g. set by Ctrl-C; not with the pool). Once set,
                every :meth:`stop_flag` of this engine is set, so the running units that poll
                theirs stop and those not started yet can return at once; ``map`` then waits up
                to ``grace`` s for them (this process: the running unit), cancels what is left
                and raises KeyboardInterrupt; the results came through ``done``.

        Raises:
            KeyboardInterrupt: ``stop`` was set.
        """
        n = len(args)
        order = list(range(n)) if order is None else list(order)
        out: list[Any] = [None] * n

        def finish(i: int, call: Callable[[], Any]) -> None:
            try:
                out[i] = call()
            except Exception as err:
                if on_error is None:
                    raise
                out[i] = on_error(i, err)
            if done:
                done(i, out[i])

        if self.kind == 'local':
            with self._linked(stop):
                for i in order:
                    if stop is not None and stop.is_set():
                        raise KeyboardInterrupt
                    finish(i, lambda: fn(*args[i]))
                if stop is not None and stop.is_set():
                    raise KeyboardInterrupt
            return out
        if self.kind == 'pool':
            from concurrent.futures import as_completed

            if stop is not None:
                raise EngineError('stop needs the dask engine or this process, not the pool')
            futs = {self.pool.submit(fn, *args[i]): i for i in order}
            for fut in as_completed(futs):
                finish(futs[fut], fut.result)
            return out
        from distributed import as_completed as dask_completed

        futs = [
            self.client.submit(fn, *args[i], pure=False, priority=n - j)
            for j, i in enumerate(order)
        ]
        index = {f.key: i for f, i in zip(futs, order)}
        try:
            pending, seen, deadline = dask_completed(futs), 0, None
            while seen < n:
                for fut in pending.next_batch(block=stop is None):
                    seen += 1
                    finish(index[fut.key], fut.result)
                if stop is None:
                    continue
                if stop.is_set() and deadline is None:
                    self._set_flags()  # running units stop; the others return at their start
                    deadline = time.monotonic() + grace
                if deadline is not None and time.monotonic() > deadline:
                    break
                time.sleep(0.2)
            if deadline is not None:
                raise KeyboardInterrupt
        except BaseException:
            self.client.cancel(futs)
            raise
        return out

    @contextlib.contextmanager
    def _linked(self, stop: threading.Event | None) -> Iterator[None]:
        """This process: the flags follow ``stop`` while the units run (they run in this
        thread, so a thread watches ``stop`` for them)."""
        if stop is None or not self._flags:
            yield
            return
        finished = threading.Event()

        def run() -> None:
            while not finished.is_set():
                if stop.wait(timeout=0.2):
                    self._set_flags()
                    return

        link = threading.Thread(target=run, daemon=True, name='engine stop')
        link.start()
        try:
            yield
        finally:
            finished.set()
            link.join(timeout=1.0)


#: Environment variable: seconds to wait for a Dask scheduler to answer (default 10).
CONNECT_TIMEOUT_ENV = 'HELI_SCHEDULER_TIMEOUT'


def connect_timeout() -> float:
    """Seconds :func:`open_engine` waits for a scheduler (``HELI_SCHEDULER_TIMEOUT``, default
    10: a slow link may want more, a test of an unreachable address less)."""
    text = os.environ.get(CONNECT_TIMEOUT_ENV, '')
    try:
        value = float(text) if text else 10.0
    except ValueError:
        value = math.nan
    if not value > 0.0:
        raise EngineError(f'{CONNECT_TIMEOUT_ENV} must be a number of seconds > 0, got {text!r}')
    return value


@contextlib.contextmanager
def open_engine(
    workers: int, *, scheduler: str | None = None, engine: str = 'dask'
) -> Iterator[Engine]:
    """Start (and at the end stop) the engine for ``workers`` processes.

    Args:
        workers: worker processes of a local cluster or pool (>= 1); 1 without a scheduler
            runs everything in this process.
        scheduler: address of an existing Dask scheduler (``tcp://HOST:8786``); its workers
            are used as they are and ``workers`` is ignored.
        engine: ``'dask'`` or ``'pool'`` (no scheduler).

    Raises:
        EngineError: unknown engine, a scheduler with ``engine='pool'``, a scheduler that
            cannot be reached, or dask.distributed missing.
    """
    if engine not in ENGINES:
        raise EngineError(f'engine must be one of {", ".join(ENGINES)}, got {engine!r}')
    if scheduler and engine != 'dask':
        raise EngineError('a scheduler address needs the dask engine')
    if not scheduler and int(workers) <= 1:
        eng = Engine('local', 1)
        try:
            yield eng
        finally:
            eng.close()
        return
    if engine == 'pool':
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(
            max_workers=int(workers), mp_context=multiprocessing.get_context('fork')
        ) as pool:
            yield Engine('pool', int(workers), pool=pool)
        return
    try:
        import logging

        from distributed import Client, LocalCluster
    except ImportError as err:  # pragma: no cover - pinned in requirements.txt
        raise EngineError(f'dask.distributed is not installed ({err}); run make setup') from err
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout=connect_timeout())
        else:
            # one thread per worker process: the loop is NumPy-bound and holds the GIL between
            # calls; no memory limit (a 4000-run batch holds ~2 GB); no dashboard port
            cluster = LocalCluster(
                n_workers=int(workers),
                threads_per_worker=1,
                processes=True,
                memory_limit=0,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
    except (OSError, TimeoutError, ValueError) as err:
        if cluster is not None:
            cluster.close()
        if scheduler:
            raise EngineError(f'cannot reach the Dask scheduler at {scheduler}: {err}') from err
        raise EngineError(f'cannot start a local Dask cluster: {err}') from err
    try:
        n = sum(client.nthreads().values())
        yield Engine('dask', n, client=client, address=str(client.scheduler.address))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
