"""Validation inside the search, on the small problem: candidates screened on other plants,
the tuned gains validated in full (and checked again from scratch), a smaller budget giving
what a run with that budget gives, a law that cannot pass said so."""

import pytest

from heli_campaign.engine import open_engine
from heli_tune.envelope import allowed_failures, build_envelope, group_key, simulate_groups
from heli_tune.search import VALIDATION, select, trial_gains, tune_law
from heli_tune.validation import violation
from tune_fixtures import BAD_START, small_problem

VRUNS = 12


def _run(tmp_path, eng, budget, name, **overrides):
    cfg, env, rngs = small_problem(
        tmp_path, **{'validation.runs': VRUNS, 'validation.candidates': 8, **overrides}
    )
    # 12 plants cannot show 99 % with confidence (rule interval): the bare share decides here
    venv = build_envelope(
        env.setup, cfg, runs=VRUNS, seed=int(cfg['validation.seed']), rule='share'
    )
    res = tune_law(
        'reaching_law',
        env,
        cfg,
        rngs,
        BAD_START,
        eng,
        out=tmp_path / name,
        budget=budget,
        venv=venv,
        progress=lambda _m: None,
    )
    return cfg, env, venv, rngs, res


def _all_groups(venv, law, gains):
    keys = [(f, d) for d in (0, venv.delay) for f in venv.faults]
    return simulate_groups(venv, law, gains, keys)


def test_screened_in_the_search_and_the_tuned_gains_pass_on_other_plants(tmp_path):
    with open_engine(1) as eng:
        cfg, env, venv, rngs, res = _run(tmp_path, eng, 14, 's')
        sel = select(res['study'], 'reaching_law', venv, cfg, rngs, eng, progress=lambda _m: None)
    trials = [t for t in res['study'].trials if t.state.name == 'COMPLETE']
    screened = [t for t in trials if t.user_attrs.get('validation')]
    assert screened and res['screened'] == len(screened)
    for t in trials:
        rec = t.user_attrs.get('validation')
        cons = t.constraints  # the sampler's view: the envelope's three, then the screening
        assert cons[VALIDATION] == pytest.approx(violation(rec)), t.number
        assert set(cons) == {'within', 'within_delayed', 'saturation', VALIDATION}
        if rec:
            assert t.user_attrs['feasible'], 'only candidates meeting the envelope are screened'
            g = rec['groups'][rec['order'][0]]
            assert (rec['failed'] is None) == (g['fail'] <= allowed_failures(VRUNS, 0.99))
    # screening only ever improves: each one screened had a lower J than every earlier pass
    best = None
    for t in sorted(screened, key=lambda t: t.number):
        assert best is None or t.value < best
        if t.user_attrs['validation']['failed'] is None:
            best = t.value
    assert sel['passed'], sel['validated']
    # the tuned gains, simulated again from scratch on the validation set, meet every
    # constraint there (the rule's own claim), and they are the lowest J that does among the
    # candidates it validated
    again = _all_groups(venv, 'reaching_law', trial_gains(sel['best'], rngs))
    assert set(again) == {group_key(f, d) for d in (0, venv.delay) for f in venv.faults}
    assert all(g['fail'] == 0 for g in again.values()), again  # 12 runs: none may miss
    assert sum(again[group_key(f, 0)]['sat'] for f in venv.faults) / 3 <= venv.max_saturation
    for g, want in again.items():
        assert sel['validation']['groups'][g]['within'] == want['within']
    failed = [v for v in sel['validated'] if not v['passed']]
    assert all(v['objective'] <= sel['best'].value for v in failed)
    for t in trials:  # every candidate skipped for a failed screening does fail there
        rec = t.user_attrs.get('validation')
        if rec and rec['failed'] not in (None, 'saturation'):
            f, d = rec['failed'].rsplit('@', 1)
            redo = simulate_groups(venv, 'reaching_law', trial_gains(t, rngs), [(f, int(d))])
            assert redo[rec['failed']]['fail'] > 0


def test_a_smaller_budget_is_the_start_of_the_same_study(tmp_path):
    """select(budget=N) on a longer study gives what a run with budget N gives."""
    with open_engine(1) as eng:
        cfg, _, venv, rngs, long = _run(tmp_path, eng, 12, 'long')
        cut = select(
            long['study'], 'reaching_law', venv, cfg, rngs, eng, budget=8, progress=lambda _m: None
        )
        _, _, _, _, short = _run(tmp_path, eng, 8, 'short')
        full = select(
            short['study'], 'reaching_law', venv, cfg, rngs, eng, progress=lambda _m: None
        )
    assert cut['best'].number == full['best'].number < 8
    assert cut['best'].params == full['best'].params
    assert cut['passed'] == full['passed']
    assert cut['validated'] == full['validated']
    # and the records are kept in the study: selecting again runs nothing new
    lines = []
    with open_engine(1) as eng:
        again = select(
            long['study'], 'reaching_law', venv, cfg, rngs, eng, budget=8, progress=lines.append
        )
    assert lines == [] and again['best'].number == cut['best'].number


def test_a_law_that_cannot_pass_is_reported_with_its_best_share(tmp_path):
    """Switching gains too small for the loss of 30 % of the actuator on the validation set's
    plants (the ranges allow nothing else): no candidate passes; the least violating one is
    kept, with its share, and the constraint tells the sampler."""
    ranges = tmp_path / 'small_ranges.yaml'
    ranges.write_text(
        'heli_tune:\n  ros__parameters:\n    ranges:\n      reaching_law:\n'
        '        surface.c: {low: [1.0, 1.0], high: [1.2, 1.2], log: true}\n'
        '        reaching_law.xi: {low: [2.0, 1.0], high: [2.2, 1.1], log: true}\n'
    )
    from heli_tune.search import law_ranges, load_ranges

    with open_engine(1) as eng:
        cfg, env, venv, _, _ = _run(tmp_path, eng, 1, 'x')
        rngs = law_ranges(load_ranges(ranges), 'reaching_law', env.setup.controller)
        res = tune_law(
            'reaching_law', env, cfg, rngs, BAD_START, eng, out=tmp_path / 'y', budget=6,
            venv=venv, progress=lambda _m: None,
        )  # fmt: skip
        sel = select(res['study'], 'reaching_law', venv, cfg, rngs, eng, progress=lambda _m: None)
    assert sel['passed'] is False
    rec = sel['validation']
    assert rec['failed'] and rec['min_share'] < 0.99
    assert violation(rec) > 0
    assert VALIDATION == 'validation'


def test_the_interval_rule_asks_the_sample_to_show_99_percent(tmp_path):
    """Rule interval: a group meets 99 % when the lower end of its Wilson 95 % interval does:
    at 400 plants no run may be out, at 1000 three; fewer than 381 plants can never show it."""
    assert allowed_failures(400, 0.99, 'interval') == 0
    assert allowed_failures(400, 0.99, 'share') == 4
    assert allowed_failures(1000, 0.99, 'interval') == 3
    assert (
        allowed_failures(380, 0.99, 'interval') == -1
        and allowed_failures(381, 0.99, 'interval') == 0
    )
    cfg, env, _ = small_problem(tmp_path)
    with pytest.raises(ValueError, match='100 plants cannot show a share >= 0.99 with 95 %'):
        build_envelope(env.setup, cfg, runs=100, seed=11, rule='interval')
    with pytest.raises(ValueError, match='validation.rule must be one of share, interval'):
        build_envelope(env.setup, cfg, runs=400, seed=11, rule='median')
    rec = {
        'allowed': 0,
        'groups': {'a@0': {'fail': 1, 'runs': 400}, 'b@0': {'fail': 0, 'runs': 400}},
    }
    assert violation(rec) == pytest.approx(1 / 400)  # 399 of 400 is 99.75 %, and still fails
