"""The stamp pairing of the controller's fault-tolerant mode and the FDI node
(:mod:`heli_fdi.pairing`): order, waiting, going without, repeats, restarts, overflow, and the
command that answered the previous sample. Pure: no DDS."""

from __future__ import annotations

import pytest

from heli_fdi.pairing import JUMP_BACK_NS, CommandedPairs, StampPairer

T = 5_000_000  # one period, ns


def stamps(pairs):
    return [(p.stamp, p.partner) for p in pairs]


# -- the controller's use: every measurement is answered, with its IMU sample if it comes -------
def test_a_measurement_goes_with_its_imu_sample_whichever_came_first():
    p = StampPairer(wait_s=0.5)
    p.add_partner(T, 'imu1')
    p.add_key(T, 'y1', now=0.0)
    assert stamps(p.pop(0.0)) == [(T, 'imu1')]
    p.add_key(2 * T, 'y2', now=1.0)
    assert p.pop(1.0) == []  # its IMU sample is on the way: wait
    p.add_partner(2 * T, 'imu2')
    [pair] = p.pop(1.01)
    assert (pair.stamp, pair.key, pair.partner, pair.reset) == (2 * T, 'y2', 'imu2', False)
    assert p.pending == 0


def test_a_measurement_goes_without_after_the_wait_or_a_later_stamp():
    p = StampPairer(wait_s=0.5)
    p.add_partner(0, 'imu0')
    p.add_key(0, 'y0', now=0.0)
    p.pop(0.0)
    p.add_key(T, 'y1', now=10.0)
    assert p.pop(10.49) == []
    assert stamps(p.pop(10.5)) == [(T, None)]  # waited wait_s: without
    p.add_key(2 * T, 'y2', now=11.0)
    p.add_partner(3 * T, 'imu3')  # a later IMU stamp: the one of 2T is lost
    assert stamps(p.pop(11.0)) == [(2 * T, None)]
    p.add_key(4 * T, 'y4', now=12.0)
    p.add_key(5 * T, 'y5', now=12.0)  # a later measurement ends the older one's wait
    assert stamps(p.pop(12.0)) == [(4 * T, None)]
    p.add_partner(5 * T, 'imu5')
    assert stamps(p.pop(12.0)) == [(5 * T, 'imu5')]
    assert p._partners == {}  # noqa: SLF001 - the IMU sample of 3T paired with none: dropped


def test_no_wait_before_the_first_imu_sample():
    p = StampPairer(wait_s=0.5)
    p.add_key(0, 'y0', now=0.0)
    assert stamps(p.pop(0.0)) == [(0, None)]  # nothing publishes /heli/imu (yet)
    assert not p.partner_seen


def test_controller_repeats_are_answered_again_and_a_restart_resets():
    p = StampPairer(wait_s=0.0)
    base = 10 * JUMP_BACK_NS
    for k in range(3):
        p.add_key(base + k * T, k, now=0.0)
        p.pop(0.0)
    p.add_key(base + 2 * T, 'again', now=0.0)  # lockstep re-publishes a sample not answered
    [pair] = p.pop(0.0)
    assert (pair.stamp, pair.key, pair.reset) == (base + 2 * T, 'again', False)
    p.add_key(base + 2 * T - JUMP_BACK_NS, 'within', now=0.0)
    assert not p.pop(0.0)[0].reset  # exactly jump_back_ns back: reordering, not a restart
    p.add_key(0, 'restart', now=0.0)
    [pair] = p.pop(0.0)
    assert pair.reset and pair.key == 'restart'
    p.add_key(T, 'next', now=0.0)
    assert not p.pop(0.0)[0].reset


# -- the FDI node's use: complete pairs only ------------------------------------------------------
def test_fdi_processes_complete_pairs_in_order_and_drops_the_unpaired():
    p = StampPairer(wait_s=None)
    p.add_key(T, 'y1')
    p.add_key(2 * T, 'y2')
    p.add_partner(2 * T, 'imu2')
    p.add_partner(3 * T, 'imu3')
    assert [(q.stamp, q.key) for q in p.pop(0.0)] == [(2 * T, 'y2')]
    assert p.pending == 0 and p.dropped == 1  # y1's IMU never came: dropped once 2T went
    p.add_key(3 * T, 'y3')
    assert [q.stamp for q in p.pop(0.0)] == [3 * T]
    p.add_key(3 * T, 'again')  # a repeat (or a reordered sample) is processed once only
    p.add_partner(3 * T, 'imu3')
    assert p.pop(0.0) == []
    p.add_key(3 * T - JUMP_BACK_NS - 1, 'y')  # a restarted sim
    p.add_partner(3 * T - JUMP_BACK_NS - 1, 'imu')
    [pair] = p.pop(0.0)
    assert pair.reset and pair.key == 'y'


def test_fdi_never_goes_without_and_keeps_max_pending():
    p = StampPairer(wait_s=None, max_pending=3)
    for k in range(5):
        p.add_key(k * T, k)
    assert p.pop(1e9) == []  # no wall-time expiry in this mode
    assert p.pending == 3 and p.dropped == 2  # the oldest beyond max_pending
    p.add_partner(T, 'lost')  # its measurement went at the cap
    p.add_partner(4 * T, 'imu4')
    assert [q.stamp for q in p.pop(0.0)] == [4 * T]


@pytest.mark.parametrize('kw', [{'wait_s': -1.0}, {'wait_s': 0.1, 'max_pending': 0}])
def test_bad_settings_refused(kw):
    with pytest.raises(ValueError):
        StampPairer(**kw)


# -- the command that answered the previous sample ----------------------------------------------
def feed(sync, k, *, cmd=True, fallback=False):
    sync.pairs.add_key(k * T, f'y{k}')
    sync.pairs.add_partner(k * T, f'imu{k}')
    if cmd:
        sync.add_command(k * T, f'u{k}', fallback=fallback)


def run(sync):
    out = []
    while (item := sync.next()) is not None:
        pair, u, held = item
        sync.done(pair.stamp, u)
        out.append((pair.stamp // T, u, held))
    return out


def test_each_sample_uses_the_command_stamped_at_the_previous_one():
    sync = CommandedPairs(max_pending=10)
    feed(sync, 0)
    feed(sync, 1)
    assert run(sync) == [(0, None, False), (1, 'u0', False)]
    feed(sync, 2, cmd=False)
    sync.add_command(1 * T, 'uc1', fallback=True)  # the controller state's copy
    assert run(sync) == [(2, 'u1', False)]  # voltage_cmd first, the copy only without it
    feed(sync, 3, cmd=False)
    sync.add_command(2 * T, 'uc2', fallback=True)
    assert run(sync) == [(3, 'uc2', False)]


def test_a_missing_command_is_waited_for_then_held():
    sync = CommandedPairs(max_pending=10)
    feed(sync, 0, cmd=False)
    assert run(sync) == [(0, None, False)]
    feed(sync, 1)
    assert run(sync) == []  # the answer to sample 0 may still come
    sync.add_command(0, 'u0')
    assert run(sync) == [(1, 'u0', False)]
    feed(sync, 2, cmd=False)
    feed(sync, 3)
    # sample 2's answer (to 1) is there; sample 3 needs the answer to 2, which never comes:
    # with a second complete pair behind it, it no longer waits
    feed(sync, 4)
    assert run(sync) == [(2, 'u1', False), (3, 'u1', True), (4, 'u3', False)]
    assert sync.held == 1


def test_a_restart_forgets_the_held_command():
    sync = CommandedPairs(max_pending=10)
    for k in (100, 101):
        feed(sync, k * 1000)
    run(sync)
    feed(sync, 0)
    item = sync.next()
    assert item is not None
    pair, u, held = item
    assert pair.reset and u is None and not held
