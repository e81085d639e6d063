"""Start and stop heli-ftc console scripts as separate processes (no rclpy, no launch files).

Used by ``heli_experiment`` to bring up the node graph and by the process tests.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Sequence

from heli_common.system.shutdown import DEADLINE_ENV, child_preexec

__all__ = ['NodeProcess', 'find_executable', 'STOP_DEADLINE']

#: Seconds a heli-ftc child has, once told to stop, before it ends itself with SIGALRM: longer
#: than :meth:`NodeProcess.stop` escalates (SIGINT, then SIGTERM and SIGKILL 5 s apart; the
#: runner gives a recorder 30 s) and than test_signals waits before it dumps a hung child's
#: threads, so it only matters for a child whose stop hangs after its parent died (nobody left
#: to SIGKILL it).
STOP_DEADLINE = 90.0


def find_executable(name: str) -> str:
    """Full path of a heli-ftc console script (on PATH after ``source ./env.sh``).

    Raises:
        FileNotFoundError: with a hint to build and source the workspace.
    """
    path = shutil.which(name)
    if path is None:
        msg = f'{name}: not found on PATH (run `make setup` and `source ./env.sh`)'
        raise FileNotFoundError(msg)
    return path


class NodeProcess:
    """One console script in a process group of its own, output to ``log_path``.

    Args:
        exe: console script name (``heli_sim_node``) or path.
        args: command-line arguments (e.g. ``['--ros-args', '-p', 'mode:=lockstep']``).
        env: environment (see :func:`heli_common.system.rosenv.ros_environment`).
        log_path: file receiving stdout and stderr.
        hold_signals: start the child with SIGINT and SIGTERM blocked; a heli-ftc executable
            unblocks them once its stop handlers are in (:mod:`heli_common.system.shutdown`), so a
            :meth:`stop` sent at any moment of its start-up waits until it can be handled
            cleanly, and is never lost. Default: for the heli-ftc console scripts (``heli_*``);
            any other program would never see the signals. Such a child also gets SIGTERM
            when the thread that started it ends (its process dies, even by SIGKILL), exits at
            once if that happened before it could be told, and ends at most ``stop_deadline``
            seconds after it is first told to stop
            (:func:`heli_common.system.shutdown.child_preexec`).
        stop_deadline: see ``hold_signals`` (None: no limit). Start a child from a thread that
            lives as long as the child should (the SIGTERM comes when that thread ends).
    """

    def __init__(
        self,
        exe: str,
        args: Sequence[str] = (),
        env: dict[str, str] | None = None,
        log_path: str | os.PathLike | None = None,
        hold_signals: bool | None = None,
        stop_deadline: float | None = STOP_DEADLINE,
    ) -> None:
        self.name = Path(exe).name
        if hold_signals is None:
            hold_signals = self.name.startswith('heli_')
        self.cmd = [exe if os.sep in exe else find_executable(exe), *args]
        self.log_path = Path(log_path) if log_path else None
        if hold_signals and stop_deadline:
            env = {**(os.environ if env is None else env), DEADLINE_ENV: f'{stop_deadline:g}'}
        self._log = open(self.log_path, 'ab') if self.log_path else subprocess.DEVNULL
        self.proc = subprocess.Popen(
            self.cmd,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=child_preexec() if hold_signals else None,
        )

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def send_signal(self, sig: int) -> None:
        if self.alive():
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout: float = 10.0, sig: int = signal.SIGINT) -> int:
        """Send ``sig`` (SIGINT by default), wait, escalate to SIGTERM then SIGKILL; exit code."""
        for s, t in ((sig, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            self.send_signal(s)
            try:
                self.proc.wait(t)
                break
            except subprocess.TimeoutExpired:
                continue
        self.close_log()
        return self.proc.returncode

    def kill(self) -> None:
        """``kill -9`` the process group (as a crash would)."""
        self.send_signal(signal.SIGKILL)
        self.proc.wait(5.0)
        self.close_log()

    def close_log(self) -> None:
        if self._log not in (None, subprocess.DEVNULL) and not self._log.closed:
            self._log.close()

    def output(self) -> str:
        """What the process printed so far (empty without a log file)."""
        if self.log_path is None or not self.log_path.exists():
            return ''
        return self.log_path.read_text(errors='replace')

    def wait_for_output(self, text: str, timeout: float = 20.0) -> bool:
        """Poll the log until ``text`` appears or the process dies; True if it appeared."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if not self.alive():
                return text in self.output()
            time.sleep(0.05)
        return False

    def __repr__(self) -> str:
        return f'NodeProcess({self.name}, pid={self.proc.pid}, rc={self.proc.poll()})'
