"""heli_experiment --scheduler: the cases run on the workers of a Dask cluster (a LocalCluster of
two worker processes here), each leasing its own domain, and give the local run's metrics bit for
bit; the case folders come back under --out; an unreachable scheduler is one line, exit 2."""

from __future__ import annotations

import json
import subprocess

import pytest

SCENARIO = """name: cluster
defaults:
  mode: lockstep
  duration: 3.0
faults:
  actuator_multiplicative:
    [{target: actuator, model: multiplicative, magnitude: [0.3, 0.3], start: 1.5}]
matrix:
  fault: [actuator_multiplicative]
  law: [super_twisting, reaching_law]
"""
CASES = ['actuator_multiplicative__super_twisting', 'actuator_multiplicative__reaching_law']


def _run(*args: str):
    return subprocess.run(['heli_experiment', *args], capture_output=True, text=True, timeout=600)


@pytest.mark.ros
def test_cases_on_a_dask_cluster_equal_the_local_run_bit_for_bit(tmp_path):
    from distributed import LocalCluster

    scenario = tmp_path / 'cluster.yaml'
    scenario.write_text(SCENARIO)
    on_cluster, local = tmp_path / 'cluster', tmp_path / 'local'
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        memory_limit=0,
        dashboard_address=None,
    ) as cluster:
        run = _run(
            str(scenario), '--out', str(on_cluster), '--scheduler', cluster.scheduler_address
        )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert run.stdout.count(': ok in ') == 2 and ' on ' in run.stdout  # the worker's host
    ref = _run(str(scenario), '--out', str(local), '--jobs', '2')
    assert ref.returncode == 0, ref.stdout[-3000:] + ref.stderr[-3000:]
    for name in CASES:
        got = json.loads((on_cluster / name / 'metrics.json').read_text())
        want = json.loads((local / name / 'metrics.json').read_text())
        assert got.pop('bag') == str(on_cluster / name / 'bag')
        want.pop('bag')
        assert got == want, name
        assert (on_cluster / name / 'bag' / 'metadata.yaml').is_file()
        assert (on_cluster / 'plots').is_dir() and any((on_cluster / 'plots').glob(f'{name}*'))
    report = (on_cluster / 'report.md').read_text()
    assert all(name in report for name in CASES)


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path, monkeypatch):
    monkeypatch.setenv('HELI_SCHEDULER_TIMEOUT', '1')  # tcp://127.0.0.1:9 never answers
    scenario = tmp_path / 'cluster.yaml'
    scenario.write_text(SCENARIO)
    run = _run(str(scenario), '--out', str(tmp_path / 'o'), '--scheduler', 'tcp://127.0.0.1:9')
    assert run.returncode == 2, run.stdout + run.stderr
    assert 'cannot reach the Dask scheduler at tcp://127.0.0.1:9' in run.stderr
    assert 'Traceback' not in run.stderr and len(run.stderr.strip().splitlines()) == 1


@pytest.mark.ros
def test_ctrl_c_tells_the_cluster_cases_to_stop_and_keeps_them(tmp_path):
    import signal
    import tempfile
    import time
    from pathlib import Path

    from distributed import Client, LocalCluster

    scenario = tmp_path / 'long.yaml'
    scenario.write_text(SCENARIO.replace('duration: 3.0', 'duration: 120.0'))
    out = tmp_path / 'o'
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, memory_limit=0, dashboard_address=None
    ) as cluster:
        proc = subprocess.Popen(
            [
                'heli_experiment',
                str(scenario),
                '--out',
                str(out),
                '--scheduler',
                cluster.scheduler_address,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # the worker runs the case in a temporary folder of this machine (remote.remote_case):
        # wait until its graph was unpaused, i.e. the case is running
        pattern = f'heli-case-*/{CASES[0]}/logs/heli_stack.log'

        def running() -> bool:
            logs = Path(tempfile.gettempdir()).glob(pattern)
            return any('paused = False' in p.read_text(errors='replace') for p in logs)

        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not running():
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        assert running(), 'the first case never started on the worker'
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
        with Client(cluster) as client:  # the worker lived through it and takes work
            alive = client.submit(sum, [1, 2]).result(timeout=30)
    assert proc.returncode == 130, stdout[-2000:] + stderr[-2000:]
    assert 'Traceback' not in stderr
    first = out / CASES[0]
    assert (first / 'INTERRUPTED').is_file() and (first / 'bag' / 'metadata.yaml').is_file()
    assert not (out / CASES[1]).exists()  # one worker: the second case never started
    assert f'cut short: {CASES[0]}' in stderr
    assert alive == 3
