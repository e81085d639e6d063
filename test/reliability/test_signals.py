"""Ctrl-C and SIGTERM at any moment of an executable's life: a clean exit, no traceback.

For each executable, 24 runs (12 SIGINT, 12 SIGTERM) get their signal after a random delay
drawn uniformly from [0, 3] s (seeded per executable, so a failure names its delay and can be
replayed): start-up, discovery, the first messages and steady running are all hit. The nodes
run beside a realtime graph on the same domain, so most signals land while messages stream in.
Each run must end with the documented exit code (0; 130 for an interrupted ``heli_experiment``
or ``heli_fault``), print no "Traceback", and a bag it began must open with ``rosbags``.

The processes start as :class:`heli_common.system.procs.NodeProcess` starts them (heli_experiment
does the same): with SIGINT/SIGTERM blocked until the executable's handlers are in, so a signal
sent while the interpreter itself is still starting waits instead of meeting Python's default.
"""

from __future__ import annotations

import random
import signal
import subprocess
import time
import zlib
from pathlib import Path

import pytest

from heli_common.system.procs import NodeProcess

pytestmark = pytest.mark.ros

RUNS = 24  # per executable, half SIGINT and half SIGTERM
AT_ONCE = 4  # runs in flight together (2 cores: start-ups slow each other, on purpose)
MAX_DELAY = 3.0  # s
EXIT_WITHIN = 60.0  # s after the signal (heli_experiment stops its graph: up to 20 s a process)

SCENARIO = """\
name: signals
defaults: {mode: lockstep, duration: 30.0}
faults: {none: []}
cases:
  - {name: only, law: super_twisting, fault: none}
"""


@pytest.fixture(scope='module')
def background(tmp_path_factory):
    """A realtime sim, injector and controller on a domain of their own: the message stream."""
    from heli_common.system.rosenv import lease_domain, ros_environment

    tmp = tmp_path_factory.mktemp('signals')
    lease = lease_domain()
    env = ros_environment(lease.domain_id, tmp / 'roslog')
    procs = [
        NodeProcess(exe, env=env, log_path=tmp / f'{exe}.log')
        for exe in ('heli_sim_node', 'heli_fault_injector', 'heli_smc_controller')
    ]
    assert procs[0].wait_for_output('realtime at', 30), procs[0].output()
    yield env, tmp
    for p in procs:
        p.stop()
    lease.release()


def _bag_opens(path: Path) -> str | None:
    """None if the bag folder is absent or opens and reads; else what is wrong."""
    if not path.exists():
        return None
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            sum(1 for _ in reader.messages())
    except Exception as err:  # noqa: BLE001 - any failure to read is the finding
        return f'{type(err).__name__}: {err}'
    return None


def _trials(name: str, argv, env, tmp: Path, expected: set[int], bag=None) -> None:
    """Run ``RUNS`` signalled runs of ``argv(i)``; assert exit codes, output and bags."""
    rng = random.Random(zlib.crc32(name.encode()))
    plan = [
        (signal.SIGINT if i % 2 == 0 else signal.SIGTERM, rng.uniform(0.0, MAX_DELAY))
        for i in range(RUNS)
    ]
    failures, codes, started = [], {}, []
    try:
        for first in range(0, RUNS, AT_ONCE):
            wave = []
            t0 = time.monotonic()
            for i in range(first, min(first + AT_ONCE, RUNS)):
                sig, delay = plan[i]
                proc = NodeProcess(name, argv(i), env=env, log_path=tmp / f'{name}-{i}.log')
                started.append(proc)
                wave.append((i, sig, delay, proc, t0 + delay))
            for i, sig, delay, proc, at in sorted(wave, key=lambda w: w[4]):
                time.sleep(max(0.0, at - time.monotonic()))
                proc.send_signal(sig)
            for i, sig, delay, proc, at in wave:
                try:
                    rc = proc.proc.wait(max(1.0, at + EXIT_WITHIN - time.monotonic()))
                except subprocess.TimeoutExpired:  # no exit: a failure; keep its thread stacks
                    proc.send_signal(signal.SIGABRT)  # faulthandler (the EventsExecutor has it)
                    try:
                        proc.proc.wait(5.0)
                    except subprocess.TimeoutExpired:
                        proc.kill()
                    rc = None
                proc.close_log()
                out = proc.output()
                codes[rc] = codes.get(rc, 0) + 1
                why = []
                if rc not in expected:
                    why.append(f'exit code {rc}, expected {sorted(expected)}')
                if 'Traceback' in out:
                    why.append('a traceback')
                if bag is not None:
                    broken = _bag_opens(bag(i))
                    if broken:
                        why.append(f'bag {bag(i)} does not open: {broken}')
                if why:
                    failures.append(
                        f'run {i} ({signal.Signals(sig).name} after {delay:.3f} s): '
                        + ', '.join(why)
                        + '\n'
                        + out[-1500:]
                    )
    finally:  # the test timed out (pytest-timeout) or failed: nothing it started runs on
        for proc in started:
            if proc.alive():
                proc.kill()
    print(f'\n{name}: {RUNS} runs, exit codes {codes}')
    assert not failures, f'{len(failures)} of {RUNS} runs failed:\n' + '\n'.join(failures[:3])


@pytest.mark.parametrize(
    'name', ['heli_sim_node', 'heli_fault_injector', 'heli_smc_controller', 'heli_fdi_node']
)
def test_node_exits_cleanly_on_a_signal_at_any_moment(background, name):
    env, tmp = background
    _trials(name, lambda i: [], env, tmp, {0})


def test_heli_record_exits_cleanly_and_closes_its_bag(background):
    env, tmp = background
    bag = lambda i: tmp / f'record-{i}'  # noqa: E731
    _trials('heli_record', lambda i: ['-o', str(bag(i))], env, tmp, {0}, bag=bag)


def test_heli_stack_exits_cleanly_and_closes_its_bag(background):
    env, tmp = background
    bag = lambda i: tmp / f'stack-{i}'  # noqa: E731
    _trials(
        'heli_stack',
        lambda i: ['--nodes', 'record,sim,injector,controller', '--record-output', str(bag(i))],
        env,
        tmp,
        {0},
        bag=bag,
    )


def test_heli_fault_exits_130_when_interrupted_waiting(tmp_path):
    # a domain with no injector: the client waits for the service (10 s) and is interrupted
    from heli_common.system.rosenv import lease_domain, ros_environment

    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp_path / 'roslog')
        _trials('heli_fault', lambda i: ['--timeout', '10', 'list'], env, tmp_path, {130})


def test_heli_experiment_exits_130_when_interrupted(tmp_path):
    from heli_common.system.rosenv import ros_environment

    scen = tmp_path / 'signals.yaml'
    scen.write_text(SCENARIO)
    env = ros_environment(0, tmp_path / 'roslog')  # the runner leases a domain per case
    _trials(
        'heli_experiment',
        lambda i: [str(scen), '--out', str(tmp_path / f'exp-{i}'), '--no-plots'],
        env,
        tmp_path,
        {130},
        bag=lambda i: tmp_path / f'exp-{i}' / 'only' / 'bag',
    )
