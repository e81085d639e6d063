"""A lockstep run stalled by the machine (the process stopped for a while) gives the same result.

The sim's lockstep timeout is a wall-clock safety net for a lost answer; a timeout that fires
late because the whole process was not running must not step the plant with a held command
(a loaded machine once made one paper case differ from the next run of it). Here the heli_stack
process of a case is stopped with SIGSTOP for 2.5 s mid-run, then continued: metrics.json and
every ground-truth message are those of an undisturbed run.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

from reliability_util import descendants, wait_until

pytestmark = pytest.mark.ros

SCENARIO = """\
name: stall
defaults: {mode: lockstep, duration: 30.0}
faults:
  act: [{target: actuator, model: multiplicative, magnitude: [0.3, 0.3], start: 10.0}]
cases:
  - {name: c, law: boundary_layer, fault: act}
"""


def _truth(bag: Path) -> list[bytes]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/heli/ground_truth']
        return [bytes(raw) for _c, _t, raw in reader.messages(connections=conns)]


def _metrics(case: Path) -> dict:
    m = json.loads((case / 'metrics.json').read_text())
    m.pop('bag')
    return m


def test_sigstop_mid_run_changes_nothing(tmp_path, ros_env):
    scen = tmp_path / 'stall.yaml'
    scen.write_text(SCENARIO)
    ref = subprocess.run(
        ['heli_experiment', str(scen), '--out', str(tmp_path / 'ref'), '--no-plots'],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert ref.returncode == 0, ref.stdout[-2000:] + ref.stderr[-2000:]
    out = tmp_path / 'stalled'
    log = open(tmp_path / 'experiment.log', 'wb')
    proc = subprocess.Popen(
        ['heli_experiment', str(scen), '--out', str(out), '--no-plots'],
        env=ros_env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        stack_log = out / 'c' / 'logs' / 'heli_stack.log'
        assert wait_until(
            lambda: stack_log.is_file() and 'paused = False' in stack_log.read_text(), timeout=120
        )
        time.sleep(0.5)
        stacks = [pid for pid, v in descendants(proc.pid).items() if 'heli_stack' in v[1]]
        assert len(stacks) == 1
        import os

        os.kill(stacks[0], signal.SIGSTOP)
        time.sleep(2.5)
        os.kill(stacks[0], signal.SIGCONT)
        rc = proc.wait(300)
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    text = stack_log.read_text()
    assert rc == 0, (tmp_path / 'experiment.log').read_text()[-3000:]
    assert 'stop time reached' in text
    assert 'lockstep timeouts: 0' in text, text[-3000:]
    assert _metrics(out / 'c') == _metrics(tmp_path / 'ref' / 'c')
    assert _truth(out / 'c' / 'bag') == _truth(tmp_path / 'ref' / 'c' / 'bag')
    print(
        '\nstalled 2.5 s mid-run: metrics and ground truth identical to the undisturbed run '
        '(without the late-timeout check the sim stepped with a held command: this test failed)'
    )
