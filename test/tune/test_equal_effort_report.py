"""The "Equal tuning effort" section heli_experiment's report writes for paper_tuned.yaml cases."""

import json

import yaml

from heli_campaign.scenario import load_scenario
from heli_experiment.report import write_report
from heli_tune.scenario import tuned_scenario

GAINS = {
    'reaching_law': {'reaching_law.xi': [25.0, 12.0]},
    'paper_super_twisting': {'paper_super_twisting.xi': [20.0, 9.0]},
    'super_twisting': {'super_twisting.k2': [30.0, 15.0]},
}


def _metrics(case, iae_post, tv, ise):
    ax = {
        'truth': {'ISE': ise, 'IAE': 1.0, 'ITSE': 1.0, 'ITAE': 1.0},
        'truth_samples': {'ISE': 200 * ise, 'IAE': 1.0, 'ITSE': 1.0, 'ITAE': 1.0},
        'truth_post_fault': {'ISE': 1.0, 'IAE': iae_post},
        'measured_post_fault': {'ISE': 1.0, 'IAE': iae_post},
        'measured': {'ISE': ise},
        'step': {},
    }
    return {
        'case': case.name,
        'law': case.law,
        'samples': 10000,
        'dt': 0.005,
        'axes': {'pitch': ax, 'yaw': ax},
        'control': {
            'pitch': {'total_variation': tv, 'saturated_fraction': 0.0},
            'yaw': {'total_variation': tv, 'saturated_fraction': 0.0},
        },
    }


def test_tuned_scenario_report_has_verdicts(tmp_path):
    doc = tuned_scenario('config/scenarios/paper.yaml', GAINS)
    path = tmp_path / 'paper_tuned.yaml'
    path.write_text(yaml.safe_dump(doc))
    _, cases = load_scenario(path)
    assert len(cases) == 41
    assert {c.tags['gains'] for c in cases if c.law in GAINS} == {'tuned'}
    assert {c.tags['gains'] for c in cases if c.law not in GAINS} == {'default'}
    st = next(c for c in cases if c.law == 'super_twisting' and c.fault == 'none')
    assert st.params['heli_smc_controller']['super_twisting.k2'] == [30.0, 15.0]
    out = tmp_path / 'run'
    for c in cases:
        # eq 30 loses the additive actuator fault (mean |e| 0.5 rad over the 25 s after it);
        # Levant's super-twisting chatters least and tracks best; eq 30 chatters most
        lost = c.law == 'paper_super_twisting' and c.fault == 'actuator_additive'
        tv = {'super_twisting': 50.0, 'paper_super_twisting': 900.0}.get(c.law, 500.0)
        ise = {'super_twisting': 0.5}.get(c.law, 1.0)
        (out / c.name).mkdir(parents=True)
        (out / c.name / 'metrics.json').write_text(
            json.dumps(_metrics(c, 12.5 if lost else 0.25, tv, ise))
        )
    md = write_report(out, doc, cases, [], str(path)).read_text()
    sec = md.split('## Equal tuning effort', 1)[1].split('\n## ', 1)[0]
    assert '| (a) both SMC laws tolerate all six faults' in sec
    assert (
        '**holds only if "super-twisting" is Levant\'s algorithm (super_twisting), not eq 30**'
        in sec
    )
    assert (
        'paper_super_twisting: fails actuator_additive' in sec
        and 'reaching_law: all tolerated' in sec
    )
    assert (
        '(b) super-twisting chatters less (TV V_p + V_y, V) | '
        '**holds only if "super-twisting" is super_twisting**' in sec
    )
    assert (
        '(c) super-twisting tracks better' in sec
        and 'super_twisting lower under 7/7 faults' in sec
    )
    # one deterministic run per cell: equal ISE (eq 30 and the reaching law) is marked as
    # within the fourth digit, and the note says what such a difference means
    assert 'none 2 vs 2 ≈' in sec and 'none 1 vs 2,' in sec  # θ + ψ
    assert 'one deterministic run on the nominal plant' in sec and 'runs/tune/report.md' in sec


def test_missing_cases_are_not_judged(tmp_path):
    doc = tuned_scenario('config/scenarios/paper.yaml', GAINS)
    path = tmp_path / 'paper_tuned.yaml'
    path.write_text(yaml.safe_dump(doc))
    _, cases = load_scenario(path)
    out = tmp_path / 'run'
    ran = [
        c
        for c in cases
        if c.fault == 'actuator_additive' and c.law in ('reaching_law', 'super_twisting')
    ]
    for c in ran:
        (out / c.name).mkdir(parents=True)
        (out / c.name / 'metrics.json').write_text(json.dumps(_metrics(c, 0.25, 10.0, 1.0)))
    md = write_report(out, doc, cases, [], str(path)).read_text()
    sec = md.split('## Equal tuning effort', 1)[1].split('\n## ', 1)[0]
    assert sec.count('**not judged (cases missing)**') == 3, sec
    assert 'reaching_law: none failed so far [cases missing]' in sec
