"""``heli_experiment --scheduler tcp://HOST:8786``: the cases run on the workers of a Dask cluster.

Each case is one work unit of the Dask engine the studies use (:mod:`heli_campaign.engine`). On
its worker it runs as with ``--jobs`` (:func:`heli_experiment.case.run_one` starts the node graph
from the entry points on a ROS domain id that it leases on that machine; discovery is
localhost-only, so cases on other machines never meet), into a temporary folder; the worker sends
back the result and the case folder (bag, metrics.json, logs, plots) as one tar archive, which
this process unpacks under ``--out``. No shared file system is needed; every worker needs this
workspace installed and sourced (``source ./env.sh`` before ``dask worker``, see the README).

A Ctrl-C (or SIGTERM) here sets the engine's :class:`~heli_campaign.engine.StopFlag`, which the
running cases poll: they stop their graphs and come back ``interrupted`` (their folders kept);
the cases not yet started do not start.
"""

from __future__ import annotations

import io
import socket
import tarfile
import tempfile
import threading
from pathlib import Path
from typing import Callable

from heli_campaign.engine import StopFlag, open_engine
from heli_experiment.case import run_one
from heli_experiment.scoring import write_metrics

__all__ = ['run_on_cluster', 'remote_case']

#: s the running cases get after a Ctrl-C to stop their graphs and come back
STOP_GRACE = 120.0


class _Silent:
    """The progress sink of a case on a worker (the client prints one line per finished case)."""

    def status(self, name: str, text: str) -> None:
        pass


def remote_case(case, args, flag: StopFlag) -> tuple[dict | None, bytes, str]:
    """On a worker: run ``case``, return (result, the case folder and plots as tar, host);
    (None, b'', host) if the run was stopped before the case began."""
    if flag.is_set():
        return None, b'', socket.gethostname()  # the run was stopped before this case began
    stop = threading.Event()
    with flag.watch(stop), tempfile.TemporaryDirectory(prefix='heli-case-') as tmp:
        out = Path(tmp)
        (out / case.name).mkdir()
        result = run_one(case, out, _Silent(), stop, args)
        buf = io.BytesIO()
        with tarfile.open(fileobj=buf, mode='w:gz') as tar:
            for path in sorted(out.iterdir()):
                tar.add(path, arcname=path.name)
        return result, buf.getvalue(), socket.gethostname()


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
        heli_campaign.engine.EngineError: the scheduler cannot be reached.
        KeyboardInterrupt: ``stop`` was set; the running cases were told to stop first.
    """

    def failed(i: int, err: Exception) -> tuple[dict, bytes, str]:
        """A worker's failure is the case's."""
        result = {
            'name': cases[i].name,
            'status': 'failed',
            'wall_time': 0.0,
            'message': f'on the cluster: {type(err).__name__}: {err}',
        }
        return result, b'', '?'

    def done(_i: int, got: tuple[dict | None, bytes, str]) -> None:
        result, data, host = got
        if result is None:
            return  # not started before the stop
        if data:
            _unpack(data, out, result)
        finished(result, host)

    with open_engine(1, scheduler=address) as eng:
        flag = eng.stop_flag()
        eng.map(
            remote_case,
            [(c, args, flag) for c in cases],
            done=done,
            on_error=failed,
            stop=stop,
            grace=STOP_GRACE,
        )
