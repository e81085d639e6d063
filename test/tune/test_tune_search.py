"""The gain search on a small problem: it improves a bad start under the constraints, it is
reproducible, and two Dask workers give what one process gives."""

import os
import signal

import numpy as np
import pytest

from heli_campaign.engine import open_engine
from heli_tune.envelope import evaluate
from heli_tune.search import TuneError, law_ranges, load_ranges, trial_gains, tune_law
from tune_fixtures import BAD_START, small_problem


def _tune(tmp_path, engine, budget, name='s', **overrides):
    cfg, env, rngs = small_problem(tmp_path, **overrides)
    res = tune_law(
        'reaching_law',
        env,
        cfg,
        rngs,
        BAD_START,
        engine,
        out=tmp_path / name,
        budget=budget,
        progress=lambda _m: None,
    )
    return cfg, env, rngs, res


def _history(res):
    return [(t.number, dict(t.params), t.value) for t in res['study'].get_trials(deepcopy=False)]


def test_tiny_budget_improves_a_bad_start_within_the_constraints(tmp_path):
    with open_engine(1) as eng:
        _, env, rngs, res = _tune(tmp_path, eng, budget=14)
    start, best = res['start_trial'], res['best']
    assert start.number == 0 and trial_gains(start, rngs) == BAD_START
    assert not start.user_attrs['feasible'], 'the start should violate the constraints'
    assert best.user_attrs['feasible'], [t.user_attrs['constraints'] for t in res['study'].trials]
    # the tuned gains, scored again from scratch, meet every constraint and beat the start
    again = evaluate(env, 'reaching_law', trial_gains(best, rngs))
    assert again['objective'] == best.value
    assert all(c <= 0 for c in again['constraints']), again['constraints']
    assert min(again['within'].values()) >= 0.99 and min(again['within_delayed'].values()) >= 0.99
    assert again['saturation'] <= env.max_saturation == 0.15
    assert again['objective'] < start.value
    for r in rngs:  # the search stays in its declared ranges
        g = trial_gains(best, rngs)[r.name]
        assert all(lo <= v <= hi for v, lo, hi in zip(g, r.low, r.high)), (r.name, g)


def test_same_seed_same_gains_other_seed_other_gains(tmp_path):
    with open_engine(1) as eng:
        *_, a = _tune(tmp_path, eng, budget=8, name='a')
        *_, b = _tune(tmp_path, eng, budget=8, name='b')
        *_, c = _tune(tmp_path, eng, budget=8, name='c', **{'search.seed': 2})
    assert _history(a) == _history(b)
    assert a['best'].params == b['best'].params
    assert _history(a)[1:] != _history(c)[1:]


def test_two_dask_workers_give_the_candidates_of_one_process(tmp_path):
    with open_engine(1) as eng:
        *_, one = _tune(tmp_path, eng, budget=6, name='one')
    with open_engine(2) as eng:
        assert eng.kind == 'dask' and eng.workers == 2
        *_, two = _tune(tmp_path, eng, budget=6, name='two')
    assert _history(one) == _history(two)
    for t1, t2 in zip(one['study'].trials, two['study'].trials):
        timing = {'seconds'}  # wall time of the evaluation, the one figure that may differ
        assert {k: v for k, v in t1.user_attrs.items() if k not in timing} == {
            k: v for k, v in t2.user_attrs.items() if k not in timing
        }
        assert t1.user_attrs.keys() == t2.user_attrs.keys()


def test_a_rerun_resumes_the_stored_study(tmp_path):
    with open_engine(1) as eng:
        *_, first = _tune(tmp_path, eng, budget=4, name='r')
        before = _history(first)
        *_, more = _tune(tmp_path, eng, budget=6, name='r')
    assert more['evaluated'] == 2 and len(more['study'].trials) == 6
    assert _history(more)[:4] == before


def test_sqlalchemy_storage_url(tmp_path):
    cfg, env, rngs = small_problem(tmp_path)
    url = f'sqlite:///{tmp_path / "tune.db"}'
    with open_engine(1) as eng:
        res = tune_law(
            'reaching_law',
            env,
            cfg,
            rngs,
            BAD_START,
            eng,
            out=tmp_path / 'x',
            budget=2,
            storage=url,
            progress=lambda _m: None,
        )
    assert res['storage'] == url and (tmp_path / 'tune.db').stat().st_size > 0
    import optuna

    names = optuna.study.get_all_study_names(url)
    assert names == [res['study'].study_name]


def test_bad_ranges_are_refused(tmp_path):
    p = tmp_path / 'ranges.yaml'
    p.write_text(
        'heli_tune:\n  ros__parameters:\n    ranges:\n      pid:\n'
        '        pid.kp: {low: [5.0, 1.0], high: [1.0, 9.0], log: true}\n'
    )
    with pytest.raises(TuneError, match='low <= high'):
        load_ranges(p)
    p.write_text(
        'heli_tune:\n  ros__parameters:\n    ranges:\n      pid:\n'
        '        pid.kq: {low: [1.0, 1.0], high: [2.0, 2.0]}\n'
    )
    with pytest.raises(TuneError, match='not heli_smc_controller parameters'):
        law_ranges(load_ranges(p), 'pid', {'pid.kp': [1.0, 1.0]})


def test_default_gains_lie_in_the_declared_ranges():
    from heli_smc_controller.core import controller_defaults

    values = controller_defaults()
    ranges = load_ranges()
    assert set(ranges) == {
        'reaching_law',
        'paper_super_twisting',
        'super_twisting',
        'boundary_layer',
        'pid',
    }
    for law, rngs in ranges.items():
        for r in law_ranges(ranges, law, values):
            v = np.asarray(values[r.name], dtype=float)
            assert np.all(v >= r.low) and np.all(v <= r.high), (law, r.name, v)


def test_tuning_and_engine_modules_do_not_import_rclpy():
    import subprocess
    import sys

    code = (
        'import sys, heli_tune.envelope, heli_tune.search, heli_tune.run, heli_tune.report, '
        'heli_tune.scenario, heli_tune.cli, heli_campaign.engine; '
        'assert "rclpy" not in sys.modules, "rclpy imported"'
    )
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


class _SignalAfter:
    """Optuna's journal module sees this for ``os``: the ``nth`` call of ``name`` sends SIGINT
    to this process right after it returns, inside the journal's file lock (taken or released)."""

    def __init__(self, real, name: str, nth: int):
        self._real, self._name, self._nth, self.calls = real, name, nth, 0

    def __getattr__(self, attr):
        fn = getattr(self._real, attr)
        if attr != self._name:
            return fn

        def call(*args, **kwargs):
            result = fn(*args, **kwargs)
            self.calls += 1
            if self.calls == self._nth:
                self._real.kill(self._real.getpid(), signal.SIGINT)
            return result

        return call


@pytest.mark.parametrize(
    'name, nth',
    # a run of this budget makes ~210 journal writes, each a lock taken and released: points
    # spread over study creation, ask and suggest, the tells, and the last round
    [('symlink', 2), ('symlink', 9), ('rename', 5), ('rename', 100)]
    + [('unlink', n) for n in (3, 12, 60, 150, 200)],
)
def test_ctrl_c_inside_a_journal_write_stops_cleanly(tmp_path, monkeypatch, name, nth):
    """A CI run failed with FileNotFoundError from Optuna's lock release: the KeyboardInterrupt
    of Ctrl-C came between its ``os.unlink`` and its own cleanup. The signal is sent here at
    such points (lock taken, lock released half-way, released): it must come out of tune_law as a
    KeyboardInterrupt only, leave no lock behind and no candidate running, and a rerun resumes."""
    import optuna.storages.journal._file as journal_file

    hook = _SignalAfter(os, name, nth)
    monkeypatch.setattr(journal_file, 'os', hook)
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in before:  # as heli_tune has them (interrupt_on_stop)
        signal.signal(s, signal.default_int_handler)
    try:
        with open_engine(1) as eng:
            with pytest.raises(KeyboardInterrupt):
                _tune(tmp_path, eng, budget=10, name='i')
            assert hook.calls >= nth
            monkeypatch.setattr(journal_file, 'os', os)
            left = sorted(p.name for p in (tmp_path / 'i' / 'reaching_law').iterdir())
            assert left == ['study.journal'], left  # no lock file, no half-released lock
            kept = _complete_in(tmp_path / 'i' / 'reaching_law' / 'study.journal')
            *_, again = _tune(tmp_path, eng, budget=10, name='i')
    finally:
        for s, h in before.items():
            signal.signal(s, h)
    states = {t.state.name for t in again['study'].get_trials(deepcopy=False)}
    assert states <= {'COMPLETE', 'FAIL'}, states
    complete = [t for t in again['study'].trials if t.state.name == 'COMPLETE']
    assert len(complete) == 10 and again['evaluated'] == 10 - kept  # resumed


def _complete_in(journal) -> int:
    import optuna
    from optuna.storages.journal import JournalFileBackend

    store = optuna.storages.JournalStorage(JournalFileBackend(str(journal)))
    return sum(
        t.state.name == 'COMPLETE'
        for s in store.get_all_studies()
        for t in store.get_all_trials(s._study_id, deepcopy=False)
    )
