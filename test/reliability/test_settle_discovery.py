"""settle_discovery: a participant is not destroyed in its start-up discovery (node_main says
why: a Fast DDS deadlock, about 1 start-up in 100 stopped in its first second, seen with gdb).
The end-to-end check is test_signals, which stops every executable at random moments of it."""

import time

from heli_common.runtime import node_main


def test_a_young_participant_waits_until_it_is_settled(monkeypatch):
    monkeypatch.setattr(node_main, '_init_at', time.monotonic())
    t0 = time.monotonic()
    node_main.settle_discovery()
    assert time.monotonic() - t0 >= node_main.DISCOVERY_SETTLE_S - 0.01


def test_an_old_participant_or_none_does_not_wait(monkeypatch):
    monkeypatch.setattr(node_main, '_init_at', time.monotonic() - node_main.DISCOVERY_SETTLE_S)
    t0 = time.monotonic()
    node_main.settle_discovery()
    monkeypatch.setattr(node_main, '_init_at', None)
    node_main.settle_discovery()
    assert time.monotonic() - t0 < 0.5
