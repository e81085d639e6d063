"""However heli_experiment stops, no process it started runs on.

A fresh-clone CI run found a lockstep ``heli_stack`` of test_signals still running, orphaned
(parent pid 1), 27 minutes after the run: paused, it would have waited for ever. Each case here
runs a long lockstep case, waits until its graph runs (the stack's log says the sim was
unpaused), takes the list of every descendant process (before the stop: an orphan is re-parented
to pid 1 and no longer found under its starter), stops heli_experiment one way, and checks that
none of them is still running 45 s later. What each way relies on:

* Ctrl-C to its process group (a terminal), SIGINT to its pid, SIGTERM to its pid: its own
  stop path (heli_experiment.runner: SIGINT, then SIGTERM and SIGKILL, to every process).
* its parent killed with SIGKILL (the shell, the script or the test that started it): the
  death signal it asks for at start-up (heli_common.system.shutdown.stop_with_parent), a stop
  request like Ctrl-C; before, it ran its whole scenario on, orphaned.
* kill -9 of heli_experiment itself: nothing of it runs any more; each child dies on its own,
  by the SIGTERM the kernel sends it when its starter dies (PR_SET_PDEATHSIG, set by
  heli_common.system.shutdown.child_preexec), which closes its bag.

Two tests of NodeProcess follow. One kills the starter between the fork and the child's program,
deterministically (an ``os.register_at_fork`` hook in the child kills its parent before the
death signal is set): the child must not run on. The first version set the death signal after
importing ctypes in the child, 5-30 ms after the fork, and never looked whether the parent was
still there. The other checks the stop deadline: a child told to stop ends by it, whatever its
stop is still doing (a child whose starter died while it was stopping gets no SIGKILL).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from reliability_util import descendants, process, still_running, wait_until

pytestmark = pytest.mark.ros

SCENARIO = """\
name: orphans
defaults: {mode: lockstep, duration: 3000.0}
faults: {none: []}
cases:
  - {name: only, law: super_twisting, fault: none}
"""
GONE_WITHIN = 45.0  # s: heli_experiment escalates to SIGKILL after 20 s a process

#: an intermediate parent, as a shell or a script that started heli_experiment
PARENT = 'import subprocess, sys; sys.exit(subprocess.call(sys.argv[1:]))'


def _kill_left(procs: dict[int, tuple[str, str]]) -> None:
    """SIGKILL whatever of ``procs`` still runs: a failing case leaves nothing behind."""
    for line in still_running(procs):
        try:
            os.kill(int(line.split()[0]), signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.mark.parametrize(
    'how', ['ctrl-c-to-group', 'sigint-to-pid', 'sigterm', 'parent-sigkill', 'kill-9']
)
def test_nothing_runs_on_after_heli_experiment_stops(tmp_path, how):
    from heli_common.system.rosenv import ros_environment

    scen = tmp_path / 'orphans.yaml'
    scen.write_text(SCENARIO)
    out = tmp_path / 'out'
    env = ros_environment(0, tmp_path / 'roslog')  # the runner leases a domain per case
    cmd = ['heli_experiment', str(scen), '--out', str(out), '--no-plots']
    if how == 'parent-sigkill':
        cmd = [sys.executable, '-c', PARENT, *cmd]
    log = open(tmp_path / 'experiment.log', 'wb')
    # its own process group, as a terminal's job
    proc = subprocess.Popen(
        cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )
    stack_log = out / 'only' / 'logs' / 'heli_stack.log'
    kids: dict[int, tuple[str, str]] = {}
    try:
        assert wait_until(
            lambda: stack_log.is_file() and 'paused = False' in stack_log.read_text(),
            timeout=120,
        ), (tmp_path / 'experiment.log').read_text()[-3000:]
        kids = descendants(proc.pid)
        assert any('heli_stack' in line for _, line in kids.values()), kids
        signals = {
            'ctrl-c-to-group': lambda: os.killpg(proc.pid, signal.SIGINT),
            'sigint-to-pid': lambda: os.kill(proc.pid, signal.SIGINT),
            'sigterm': lambda: os.kill(proc.pid, signal.SIGTERM),
            'parent-sigkill': lambda: os.kill(proc.pid, signal.SIGKILL),
            'kill-9': lambda: os.kill(proc.pid, signal.SIGKILL),
        }
        t0 = time.monotonic()
        signals[how]()
        rc = proc.wait(GONE_WITHIN)
        gone = wait_until(lambda: not still_running(kids), timeout=GONE_WITHIN)
        stop_s = time.monotonic() - t0
        left = still_running(kids)
    finally:
        _kill_left(kids)
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        log.close()
    text = (tmp_path / 'experiment.log').read_text()
    assert gone, f'running {GONE_WITHIN:.0f} s after the stop ({how}): {left}\n' + text[-2000:]
    expected = {'parent-sigkill': -signal.SIGKILL, 'kill-9': -signal.SIGKILL}.get(how, 130)
    assert rc == expected, text[-3000:]
    # every way stops the stack with a signal it handles: the bag is closed, not cut
    assert (out / 'only' / 'bag' / 'metadata.yaml').is_file(), stack_log.read_text()[-2000:]
    print(f'\n{how}: {len(kids)} descendants, all gone {stop_s:.1f} s after the stop')


#: run in a parent that dies between the fork of a NodeProcess and its child's program
RACE = """\
import os, signal, sys, time
from heli_common.system.procs import NodeProcess

parent = os.getpid()

def starter_dies():  # in the child, before NodeProcess's preexec_fn: the parent is killed
    open(sys.argv[2], 'w').write(str(os.getpid()))
    os.kill(parent, signal.SIGKILL)
    while os.getppid() == parent:
        time.sleep(0.001)

os.register_at_fork(after_in_child=starter_dies)
NodeProcess(sys.argv[1], log_path=sys.argv[3])
"""


def test_a_child_whose_starter_died_before_it_could_be_told_does_not_run_on(tmp_path):
    from heli_common.system.rosenv import lease_domain, ros_environment

    pid_file = tmp_path / 'child.pid'
    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp_path / 'roslog')
        parent = subprocess.run(
            [
                sys.executable,
                '-c',
                RACE,
                'heli_fault_injector',
                str(pid_file),
                str(tmp_path / 'injector.log'),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert parent.returncode == -signal.SIGKILL, parent.stderr
        procs = process(int(pid_file.read_text()))
        try:
            gone = wait_until(lambda: not still_running(procs), timeout=20)
        finally:
            _kill_left(procs)
    log = tmp_path / 'injector.log'
    assert gone, 'the child runs on, orphaned:\n' + (log.read_text() if log.exists() else '')


def test_a_child_told_to_stop_ends_by_its_deadline_whatever_it_is_doing(tmp_path):
    """The last guarantee for a child whose starter died while it was stopping (no SIGKILL will
    ever come): once told to stop it ends at most ``stop_deadline`` s later, by the kernel's
    SIGALRM, even if its stop hangs in C code. Here the stop is simply longer than the deadline:
    a node stopped during its start-up still waits until its DDS participant is 2 s old before
    it destroys it (heli_common.runtime.node_main.settle_discovery)."""
    from heli_common.system.procs import NodeProcess
    from heli_common.system.rosenv import lease_domain, ros_environment

    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp_path / 'roslog')
        sim = NodeProcess(
            'heli_sim_node', env=env, log_path=tmp_path / 'sim.log', stop_deadline=0.5
        )
        try:
            # held back until its handlers are in: the stop request comes then
            sim.send_signal(signal.SIGINT)
            rc = sim.proc.wait(30)
        finally:
            if sim.alive():
                sim.kill()
            sim.close_log()
    assert rc == -signal.SIGALRM, f'exit {rc}\n' + sim.output()[-2000:]
