"""Study logic: seeding, criterion, the sweep's threshold search, the CLI (the Remarks' bounds:
test/controller/test_remarks.py)."""

import json
import subprocess

import numpy as np
import pytest

from heli_robustness.inputs import load_config, load_setup
from heli_robustness.montecarlo import run_montecarlo
from heli_robustness.parallel import run_parallel
from heli_robustness.scoring import criterion
from heli_robustness.sweeps import sweep_thresholds, threshold_from_grid


@pytest.fixture(scope='module')
def setup():
    return load_setup('config/scenarios/paper.yaml')


def test_threshold_from_grid():
    g = np.linspace(0, 1, 5)
    assert threshold_from_grid(g, [1, 1, 1, 0, 0]) == {
        'tolerated': 0.5,
        'first_fail': 0.75,
        'monotone': True,
    }
    assert threshold_from_grid(g, [1, 1, 1, 1, 1])['first_fail'] is None
    assert threshold_from_grid(g, [0, 1, 1, 1, 1])['tolerated'] is None
    assert threshold_from_grid(g, [1, 0, 1, 0, 0])['monotone'] is False


def test_sweep_finds_a_known_threshold_on_a_toy_case():
    """Toy: fault f tolerated while m < thr[f]; one call per round with every fault's grid."""
    thr = {'a': 0.37, 'b': 2.71, 'c': 10.0, 'd': -1.0}
    calls = []

    def evaluate(grids):
        calls.append({f: len(g) for f, g in grids.items()})
        return {f: np.asarray(g) < thr[f] for f, g in grids.items()}

    out = sweep_thresholds(evaluate, {'a': 1.0, 'b': 5.0, 'c': 5.0, 'd': 1.0}, points=11)
    assert len(calls) == 2 and set(calls[1]) == {'a', 'b'}  # only bracketed faults are refined
    for f, hi in (('a', 1.0), ('b', 5.0)):
        res = (hi / 10) / 12  # coarse step / (points + 1)
        assert out[f]['tolerated'] < thr[f] <= out[f]['first_fail']
        assert out[f]['first_fail'] - out[f]['tolerated'] <= res + 1e-12
    assert out['c']['tolerated'] == 5.0 and out['c']['first_fail'] is None
    assert out['d']['tolerated'] is None


def test_criterion():
    t = np.arange(0, 10, 0.5)
    e = np.zeros((t.size, 3, 2))
    e[t >= 6, 1, 0] = 0.2  # run 1 leaves the bound inside the window
    e[2, 2, 1] = 50.0  # run 2 diverges before the window
    c = criterion(t, e, bound=0.1, window_start=5.0, window_end=0.0, divergence=6.0)
    assert c['within'].tolist() == [True, False, False]
    assert c['diverged'].tolist() == [False, False, True]
    np.testing.assert_allclose(c['max_window'][1], [0.2, 0.0])


def test_montecarlo_is_reproducible(setup):
    cfg = load_config()
    cfg.update(
        {
            'study.runs': 3,
            'study.duration': 1.0,
            'study.laws': ['super_twisting'],
            'study.faults': ['none', 'actuator_additive'],
            'criterion.window_start': 0.5,
        }
    )
    a = run_montecarlo(setup, cfg)
    b = run_montecarlo(setup, cfg)
    for f in ('none', 'actuator_additive'):
        for k in ('ISE', 'total_variation', 'max_error_window'):
            np.testing.assert_array_equal(
                a['runs']['super_twisting'][f][k], b['runs']['super_twisting'][f][k]
            )
    np.testing.assert_array_equal(a['factors'], b['factors'])
    cfg['study.seed'] = int(cfg['study.seed']) + 1
    c = run_montecarlo(setup, cfg)
    assert not np.array_equal(
        a['runs']['super_twisting']['none']['ISE'], c['runs']['super_twisting']['none']['ISE']
    )


@pytest.mark.parametrize('max_batch_runs', [1000, 4])
def test_parallel_laws_equal_one_process(setup, max_batch_runs):
    """Work units of one law each, or of one batch (a law and a pack of faults) each."""
    cfg = load_config()
    cfg.update(
        {
            'study.runs': 2,
            'study.duration': 0.5,
            'study.laws': ['super_twisting', 'pid'],
            'study.faults': ['none', 'actuator_multiplicative', 'sensor_additive'],
            'criterion.window_start': 0.25,
            'study.max_batch_runs': max_batch_runs,
        }
    )
    one = run_montecarlo(setup, cfg)
    two = run_parallel(run_montecarlo, setup, cfg, jobs=2)
    assert (
        list(two['cells']) == ['super_twisting', 'pid']
        and two['settings']['laws'] == cfg['study.laws']
    )
    assert two['settings']['faults'] == cfg['study.faults']
    for law in cfg['study.laws']:
        assert list(two['cells'][law]) == cfg['study.faults']
        for f in cfg['study.faults']:
            for k in ('ISE', 'total_variation', 'max_error_window'):
                np.testing.assert_array_equal(one['runs'][law][f][k], two['runs'][law][f][k])
            assert one['cells'][law][f] == two['cells'][law][f]


def test_cli_writes_json_md_png_for_a_tiny_study(tmp_path):
    out = tmp_path / 'study'
    cmd = [
        'heli_montecarlo',
        '--out',
        str(out),
        '--runs',
        '3',
        '--duration',
        '2.0',
        '--window-start',
        '1.5',
        '--laws',
        'super_twisting',
        'reaching_law',
        '--faults',
        'none',
        'actuator_multiplicative',
        'sensor_additive',
        '--sweep-points',
        '3',
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=280)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # progress lines (--jobs 2 by default: one Monte-Carlo batch,
    # or one law's sweeps, per work unit)
    for line in (
        '[batch 1/2] [montecarlo',
        '[batch 2/2] [montecarlo',
        '[law 1/2] [sweep',
        '[law 2/2] [sweep',
    ):
        assert line in proc.stdout, proc.stdout
    doc = json.loads((out / 'report.json').read_text())
    cells = doc['montecarlo']['cells']
    assert set(cells) == {'super_twisting', 'reaching_law'}
    assert set(cells['reaching_law']) == {'none', 'actuator_multiplicative', 'sensor_additive'}
    assert cells['super_twisting']['none']['runs'] == 3
    assert set(doc['sweeps']['laws']['reaching_law']) == {
        'actuator_multiplicative',
        'sensor_additive',
    }
    md = (out / 'report.md').read_text()
    assert 'most robust law' in md and 'largest magnitude each law tolerates' in md
    for png in ('box_ise.png', 'box_total_variation.png', 'tolerance.png'):
        data = (out / 'plots' / png).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n', png
    with np.load(out / 'runs.npz') as z:
        assert z['super_twisting/none/ISE'].shape == (3, 2)


def test_cli_refuses_bad_settings(tmp_path):
    for args, msg in (
        (['--runs', '0'], 'runs'),
        (['--spread', '1.5'], 'spread'),
        (['--laws', 'bang_bang'], 'unknown laws'),
        (['--faults', 'meteor'], 'not defined'),
    ):
        proc = subprocess.run(
            [
                'heli_montecarlo',
                '--out',
                str(tmp_path / 'x'),
                '--duration',
                '1',
                '--window-start',
                '0.5',
                '--no-sweep',
                *args,
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 2, (args, proc.stdout, proc.stderr)
        assert msg in proc.stderr, (args, proc.stderr)


def test_criterion_equals_its_definition_with_nan_and_inf():
    """The one-pass form of criterion() against the flags written out (NaN, inf, windows)."""
    rng = np.random.default_rng(2)
    t = np.arange(400) * 0.005
    e = rng.normal(0.0, 0.05, size=(400, 30, 2))
    e[50, 3, 0] = np.nan
    e[399, 4, 1] = np.inf
    e[10, 5, 0] = -7.0  # beyond the divergence bound
    e[300:, 6, 1] = 0.2  # out of the bound in the window only
    for ws, we in ((1.0, 0.0), (0.0, 1.5), (5.0, 0.0)):
        got = criterion(t, e, bound=0.1, window_start=ws, window_end=we, divergence=6.2832)
        end = t[-1] if we <= 0 else we
        w = (t >= ws) & (t <= end + 1e-12)
        ae = np.abs(e)
        mx = np.max(ae[w], axis=0) if w.any() else np.full((30, 2), np.nan)
        div = ~np.all(np.isfinite(e), axis=(0, 2)) | np.any(
            np.nan_to_num(ae, nan=np.inf) > 6.2832, axis=(0, 2)
        )
        np.testing.assert_array_equal(got['max_window'], mx)
        np.testing.assert_array_equal(got['diverged'], div)
        np.testing.assert_array_equal(got['within'], ~div & np.all(mx < 0.1, axis=-1))
    assert got['diverged'][[3, 4, 5]].all() and not got['diverged'][6]


def test_scoring_in_chunks_equals_scoring_at_once(setup, monkeypatch):
    """run_montecarlo scores a batch SCORE_CHUNK runs at a time:
    the same figures as all at once."""
    from heli_robustness import scoring

    cfg = load_config()
    cfg.update(
        {
            'study.runs': 5,
            'study.duration': 0.5,
            'study.laws': ['reaching_law'],
            'study.faults': ['none', 'sensor_additive'],
            'criterion.window_start': 0.25,
        }
    )
    whole = run_montecarlo(setup, cfg)
    monkeypatch.setattr(scoring, 'SCORE_CHUNK', 2)
    chunked = run_montecarlo(setup, cfg)
    assert chunked['cells'] == whole['cells']
    for f in cfg['study.faults']:
        for k, v in whole['runs']['reaching_law'][f].items():
            np.testing.assert_array_equal(chunked['runs']['reaching_law'][f][k], v, err_msg=k)
