"""The engine's options for graph cases (heli_campaign.engine): a unit's failure becomes its
result (``on_error``), and a stop event sets the engine's stop flags, which the units poll, then
ends the map with KeyboardInterrupt; in this process and on a Dask LocalCluster alike."""

from __future__ import annotations

import pickle
import threading
import time

import pytest

from heli_campaign.engine import EngineError, StopFlag, open_engine


def _square_or_fail(i):
    if i == 2:
        raise ValueError(f'unit {i} fails')
    return i * i


def _wait_for_stop(flag: StopFlag, i: int):
    """A unit that runs until told to stop (as a graph case does); 'skipped' when the stop came
    before it began."""
    if flag.is_set():
        return 'skipped', i
    stop = threading.Event()
    with flag.watch(stop, interval=0.1):
        return ('stopped' if stop.wait(timeout=60) else 'timeout'), i


def _set_later(event: threading.Event, delay: float) -> None:
    threading.Timer(delay, event.set).start()


@pytest.mark.parametrize('workers', [1, 2], ids=['this process', 'dask'])
def test_a_failing_unit_is_given_to_on_error_or_raises(workers):
    with open_engine(workers) as eng:
        seen = []
        out = eng.map(
            _square_or_fail,
            [(i,) for i in range(4)],
            done=lambda i, r: seen.append((i, r)),
            on_error=lambda i, err: f'failed: {err}',
        )
        assert out == [0, 1, 'failed: unit 2 fails', 9]
        assert sorted(seen) == list(enumerate(out))
        with pytest.raises(ValueError, match='unit 2 fails'):
            eng.map(_square_or_fail, [(i,) for i in range(4)])


def test_stop_in_this_process_sets_the_flag_the_running_unit_polls():
    stop = threading.Event()
    with open_engine(1) as eng:
        flag = eng.stop_flag()
        assert eng.kind == 'local' and not flag.is_set()
        seen = []
        _set_later(stop, 0.3)
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            eng.map(
                _wait_for_stop,
                [(flag, i) for i in range(3)],
                done=lambda i, r: seen.append(r),
                stop=stop,
            )
        assert time.monotonic() - t0 < 10
        assert flag.is_set()
        assert seen == [('stopped', 0)]  # the others never began


def test_stop_on_a_dask_cluster_reaches_the_workers_and_cancels_nothing_that_ran():
    stop = threading.Event()
    with open_engine(2) as eng:
        assert eng.kind == 'dask'
        flag = eng.stop_flag()
        assert pickle.loads(pickle.dumps(flag)).name == flag.name  # it travels as its name
        seen = []
        _set_later(stop, 3.0)
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            eng.map(
                _wait_for_stop,
                [(flag, i) for i in range(3)],
                done=lambda i, r: seen.append(r),
                stop=stop,
                grace=30.0,
            )
        assert time.monotonic() - t0 < 30
    # the two running units saw the flag; the third began after it (or was still queued)
    assert sorted(s for s, _ in seen if s == 'stopped') == ['stopped', 'stopped']
    assert all(s in ('stopped', 'skipped') for s, _ in seen), seen


def test_the_pool_has_no_stop_flags():
    with open_engine(2, engine='pool') as eng:
        with pytest.raises(EngineError, match='not the pool'):
            eng.stop_flag()


def test_the_scheduler_timeout_comes_from_the_environment(monkeypatch):
    from heli_campaign.engine import CONNECT_TIMEOUT_ENV, EngineError, connect_timeout

    monkeypatch.delenv(CONNECT_TIMEOUT_ENV, raising=False)
    assert connect_timeout() == 10.0
    monkeypatch.setenv(CONNECT_TIMEOUT_ENV, '2.5')
    assert connect_timeout() == 2.5
    for bad in ('0', '-1', 'soon', 'nan'):
        monkeypatch.setenv(CONNECT_TIMEOUT_ENV, bad)
        with pytest.raises(EngineError, match=CONNECT_TIMEOUT_ENV):
            connect_timeout()
