"""Stop signals held off where a write must not be cut in two (deferred_interrupt), and files
replaced all or nothing (heli_common.system.atomic)."""

from __future__ import annotations

import os
import signal

import pytest

from heli_common.system import atomic
from heli_common.system.shutdown import deferred_interrupt


@pytest.fixture
def int_handler():
    """SIGINT and SIGTERM as the batch tools have them (interrupt_on_stop): KeyboardInterrupt."""
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in before:
        signal.signal(s, signal.default_int_handler)
    yield
    for s, h in before.items():
        signal.signal(s, h)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_in_the_block_is_raised_after_it(int_handler, sig):
    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            os.kill(os.getpid(), sig)
            done.append('rest of the block')  # runs: the signal waits
    assert done == ['rest of the block']
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is signal.default_int_handler


def test_no_signal_no_interrupt_and_exceptions_pass(int_handler):
    with deferred_interrupt():
        pass
    with pytest.raises(ValueError):
        with deferred_interrupt():
            raise ValueError('inner')
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_signal_during_a_failing_block_is_not_lost(int_handler):
    with pytest.raises(KeyboardInterrupt) as info:
        with deferred_interrupt():
            os.kill(os.getpid(), signal.SIGINT)
            raise ValueError('inner')
    assert isinstance(info.value.__context__, ValueError)


def test_nested_blocks_deliver_to_the_outer_one(int_handler):
    seen = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            with deferred_interrupt():
                os.kill(os.getpid(), signal.SIGINT)
            seen.append('outer goes on')
    assert seen == ['outer goes on']


def test_other_threads_run_the_block_as_it_is():
    import threading

    out = []

    def work():
        with deferred_interrupt():
            out.append(signal.getsignal(signal.SIGINT))

    before = signal.getsignal(signal.SIGINT)
    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert out == [before]


def test_replacing_an_old_file_all_or_nothing(tmp_path):
    path = tmp_path / 'gains.yaml'
    path.write_text('old\n')
    path.chmod(0o640)
    with pytest.raises(RuntimeError):
        with atomic.replacing(path) as tmp:
            tmp.write_text('half of the new')
            raise RuntimeError('crash while writing')
    assert path.read_text() == 'old\n'
    assert [p.name for p in tmp_path.iterdir()] == ['gains.yaml']  # no .part left
    atomic.write_text(path, 'new\n')
    assert path.read_text() == 'new\n' and (path.stat().st_mode & 0o777) == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ['gains.yaml']


def test_ctrl_c_while_writing_gives_the_whole_new_file_then_stops(int_handler, tmp_path):
    path = tmp_path / 'sub' / 'runs.bin'
    with pytest.raises(KeyboardInterrupt):
        with atomic.replacing(path) as tmp:
            with open(tmp, 'wb') as f:
                f.write(b'a' * 1000)
                os.kill(os.getpid(), signal.SIGINT)
                f.write(b'b' * 1000)
    assert path.read_bytes() == b'a' * 1000 + b'b' * 1000
    assert [p.name for p in path.parent.iterdir()] == ['runs.bin']
