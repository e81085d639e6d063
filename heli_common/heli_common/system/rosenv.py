"""The ROS environment of a run: a domain id of its own, localhost-only discovery, a log folder.

Domain ids are leased with an exclusive ``flock`` on a file per id, so concurrent test sessions
and ``heli_experiment --jobs N`` never share a domain. No rclpy import here.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

__all__ = ['DomainLease', 'lease_domain', 'ros_environment']

_LOCK_DIR = Path(tempfile.gettempdir()) / 'heli-ftc-domains'


class DomainLease:
    """An exclusively held ROS domain id; released by :meth:`release` or on process exit."""

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id = domain_id
        self._fd = fd

    def release(self) -> None:
        if self._fd >= 0:
            _touch(self._fd)  # the end of use is what makes an id recently used
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> 'DomainLease':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _touch(fd: int) -> None:
    try:
        os.utime(fd)
    except OSError:
        pass


def _last_used(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return 0.0


def lease_domain(lo: int = 30, hi: int = 100) -> DomainLease:
    """Lease the free ROS domain id in ``[lo, hi]`` that was used least recently.

    Not the first free one: the participants of a run that just ended (above all, killed ones)
    stay in Fast DDS's discovery data for a lease period, and a new run on their domain would
    see their endpoints and services as if they were its own. The lock file's modification
    time records the last use of each id, across processes.

    Raises:
        RuntimeError: every id in the range is held.
    """
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = sorted(range(lo, hi + 1), key=lambda d: (_last_used(_LOCK_DIR / f'{d}.lock'), d))
    for domain in ids:
        fd = os.open(_LOCK_DIR / f'{domain}.lock', os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _touch(fd)
        return DomainLease(domain, fd)
    msg = f'no free ROS domain id in [{lo}, {hi}]'
    raise RuntimeError(msg)


def ros_environment(
    domain_id: int, log_dir: str | os.PathLike | None = None, base: dict[str, str] | None = None
) -> dict[str, str]:
    """Environment for processes of one run: its domain, localhost discovery, logs.

    The transport is the caller's ``HELI_DDS_TRANSPORT`` (default UDP on loopback, which the
    processes set up themselves: :mod:`heli_common.system.ddsconfig`), so killed processes leave
    nothing in /dev/shm unless shared memory was asked for.
    """
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        env['ROS_LOG_DIR'] = str(log_dir)
    return env
