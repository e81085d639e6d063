"""heli_montecarlo and heli_fdi_eval run a law's params file as the controller reads it
(``--gains FILE...``, ``--tuned``), say which gains they ran, and refuse with one line a params
file with no section they read (or a scenario whose cases carry gains they would ignore)."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from heli_common.contract.params import load_params_file
from heli_robustness.gains import GainsError, gains_by_law, require_section
from heli_robustness.inputs import load_config, load_setup
from heli_robustness.montecarlo import run_montecarlo
from heli_smc_controller.core import controller_defaults

ROOT = Path(__file__).resolve().parents[2]
OVERLAY = ROOT / 'config' / 'gains' / 'reaching_law.yaml'
#: one fault, few plants: the additive actuator fault the default reaching law loses
QUICK = ['--runs', '6', '--faults', 'actuator_additive', '--no-sweep', '--no-plots', '--jobs', '1']


def _mc(tmp_path, name, *args):
    out = tmp_path / name
    proc = subprocess.run(
        ['heli_montecarlo', '--out', str(out), '--laws', 'reaching_law', *QUICK, *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    return proc, out


def test_montecarlo_runs_the_overlay_and_says_so(tmp_path):
    default, d_out = _mc(tmp_path, 'default')
    tuned, t_out = _mc(tmp_path, 'tuned', '--gains', str(OVERLAY))
    also, a_out = _mc(tmp_path, 'also', '--tuned')
    for p in (default, tuned, also):
        assert p.returncode == 0, p.stdout + p.stderr
    assert 'gains: reaching_law: controller.yaml defaults' in default.stdout
    assert f'gains: reaching_law: {OVERLAY}' in tuned.stdout
    assert 'config/gains/reaching_law.yaml' in also.stdout
    cells = {
        k: json.loads((o / 'report.json').read_text())['montecarlo']['cells']['reaching_law']
        for k, o in (('default', d_out), ('tuned', t_out), ('also', a_out))
    }
    # the overlay's gains are what ran: the same figures as the pure core with them
    values = load_params_file(OVERLAY, 'heli_smc_controller')
    setup = load_setup('config/scenarios/paper.yaml')
    setup.gains = {'reaching_law': {k: v for k, v in values.items() if k != 'law'}}
    cfg = {
        **load_config(),
        'study.runs': 6,
        'study.laws': ['reaching_law'],
        'study.faults': ['actuator_additive'],
    }
    ref = run_montecarlo(setup, cfg, keep_runs=False)['cells']['reaching_law']['actuator_additive']
    for key in ('within_truth', 'diverged'):
        assert cells['tuned']['actuator_additive'][key] == ref[key]
        assert cells['also']['actuator_additive'][key] == ref[key]
    med = cells['tuned']['actuator_additive']['axes']['pitch']['ITAE']['median']
    assert med == pytest.approx(ref['axes']['pitch']['ITAE']['median'], rel=1e-12)
    assert med != cells['default']['actuator_additive']['axes']['pitch']['ITAE']['median']
    md = (t_out / 'report.md').read_text()
    assert f'* reaching_law: {OVERLAY} (' in md and 'reaching_law.xi [' in md
    doc = json.loads((t_out / 'report.json').read_text())
    assert doc['gains']['reaching_law']['files'] == [str(OVERLAY)]


@pytest.mark.parametrize(
    'args, msg',
    [
        # the user's first try (issue 25): an overlay as the study's settings
        (['--config', str(OVERLAY)], 'has no heli_montecarlo section'),
        (['--gains', 'heli_robustness/config/robustness.yaml'], 'has no heli_smc_controller'),
        (['--gains', str(OVERLAY), '--laws', 'pid'], 'sets law reaching_law, which this run'),
        (['--scenario', 'config/scenarios/paper_tuned.yaml'], 'cases set controller gains'),
    ],
)
def test_montecarlo_refuses_what_it_would_ignore_with_one_line(tmp_path, args, msg):
    proc = subprocess.run(
        ['heli_montecarlo', '--out', str(tmp_path / 'x'), *QUICK, *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('heli_montecarlo: ') and msg in lines[0], (
        proc.stderr
    )


def test_gains_files_are_read_as_the_controller_reads_them(tmp_path):
    defaults = controller_defaults()
    common = tmp_path / 'common.yaml'
    common.write_text(
        yaml.safe_dump({'/**': {'ros__parameters': {'differentiator': {'cutoff': [30.0, 30.0]}}}})
    )
    typo = tmp_path / 'typo.yaml'
    typo.write_text(
        yaml.safe_dump({'heli_smc_controller': {'ros__parameters': {'surface': {'cc': [1, 1]}}}})
    )
    got = gains_by_law([common, OVERLAY], ['reaching_law', 'pid'], defaults)
    assert got['pid']['values'] == {'differentiator.cutoff': [30.0, 30.0]}  # no law: every law
    assert got['reaching_law']['files'] == [str(common), str(OVERLAY)]
    assert 'reaching_law.xi' in got['reaching_law']['values']
    with pytest.raises(GainsError, match='surface.cc is not a heli_smc_controller parameter'):
        gains_by_law([typo], ['pid'], defaults)
    assert gains_by_law([OVERLAY], ['pid'], defaults, strict=False) == {}
    with pytest.raises(GainsError, match='has no heli_montecarlo section'):
        require_section(OVERLAY, 'heli_montecarlo')
    require_section(common, 'heli_montecarlo')  # a /** section is read by every node


def test_fdi_eval_takes_the_tuned_gains_and_refuses_a_foreign_file(tmp_path):
    quick = ['--fault', 'actuator_multiplicative', '--reference', 'step', '--fault-time', '1',
             '--after', '1.5', '--fa-loops', '1', '--fa-duration', '2']  # fmt: skip
    out = tmp_path / 'fdi'
    proc = subprocess.run(
        ['heli_fdi_eval', '--out', str(out), '--tuned', *quick],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'config/gains/super_twisting.yaml' in proc.stdout
    md = (out / 'fdi_eval.md').read_text()
    assert 'law super_twisting with ' in md and 'config/gains/super_twisting.yaml' in md
    doc = json.loads((out / 'fdi_eval.json').read_text())
    tuned = load_params_file(ROOT / 'config/gains/super_twisting.yaml', 'heli_smc_controller')
    for k, v in tuned.items():
        assert np.all(np.asarray(doc['controller']['values'][k]) == np.asarray(v))
    # every share and rate of the report carries its interval
    s = doc['summary']
    assert s['detected']['n'] == 1 and len(s['detected']['interval']) == 2
    assert s['false_alarms']['interval'][1] > 0 and '(exact Poisson)' in md
    assert '(Wilson)' in md
    bad = subprocess.run(
        [
            'heli_fdi_eval',
            '--out',
            str(tmp_path / 'x'),
            '--gains',
            'heli_fdi/config/fdi.yaml',
            *quick,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and 'has no heli_smc_controller section' in lines[0], bad.stderr
