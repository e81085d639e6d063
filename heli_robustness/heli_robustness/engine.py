"""Where independent work units run: this process, a local process pool, or a Dask cluster.

``heli_montecarlo`` and ``heli_tune`` hand their work units (one Monte-Carlo batch, one tuning
candidate's envelope) to :func:`map_units`. Every unit is a pure function of its arguments (the
same plants, seeds and gains wherever it runs), and results come back in the order the units
were given, so a study's result is the same bit for bit whatever engine and number of workers
run it; only the wall time changes.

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
from typing import Any, Callable, Iterator, Sequence

__all__ = ['ENGINES', 'EngineError', 'open_engine', 'Engine']

ENGINES = ('dask', 'pool')


class EngineError(RuntimeError):
    """An engine that cannot be started or reached (bad scheduler address, missing package)."""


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

    def map(
        self,
        fn: Callable[..., Any],
        args: Sequence[tuple],
        *,
        order: Sequence[int] | None = None,
        done: Callable[[int, Any], None] | None = None,
    ) -> list[Any]:
        """``[fn(*a) for a in args]``, run by the engine.

        Args:
            fn: a module-level function (pickled by reference for other processes).
            args: one argument tuple per unit.
            order: submission order (e.g. largest unit first); default: as given. The result
                list is in the order of ``args`` whatever this is.
            done: called as ``done(i, result)`` in this process when unit ``i`` finishes (in
                completion order), e.g. for a progress line.
        """
        n = len(args)
        order = list(range(n)) if order is None else list(order)
        out: list[Any] = [None] * n
        if self.kind == 'local':
            for i in order:
                out[i] = fn(*args[i])
                if done:
                    done(i, out[i])
            return out
        if self.kind == 'pool':
            from concurrent.futures import as_completed

            futs = {self.pool.submit(fn, *args[i]): i for i in order}
            for fut in as_completed(futs):
                i = futs[fut]
                out[i] = fut.result()
                if done:
                    done(i, out[i])
            return out
        from distributed import as_completed as dask_completed

        futs = [
            self.client.submit(fn, *args[i], pure=False, priority=n - j)
            for j, i in enumerate(order)
        ]
        index = {f.key: i for f, i in zip(futs, order)}
        try:
            for fut in dask_completed(futs):
                i = index[fut.key]
                out[i] = fut.result()
                if done:
                    done(i, out[i])
        except BaseException:
            self.client.cancel(futs)
            raise
        return out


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
        yield Engine('local', 1)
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
            client = Client(scheduler, timeout=10)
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
        where = scheduler or 'a local cluster'
        raise EngineError(f'cannot start or reach the Dask scheduler at {where}: {err}') from err
    try:
        n = sum(client.nthreads().values())
        yield Engine('dask', n, client=client, address=str(client.scheduler.address))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
