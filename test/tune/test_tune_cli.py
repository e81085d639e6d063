"""heli_tune as a command: outputs of a quick run, one-line errors, Ctrl-C keeping the storage."""

import json
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from heli_common.contract.params import load_params_file
from tune_fixtures import SCENARIO


def _files(tmp_path):
    scen = tmp_path / 'scenario.yaml'
    scen.write_text(yaml.safe_dump(SCENARIO))
    conf = tmp_path / 'tune.yaml'
    conf.write_text(
        yaml.safe_dump(
            {
                'heli_tune': {
                    'ros__parameters': {
                        'criterion': {'window_start': 4.0},
                        'constraints': {'max_saturation': 0.15},
                        'search': {'startup': 4},
                        'envelope': {
                            'duration': 5.0,
                            'runs': 2,
                            'faults': ['none', 'actuator_multiplicative', 'sensor_additive'],
                        },
                        'validation': {'runs': 6, 'rule': 'share'},
                        'montecarlo': {'bootstrap': 200},
                        'sensitivity': {'budgets': [2], 'envelope_runs': [1]},
                    }
                }
            }
        )
    )
    return ['--scenario', str(scen), '--config', str(conf)]


def test_quick_run_writes_overlays_report_and_plots(tmp_path):
    out, gains = tmp_path / 'out', tmp_path / 'gains'
    scen = tmp_path / 'tuned.yaml'
    cmd = [
        'heli_tune',
        *_files(tmp_path),
        '--laws',
        'reaching_law',
        'super_twisting',
        'pid',
        '--budget',
        '4',
        '--out',
        str(out),
        '--gains-dir',
        str(gains),
        '--mc-runs',
        '5',
        '--workers',
        '2',
        '--tuned-scenario',
        str(scen),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert '[tune reaching_law 4/4]' in proc.stdout and '[tune pid 2/4]' in proc.stdout
    assert 'engine dask with 2 worker(s)' in proc.stdout
    assert 'validation set 6 plants × 3 faults × 2 delays' in proc.stdout
    assert '[envelope 1] [tune super_twisting 4/4]' in proc.stdout  # the sensitivity study
    for law in ('reaching_law', 'super_twisting', 'pid'):
        values = load_params_file(gains / f'{law}.yaml', 'heli_smc_controller')
        assert values['law'] == law
        doc = json.loads((out / 'tune.json').read_text())['laws'][law]
        for name, v in doc['gains'].items():
            assert values[name] == v
        assert (out / law / 'study.journal').stat().st_size > 0
        assert (out / 'plots' / f'pareto_{law}.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert (out / 'plots' / 'convergence.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # the scenario at the tuned gains: every case of the source, with its law's overlay
    from heli_campaign.scenario import load_scenario

    _, cases = load_scenario(scen)
    assert {c.fault for c in cases} == {'none', 'actuator_multiplicative', 'sensor_additive'}
    for c in cases:
        if c.law in ('reaching_law', 'super_twisting', 'pid'):
            tuned = load_params_file(gains / f'{c.law}.yaml', 'heli_smc_controller')
            assert all(
                c.params['heli_smc_controller'][k] == v for k, v in tuned.items() if k != 'law'
            )
    md = (out / 'report.md').read_text()
    for text in (
        '## reaching_law',
        r'Remark 2: ξ > l\|q/J\|',
        r'corrected: ξ > l/(1 − l)·\|q/J\|',
        '## Monte-Carlo: share of 5 plants within the bound, default → tuned',
        '## Envelope → validation → Monte-Carlo: the lowest share within the bound',
        'the validation set it was checked on (6 other plants, seed 11)',
        '## Sensitivity of the verdicts',
        '| **budget 4, envelope 2** (main) |',
        '| budget 2, envelope 1 |',
        '| main gains, command 2 samples late |',
        '| **stability** |',
    ):
        assert text in md, text
    # every share in the report carries its interval: 5 of 5 plants is [56.6, 100.0]
    doc = json.loads((out / 'tune.json').read_text())
    mc = doc['montecarlo']
    for law, cells in mc['tuned'].items():
        for f, c in cells.items():
            from heli_robustness.stats import fmt_share

            assert fmt_share(c['k'], c['n']) in md, (law, f)
    claims = [v['claim'][:3] for v in doc['verdicts']]
    assert claims == ['(a)', '(b)', '(c)']
    for v in doc['verdicts']:
        assert v['verdict'] in md
    sens = doc['sensitivity']
    assert len(sens['variants']) == 5 and sens['laws'] == ['reaching_law', 'super_twisting']
    assert set(sens['fragile']) == {v['claim'] for v in doc['verdicts']}
    for law in ('reaching_law', 'super_twisting', 'pid'):
        val = doc['laws'][law]['validation']
        assert val['passed'] in (True, False) and val['lowest']['n'] == 6
        if not val['passed']:
            assert f'**{law}: no candidate passed validation**' in md
    with np.load(out / 'montecarlo.npz') as z:
        assert z['tuned/super_twisting/none/itae'].shape == (5,)
    # tuned gains within 5 % of a range's end are named (the search stopped at a bound)
    from heli_tune.report import at_edge

    tune = json.loads((out / 'tune.json').read_text())['laws']
    edges = [
        f'`{r["name"]}` {("pitch", "yaw")[a]}'
        for law in ('reaching_law', 'super_twisting', 'pid')
        for r in tune[law]['ranges']
        for a in at_edge(tune[law]['gains'][r['name']], r['low'], r['high'], r['log'])
    ]
    assert ('**At the edge of its range**' in md) == bool(edges)
    assert all(e in md for e in edges), edges


@pytest.mark.parametrize(
    'args, msg',
    [
        (['--budget', '0'], 'search.budget must be >= 1'),
        (['--laws', 'bang_bang'], 'unknown laws'),
        (['--faults', 'meteor'], 'not defined'),
        (['--runs', 'x'], "invalid int value: 'x'"),
        (
            ['--scheduler', 'tcp://127.0.0.1:9', '--budget', '1'],
            'cannot reach the Dask scheduler at tcp://127.0.0.1:9',
        ),
        (['--validation-runs', '-1'], 'validation.runs must be >= 0'),
        # a controller overlay given as heli_tune's settings, and the other way round
        (['--config', 'config/gains/reaching_law.yaml'], 'has no heli_tune section'),
        (['--start', 'heli_tune/config/tune.yaml'], 'has no heli_smc_controller section'),
    ],
)
def test_bad_arguments_exit_2_with_one_line(tmp_path, monkeypatch, args, msg):
    monkeypatch.setenv('HELI_SCHEDULER_TIMEOUT', '1')  # tcp://127.0.0.1:9 never answers
    proc = subprocess.run(
        [
            'heli_tune',
            '--out',
            str(tmp_path / 'o'),
            '--gains-dir',
            str(tmp_path / 'g'),
            '--tuned-scenario',
            '',
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('heli_tune: ') and msg in lines[0], proc.stderr


def test_ctrl_c_stops_cleanly_and_a_rerun_resumes(tmp_path):
    out = tmp_path / 'out'
    base = [
        'heli_tune',
        *_files(tmp_path),
        '--laws',
        'reaching_law',
        '--out',
        str(out),
        '--gains-dir',
        str(tmp_path / 'g'),
        '--mc-runs',
        '0',
        '--no-plots',
        '--workers',
        '1',
        '--tuned-scenario',
        '',
    ]
    # started as a background job of a script starts it: SIGINT ignored (the shell does that
    # without job control, and Python then keeps it so); heli_tune must still stop on it
    proc = subprocess.Popen(
        [*base, '--budget', '500'],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    try:
        line = ''
        end = time.monotonic() + 120
        while '[tune reaching_law 4/500]' not in line and time.monotonic() < end:
            line = proc.stdout.readline()  # blocks until a progress line: one per round
            assert line or proc.poll() is None, proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert 'interrupted; finished candidates are kept in' in err and 'Traceback' not in err
    journal = out / 'reaching_law' / 'study.journal'
    assert journal.stat().st_size > 0
    again = subprocess.run([*base, '--budget', '6'], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stdout + again.stderr
    rounds = [ln for ln in again.stdout.splitlines() if ln.startswith('[tune reaching_law ')]
    assert rounds and rounds[-1].startswith('[tune reaching_law 6/6]')
    assert len(rounds) < 3, again.stdout  # resumed from the stored candidates, not from 0
