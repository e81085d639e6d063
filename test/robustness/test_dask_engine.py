"""The Monte-Carlo study on a Dask LocalCluster of two workers equals the study in one process."""

import subprocess

import numpy as np
import pytest

from heli_campaign.engine import open_engine
from heli_robustness.inputs import load_config, load_setup
from heli_robustness.montecarlo import run_montecarlo
from heli_robustness.parallel import run_parallel


@pytest.fixture(scope='module')
def setup():
    return load_setup('config/scenarios/paper.yaml')


def _cfg():
    cfg = load_config()
    cfg.update(
        {
            'study.runs': 3,
            'study.duration': 0.6,
            'study.laws': ['reaching_law', 'super_twisting'],
            'study.faults': ['none', 'actuator_additive', 'sensor_multiplicative'],
            'criterion.window_start': 0.3,
            'study.max_batch_runs': 6,
        }
    )
    return cfg


def _same(one, two, cfg):
    assert list(two['cells']) == cfg['study.laws']
    for law in cfg['study.laws']:
        assert list(two['cells'][law]) == cfg['study.faults']
        for f in cfg['study.faults']:
            assert one['cells'][law][f] == two['cells'][law][f]
            for k, v in one['runs'][law][f].items():
                np.testing.assert_array_equal(v, two['runs'][law][f][k], err_msg=f'{law} {f} {k}')


def test_local_cluster_of_two_workers_equals_one_process_bit_for_bit(setup):
    cfg = _cfg()
    one = run_montecarlo(setup, cfg)
    two = run_parallel(run_montecarlo, setup, cfg, jobs=2)
    _same(one, two, cfg)


def test_engine_runs_units_on_two_dask_workers_in_the_given_order():
    import os

    with open_engine(2) as eng:
        assert eng.kind == 'dask' and eng.workers == 2 and eng.address.startswith('tcp://')
        seen = []
        out = eng.map(
            _pid_and_square,
            [(i,) for i in range(6)],
            order=[5, 4, 3, 2, 1, 0],
            done=lambda i, r: seen.append(i),
        )
    assert [r[1] for r in out] == [i * i for i in range(6)]
    assert sorted(seen) == list(range(6))
    assert os.getpid() not in {r[0] for r in out}  # they ran in the workers, not here


def _pid_and_square(i):
    import os

    return os.getpid(), i * i


def test_cli_refuses_an_unreachable_scheduler_with_exit_2(tmp_path, monkeypatch):
    monkeypatch.setenv('HELI_SCHEDULER_TIMEOUT', '1')  # tcp://127.0.0.1:9 never answers
    proc = subprocess.run(
        [
            'heli_montecarlo',
            '--out',
            str(tmp_path / 'x'),
            '--runs',
            '1',
            '--duration',
            '0.2',
            '--window-start',
            '0.1',
            '--no-sweep',
            '--scheduler',
            'tcp://127.0.0.1:9',
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert 'cannot reach the Dask scheduler at tcp://127.0.0.1:9' in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
