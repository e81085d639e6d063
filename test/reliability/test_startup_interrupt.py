"""Ctrl-C in the first 1.5 s of an executable, as a terminal sends it: no traceback, the exit code
the executable documents.

test_signals starts the executables as NodeProcess does, with SIGINT and SIGTERM blocked until
their handlers are in. A user's terminal blocks nothing: here each executable starts with both
signals open, in a session of its own, and its process group gets SIGINT after a delay drawn from
[0, 1.5] s (seeded per executable): while the interpreter starts, the modules import, the DDS
participant comes up. Before the console scripts held the two signals back from their first line
(tools/console_scripts.py) and the batch tools went through an entry point, about 1 such SIGINT in
10 printed a KeyboardInterrupt traceback: through setuptools' wrapper (``from importlib.metadata
import distribution``) for every executable; heli_fdi_eval printed one for every Ctrl-C.

A SIGINT that arrives before the script's first line is the interpreter's business and is only
counted: it kills the process silently (no handler yet), Python aborts its start-up with
"Fatal Python error: init_..." (the signal interrupted ``site`` and its ``.pth`` files), or, for
one that came after ``site``, prints a bare "KeyboardInterrupt" and exits 1 (see
``_interpreter_start``).
"""

from __future__ import annotations

import os
import random
import re
import shutil
import signal
import subprocess
import time
import zlib
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

RUNS = 12  # per executable
AT_ONCE = 3  # runs in flight together
MAX_DELAY = 1.5  # s
EXIT_WITHIN = 60.0  # s after the signal (heli_experiment stops its graph first)

SCENARIO = """\
name: startup
defaults: {mode: lockstep, duration: 30.0}
faults: {none: []}
cases:
  - {name: only, law: super_twisting, fault: none}
"""


def _as_a_terminal_job() -> None:
    """``preexec_fn``: SIGINT and SIGTERM at their defaults and not blocked, as a shell starts a
    foreground job (a background job of a script inherits SIGINT ignored: pytest run with ``&``
    would pass that on, and every signal before the handlers are in would be lost)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, (signal.SIGINT, signal.SIGTERM))


def _interpreter_start(out: str, rc: int | None, script: Path) -> bool:
    """What a SIGINT does before the console script's first statements ran (see the module)."""
    if rc == -signal.SIGINT and not out.strip():
        return True  # no handler yet: killed by the default action
    if out.lstrip().startswith('Fatal Python error: init_'):
        return True  # site (or the standard streams) interrupted
    if rc == 1 and out.strip() == 'KeyboardInterrupt':
        # after site, before the script: CPython's pymain_run_file_obj runs the pending signal
        # handlers (Py_MakePendingCalls) just before it compiles the script, outside any frame:
        # a KeyboardInterrupt without a traceback, and exit 1 (the exit by SIGINT is only for
        # one raised while the script's code runs). Seen once in a CI run, at 0.187 s.
        return True
    # raised by the wrapper's own first lines, before the mask was in: the signal came before
    frames = re.findall(r'File "([^"]+)", line (\d+)', out)
    text = script.read_text().splitlines()
    block = next((i for i, line in enumerate(text, 1) if 'SIG_BLOCK' in line), 0)
    return len(frames) == 1 and Path(frames[0][0]) == script and int(frames[0][1]) <= block


CASES = {
    # executable: (arguments of run i, documented exit codes of an interrupted run)
    'heli_sim_node': (lambda tmp, i: [], {0}),
    'heli_record': (lambda tmp, i: ['-o', str(tmp / f'bag-{i}')], {0}),
    'heli_fault': (lambda tmp, i: ['--timeout', '20', 'list'], {130}),
    'heli_experiment': (
        lambda tmp, i: [str(tmp / 'startup.yaml'), '--out', str(tmp / f'exp-{i}'), '--no-plots'],
        {130},
    ),
    # a batch tool without handling of its own: 130 through heli_common.system.shutdown's entry
    # point
    'heli_fdi_eval': (lambda tmp, i: ['--out', str(tmp / f'fdi-{i}')], {130}),
}


@pytest.mark.parametrize('name', list(CASES))
def test_ctrl_c_while_starting_exits_cleanly(tmp_path, name):
    from heli_common.system.rosenv import lease_domain, ros_environment

    (tmp_path / 'startup.yaml').write_text(SCENARIO)
    argv, expected = CASES[name]
    script = Path(shutil.which(name))
    rng = random.Random(zlib.crc32(name.encode()))
    delays = [rng.uniform(0.0, MAX_DELAY) for _ in range(RUNS)]
    failures, codes, early = [], {}, 0
    with lease_domain() as lease:  # heli_experiment leases one per case itself
        env = ros_environment(lease.domain_id, tmp_path / 'roslog')
        running: list[tuple[int, float, subprocess.Popen, object]] = []
        try:
            for first in range(0, RUNS, AT_ONCE):
                t0 = time.monotonic()
                for i in range(first, min(first + AT_ONCE, RUNS)):
                    log = open(tmp_path / f'{name}-{i}.log', 'wb')
                    # its own group, as a terminal's job
                    proc = subprocess.Popen(
                        [str(script), *argv(tmp_path, i)],
                        env=env,
                        stdout=log,
                        stderr=subprocess.STDOUT,
                        stdin=subprocess.DEVNULL,
                        start_new_session=True,
                        preexec_fn=_as_a_terminal_job,
                    )
                    running.append((i, t0 + delays[i], proc, log))
                for i, at, proc, _ in sorted(running, key=lambda r: r[1]):
                    time.sleep(max(0.0, at - time.monotonic()))
                    try:
                        os.killpg(proc.pid, signal.SIGINT)
                    except ProcessLookupError:  # gone already (then its exit code tells)
                        pass
                for i, at, proc, log in running:
                    try:
                        rc = proc.wait(max(1.0, at + EXIT_WITHIN - time.monotonic()))
                    except subprocess.TimeoutExpired:
                        os.killpg(proc.pid, signal.SIGKILL)
                        proc.wait(10)
                        rc = None
                    log.close()
                    out = (tmp_path / f'{name}-{i}.log').read_text(errors='replace')
                    codes[rc] = codes.get(rc, 0) + 1
                    if _interpreter_start(out, rc, script):
                        early += 1
                        continue
                    why = []
                    if rc not in expected:
                        why.append(f'exit code {rc}, expected {sorted(expected)}')
                    if 'Traceback' in out:
                        why.append('a traceback')
                    if why:
                        failures.append(
                            f'run {i} (SIGINT after {delays[i]:.3f} s): {", ".join(why)}\n'
                            + out[-2000:]
                        )
                running = []
        finally:
            for _, _, proc, log in running:  # an error above: nothing of this test runs on
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait(10)
                log.close()
    print(
        f'\n{name}: {RUNS} runs, exit codes {codes}, {early} stopped by the interpreter '
        'before the first line ran'
    )
    assert not failures, f'{len(failures)} of {RUNS} runs failed:\n' + '\n'.join(failures[:3])
