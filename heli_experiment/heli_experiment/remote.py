"""``heli_experiment --scheduler tcp://HOST:8786``: the cases run on the workers of a Dask cluster.

Each case is one task. On its worker it runs as with ``--jobs`` (:func:`run_case` starts the node
graph from the entry points on a ROS domain id that it leases on that machine; discovery is
localhost-only, so cases on other machines never meet), into a temporary folder; the worker sends
back the result and the case folder (bag, metrics.json, logs, plots) as one tar archive, which
this process unpacks under ``--out``. No shared file system is needed; every worker needs this
workspace installed and sourced (``source ./env.sh`` before ``dask worker``, see the README).

A Ctrl-C (or SIGTERM) here sets a :class:`distributed.Event` that the running cases poll: they
stop their graphs and come back ``interrupted`` (their folders kept); the cases not yet started
do not start.
"""

from __future__ import annotations

import io
import tarfile
import tempfile
import threading
import time
import uuid
from pathlib import Path
from typing import Callable

from heli_experiment.scoring import write_metrics

__all__ = ['SchedulerError', 'run_on_cluster', 'remote_case']


class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be reached, or dask.distributed is missing."""


class _Silent:
    """The progress sink of a case on a worker (the client prints one line per finished case)."""

    def status(self, name: str, text: str) -> None:
        pass


def remote_case(case, args, stop_name: str) -> tuple[dict | None, bytes, str]:
    """On a worker: run ``case``, return (result, the case folder and plots as tar, host);
    (None, b'', host) if the run was stopped before the case began."""
    import socket

    from distributed import Event

    from heli_experiment.cli import run_one

    stop = threading.Event()
    remote_stop = Event(stop_name)
    finished = threading.Event()

    def watch() -> None:
        while not finished.is_set():
            if remote_stop.wait(timeout=0.5):
                stop.set()
                return

    if remote_stop.is_set():
        return None, b'', socket.gethostname()  # the run was stopped before this case began
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        with tempfile.TemporaryDirectory(prefix='heli-case-') as tmp:
            out = Path(tmp)
            (out / case.name).mkdir()
            result = run_one(case, out, _Silent(), stop, args)
            buf = io.BytesIO()
            with tarfile.open(fileobj=buf, mode='w:gz') as tar:
                for path in sorted(out.iterdir()):
                    tar.add(path, arcname=path.name)
            return result, buf.getvalue(), socket.gethostname()
    finally:
        finished.set()
        watcher.join(timeout=2.0)


def _unpack(data: bytes, out: Path, result: dict) -> None:
    """The case folder (and plots) into ``out``; metrics.json names the bag where it is now."""
    with tarfile.open(fileobj=io.BytesIO(data), mode='r:gz') as tar:
        tar.extractall(out, filter='data')  # no absolute paths or links out of ``out``
    metrics = result.get('metrics')
    if metrics is not None:
        metrics['bag'] = str(out / result['name'] / 'bag')
        write_metrics(out / result['name'], metrics)


def run_on_cluster(
    address: str,
    cases: list,
    out: Path,
    args,
    stop: threading.Event,
    finished: Callable[[dict, str], None],
) -> None:
    """Run ``cases`` on the cluster at ``address``; unpack each into ``out`` as it finishes.

    Args:
        finished: called with (result, worker host) per case that ran (``interrupted`` ones
            included), in completion order: the caller's record of the results.

    Raises:
        SchedulerError: the scheduler cannot be reached.
        KeyboardInterrupt: ``stop`` was set; the running cases were told to stop first.
    """
    try:
        from distributed import Client, Event, as_completed
    except ImportError as err:  # pragma: no cover - pinned in requirements.txt
        raise SchedulerError(f'dask.distributed is not installed ({err}); run make setup') from err
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError, ValueError) as err:
        raise SchedulerError(f'cannot reach the Dask scheduler at {address}: {err}') from err
    stop_name = f'heli-experiment-stop-{uuid.uuid4().hex}'
    remote_stop = Event(stop_name, client=client)
    try:
        futs = {
            client.submit(remote_case, c, args, stop_name, pure=False, priority=-i): c
            for i, c in enumerate(cases)
        }
        pending = as_completed(list(futs))
        seen, deadline = 0, None
        while seen < len(futs):
            for fut in pending.next_batch(block=False):
                seen += 1
                case = futs[fut]
                try:
                    got = fut.result()
                except Exception as err:  # noqa: BLE001 - a worker's failure is the case's
                    got = (
                        {
                            'name': case.name,
                            'status': 'failed',
                            'wall_time': 0.0,
                            'message': f'on the cluster: {type(err).__name__}: {err}',
                        },
                        b'',
                        '?',
                    )
                result, data, host = got
                if result is None:
                    continue  # not started before the stop
                if data:
                    _unpack(data, out, result)
                finished(result, host)
            if stop.is_set() and deadline is None:
                remote_stop.set()  # running cases stop their graphs; the others do not start
                deadline = time.monotonic() + 120.0
            if deadline is not None and time.monotonic() > deadline:
                break
            time.sleep(0.2)
        if deadline is not None:
            raise KeyboardInterrupt
    finally:
        client.close()
