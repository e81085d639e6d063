"""The sim's stepping policy, :class:`heli_sim_node.loop.SimLoop`, driven with made-up times.

No DDS, no clock: every tick, command, timeout and disturbance is a method call with its time,
and each test reads the effects it returns (what the node publishes and logs). The process tests
of test_sim_node.py check the same rules end to end over DDS (the node's wiring).
"""

from __future__ import annotations

import numpy as np

from heli_sim_node.defaults import sim_defaults
from heli_sim_node.loop import (
    DEBUG,
    INFO,
    MAX_CATCH_UP,
    OPEN_LOOP,
    REARM,
    STOP,
    WARNING,
    Counter,
    Log,
    LoopConfig,
    Sample,
    SimLoop,
    TickGap,
    TimeReference,
)
from heli_sim_node.params import build_plant

P = 5_000_000  # the period at 200 Hz, ns
MS = 1_000_000
S = 1_000_000_000
D0 = 7 * S  # the first realtime tick's deadline (monotonic ns, arbitrary)


def make(lockstep: bool = False, paused: bool = False, **config) -> SimLoop:
    cfg = {'lockstep_timeout': 0.3, **config}
    return SimLoop(
        build_plant(sim_defaults()), LoopConfig(**cfg), lockstep=lockstep, paused=paused, now_ns=0
    )


def samples(effects) -> list[Sample]:
    return [e for e in effects if isinstance(e, Sample)]


def stamps(effects) -> list[int]:
    return [s.t_ns for s in samples(effects)]


def logs(effects, level: str | None = None) -> list[str]:
    return [e.text for e in effects if isinstance(e, Log) and level in (None, e.level)]


class Ticker:
    """Realtime ticks as heli_common.system.periodic.PeriodicThread makes them: deadline k of the
    grid from D0, run at ``deadline + late``; after a stall the deadlines already past are
    skipped."""

    def __init__(self, loop: SimLoop) -> None:
        self.loop, self.k = loop, 0

    def tick(self, late_ns: int = 0):
        deadline = D0 + self.k * P
        now = deadline + late_ns
        self.k = max(self.k + 1, (now - D0) // P + 1)
        return self.loop.tick(now, deadline)


# -- realtime: anchoring, catch-up, late answers, tick gap ------------------------------------
def test_first_tick_anchors_on_its_grid_point_and_steps_once_even_if_it_ran_late():
    for late in (0, 2 * MS, P // 2 - 1):
        loop = make()
        ticks = Ticker(loop)
        first = ticks.tick(late)
        assert stamps(first) == [P], late  # one step, sample 1
        # plant time 0 is anchored on the deadline, not on when the tick ran: sample 0 was due
        # one period before it (the time reference maps plant time to wall time from there)
        (ref,) = [e for e in first if isinstance(e, TimeReference)]
        assert (ref.due_ns, ref.t_ns) == (D0 - P, 0)
        for k in range(2, 12):  # on-time ticks after it: one step each, nothing missed
            assert stamps(ticks.tick()) == [k * P]
        assert loop.missed_periods == 0 and loop.plant.k == 11
    # a first tick later than half a period is late for real: the second period is a catch-up
    loop = make()
    assert stamps(Ticker(loop).tick(P // 2 + MS)) == [P, 2 * P]
    assert loop.missed_periods == 1


def test_after_a_pause_the_next_tick_anchors_again_from_the_current_sample():
    loop = make()
    ticks = Ticker(loop)
    for _ in range(5):
        ticks.tick()
    assert loop.set_paused(True, D0 + 5 * P) == []
    assert ticks.tick() == [] and ticks.tick() == []  # held
    ticks.k += 400  # two seconds later
    assert loop.set_paused(False, D0 + ticks.k * P) == []
    first = ticks.tick(MS)
    assert stamps(first) == [6 * P]  # once, from k = 5, no catch-up of the pause
    (ref,) = [e for e in first if isinstance(e, TimeReference)]
    assert ref.t_ns == 5 * P and ref.due_ns == D0 + (ticks.k - 1) * P - P
    assert loop.missed_periods == 0


def test_catch_up_after_a_stall_steps_the_due_periods_capped_and_counts_them_missed():
    loop = make()
    ticks = Ticker(loop)
    for _ in range(10):
        ticks.tick()
    assert loop.second()[0] == TickGap(P * 1e-9)  # on-time ticks: 5 ms apart
    stall = 400 * MS  # the process stopped for 0.4 s (80 periods)
    burst = ticks.tick(stall)
    assert MAX_CATCH_UP == 50
    assert stamps(burst) == [k * P for k in range(11, 61)]  # capped at 50
    assert loop.missed_periods == 49
    rest = ticks.tick()  # the next tick (on the grid again) steps the remaining due periods
    due = 10 + stall // P + 1 + 1  # periods due by the second tick after the stall
    assert stamps(rest) == [k * P for k in range(61, due + 1)]
    assert loop.plant.k == due  # caught up: plant time in step with the clock again
    assert loop.missed_periods == due - 10 - 2  # every period beyond one per tick
    assert stamps(ticks.tick()) == [(due + 1) * P]  # and one per tick from then on
    gap, counter, warning = loop.second()
    assert gap == TickGap((stall + P) * 1e-9)  # the stalled tick's interval
    assert counter == Counter('missed_periods', loop.missed_periods)
    # 80 missed periods over the 3 ticks that stepped in this second
    assert warning.level == WARNING and warning.text == (
        'late for 80 period(s) in the last second, stepped in catch-ups '
        f'({80 / 83:.1%} of the periods; 80 so far)'
    )
    assert loop.longest_tick_gap_ns == stall + P
    # a quiet second: only the tick gap goes out (the counters are published when they change)
    ticks.tick()
    assert loop.second() == [TickGap(P * 1e-9)]
    assert loop.second() == []  # no tick stepped


def test_a_late_answer_is_counted_when_the_step_has_no_answer_to_the_last_sample():
    loop = make()
    ticks = Ticker(loop)
    ticks.tick()  # publishes sample 1 (t = P)
    ticks.tick()  # no command yet at all: not a late answer (nothing to be late)
    assert loop.late_answers == 0
    loop.command(2 * P, 1.0, 0.0, D0 + 2 * P)  # the answer to sample 2, in time
    ticks.tick()
    assert loop.late_answers == 0
    loop.command(2 * P, 2.0, 0.0, D0 + 3 * P)  # an older stamp: sample 3 not answered yet
    out = ticks.tick()
    assert loop.late_answers == 1
    assert samples(out)[0].applied.tolist() == [2.0, 0.0]  # stepped with the newest command
    ticks.tick()  # still no answer to sample 4
    assert loop.late_answers == 2
    _gap, counter, warning = loop.second()
    assert counter == Counter('late_answers', 2)
    assert warning.text == (
        '2 of 5 answer(s) in the last second came after the next tick (40.0%; the plant used '
        'the previous command; 2 so far)'
    )


def test_tick_gap_is_the_longest_interval_between_stepping_ticks_of_the_second():
    loop = make()
    ticks = Ticker(loop)
    ticks.tick()
    ticks.tick()
    ticks.tick(2 * MS)  # held up 2 ms, within half a period of slack: one step
    assert loop.missed_periods == 0
    ticks.tick()
    assert loop.second() == [TickGap((P + 2 * MS) * 1e-9)]
    ticks.tick()
    assert loop.second() == [TickGap(P * 1e-9)]  # each second on its own
    assert loop.longest_tick_gap_ns == P + 2 * MS  # the run's longest


# -- safe voltages ---------------------------------------------------------------------------
def test_realtime_safe_voltages_after_command_timeout_and_back():
    loop = make(command_timeout=0.3, safe_voltages=(1.0, -1.0))
    ticks = Ticker(loop)
    out = ticks.tick()
    assert samples(out)[0].applied.tolist() == [1.0, -1.0]  # before any command: safe voltages
    assert logs(out) == []  # the watchdog starts at the first tick
    assert loop.command(P, 10.0, 2.0, D0 + P) == []
    applied, warned = [], []
    for _ in range(80):  # 0.4 s without a command
        out = ticks.tick()
        applied.append(samples(out)[0].applied.tolist())
        warned += logs(out, WARNING)
    n_cmd = applied.index([1.0, -1.0])
    assert applied[:n_cmd] == [[10.0, 2.0]] * n_cmd
    assert D0 + (n_cmd + 1) * P - (D0 + P) >= 0.3 * S  # not before command_timeout
    assert n_cmd == 60  # at the first tick 0.3 s after the command
    assert applied[n_cmd:] == [[1.0, -1.0]] * (80 - n_cmd)
    assert warned == [
        'no command for 0.3 s (command_timeout 0.3 s): applying safe voltages [1.0, -1.0] V'
    ]
    back = loop.command(81 * P, 10.0, 2.0, D0 + 81 * P)
    assert back == [Log(INFO, 'commands are back, applying them ([10.0, 2.0] V)')]
    assert samples(ticks.tick())[0].applied.tolist() == [10.0, 2.0]
    assert loop.command(82 * P, 10.0, 2.0, D0 + 82 * P) == []  # said once


def test_no_command_timeout_means_never_safe_voltages():
    loop = make(command_timeout=0.0, safe_voltages=(1.0, -1.0))
    ticks = Ticker(loop)
    loop.command(0, 10.0, 2.0, D0)
    out = [e for _ in range(400) for e in ticks.tick()]
    assert logs(out) == [] and samples(out)[-1].applied.tolist() == [10.0, 2.0]


def test_lockstep_safe_voltages_after_consecutive_timeouts():
    loop = make(lockstep=True, lockstep_timeout=0.2, command_timeout=0.5, safe_voltages=(1.0, 0.0))
    loop.open_loop(readers=1)
    loop.command(0, 10.0, 2.0, 0)
    now = 0
    applied = []
    for _ in range(3):
        now += 200 * MS
        out = loop.timeout(now)
        applied.append(samples(out)[0].applied.tolist())
    # 0.2 s, 0.4 s without an answer: the held command; 0.6 s >= command_timeout: safe
    assert applied == [[10.0, 2.0], [10.0, 2.0], [1.0, 0.0]]
    assert 'no command for 0.6 s (command_timeout 0.5 s): applying safe voltages [1.0, 0.0] V' in (
        logs(out, WARNING)
    )
    back = loop.command(4 * P, 10.0, 2.0, now + MS)  # the answer to the current sample
    assert 'commands are back, applying them ([10.0, 2.0] V)' in logs(back, INFO)
    assert samples(back)[0].applied.tolist() == [10.0, 2.0] and loop.consecutive_timeouts == 0


def test_changed_safe_voltages_apply_at_once_only_while_in_force():
    loop = make(safe_voltages=(1.0, 0.0))
    loop.configure(LoopConfig(safe_voltages=(2.0, 0.0)))
    assert loop.cmd.tolist() == [2.0, 0.0]  # no command yet: the safe voltages hold
    loop.command(0, 5.0, 0.0, 0)
    loop.configure(LoopConfig(safe_voltages=(3.0, 0.0), command_timeout=0.3))
    assert loop.cmd.tolist() == [5.0, 0.0]  # a command holds
    ticks = Ticker(loop)
    ticks.tick()
    ticks.k += 100  # half a second without a command
    assert logs(ticks.tick(), WARNING) and loop.cmd.tolist() == [3.0, 0.0]
    loop.configure(LoopConfig(safe_voltages=(4.0, 0.0), command_timeout=0.3))
    assert loop.cmd.tolist() == [4.0, 0.0]  # the safe voltages in force change at once


# -- lockstep --------------------------------------------------------------------------------
def test_lockstep_first_sample_waits_for_readers_then_wrong_stamps_are_ignored():
    loop = make(lockstep=True, min_subscribers=1)
    assert loop.open_loop(readers=0) == [] and loop.waiting_for_readers
    assert loop.timeout(300 * MS) == []  # still waiting for readers: nothing re-published
    first = loop.open_loop(readers=1)
    assert stamps(first) == [0] and not loop.waiting_for_readers
    ignored = loop.command(P, 10.0, 0.0, 310 * MS)  # answers a sample not sent yet
    assert ignored == [Log(DEBUG, f'ignored motor voltages stamped {P} ns, waiting for 0 ns')]
    assert loop.plant.k == 0 and not loop.loop_closed
    out = loop.command(0, 10.0, 0.0, 320 * MS)  # the answer to sample 0
    assert stamps(out) == [P] and out[-1] is REARM
    assert samples(out)[0].applied.tolist() == [10.0, 0.0]
    assert loop.loop_closed and loop.armed_ns == 320 * MS
    assert stamps(loop.command(0, 10.0, 0.0, 330 * MS)) == []  # a late duplicate: ignored


def test_lockstep_sample_0_is_re_published_on_each_timeout_before_the_loop_closes():
    loop = make(lockstep=True, lockstep_timeout=0.3)
    assert stamps(loop.open_loop(readers=0)) == [0]  # min_subscribers 0: sent at once
    out = [loop.timeout(k * 300 * MS) for k in range(1, 5)]
    assert [stamps(o) for o in out] == [[0]] * 4  # the same sample, no step
    assert logs(out[0], INFO) == ['lockstep: waiting for the first command, re-published sample 0']
    assert all(logs(o) == [] for o in out[1:])  # at most once every 5 s
    assert logs(loop.timeout(5300 * MS), INFO) != []
    assert loop.plant.k == 0 and loop.lockstep_timeouts == 0
    # a timeout very late (the process stalled) before the loop closed: sample 0 again all the same
    assert stamps(loop.timeout(9000 * MS)) == [0]


def test_lockstep_timeout_steps_with_the_held_command_and_counts():
    loop = make(lockstep=True, lockstep_timeout=0.3)
    loop.open_loop(readers=1)
    loop.command(0, 10.0, 2.0, 0)
    first = loop.timeout(300 * MS)  # on time: the answer to sample 1 is lost
    assert first[0] == Counter('lockstep_timeouts', 1)
    assert logs(first, WARNING) == [
        'lockstep: no command stamped t = 0.005 s within 0.3 s; stepping with the held command '
        '(1 timeouts)'
    ]
    assert stamps(first) == [2 * P] and samples(first)[0].applied.tolist() == [10.0, 2.0]
    assert REARM not in first  # the periodic timer goes on by itself
    second = loop.timeout(600 * MS)
    assert second[0] == Counter('lockstep_timeouts', 2) and stamps(second) == [3 * P]
    assert logs(second) == []  # the warning at most once a second
    assert loop.lockstep_timeouts == 2 and loop.consecutive_timeouts == 2
    assert logs(loop.timeout(900 * MS)) == [] and logs(loop.timeout(1200 * MS)) == []
    assert logs(loop.timeout(1500 * MS), WARNING) != []  # a second later: warned again
    # a period that expired during a stall and is dispatched right after a re-arm: not a silence
    loop.armed(1600 * MS)
    assert loop.timeout(1650 * MS) == []
    assert loop.lockstep_timeouts == 5


def test_lockstep_timeout_fired_late_after_a_stall_waits_another_period():
    loop = make(lockstep=True, lockstep_timeout=0.3)
    loop.open_loop(readers=1)
    loop.command(0, 10.0, 2.0, 0)
    late = loop.timeout(2800 * MS)  # due at 0.3 s, fired 2.5 s late: this process was stopped
    assert late == [
        REARM,
        Log(INFO, 'lockstep: timeout fired 2.50 s late (process stalled); waiting another period'),
    ]
    assert loop.plant.k == 1 and loop.lockstep_timeouts == 0 and loop.armed_ns == 2800 * MS
    # the answer that was queued behind the timeout event steps as usual
    assert stamps(loop.command(P, 10.0, 2.0, 2801 * MS)) == [2 * P]
    # within 0.1 s of being due it is a lost answer, not a stall
    loop.armed(3000 * MS)
    assert loop.timeout(3390 * MS)[0] == Counter('lockstep_timeouts', 1)


def test_lockstep_while_paused_nothing_steps_and_unpausing_opens_the_loop_again():
    loop = make(lockstep=True, paused=True)
    assert loop.timeout(S) == [] and loop.command(0, 1.0, 0.0, S) == []
    assert loop.plant.k == 0 and not loop.loop_closed
    assert loop.set_paused(False, 2 * S) == [OPEN_LOOP, REARM]
    assert loop.armed_ns == 2 * S and stamps(loop.open_loop(readers=0)) == [0]
    assert loop.set_paused(False, 3 * S) == []  # unchanged


# -- disturbance, stop time, bad input -----------------------------------------------------
def test_lockstep_disturbance_applies_from_the_first_step_at_or_after_its_stamp():
    u = (12.0, 1.0)
    loop = make(lockstep=True)
    loop.open_loop(readers=1)
    w1, w2 = (0.05, -0.02), (-0.03, 0.01)
    assert loop.disturbance(4 * P, *w2, 0) == []  # out of order: applied by stamp
    assert loop.disturbance(2 * P + 1, *w1, 0) == []  # between samples 2 and 3: from 3 on
    states = []
    for k in range(8):
        (s,) = samples(loop.command(k * P, *u, k * MS))
        states.append(s.x)
    ref = build_plant(sim_defaults())
    expect = []
    for k in range(8):
        ref.step(u, None if k < 3 else (w1 if k < 4 else w2))
        expect.append(ref.x)
    np.testing.assert_array_equal(states, expect)  # bit for bit
    # a stamp in the past (0: "now") applies from the next step
    loop.disturbance(0, 0.0, 0.0, 0)
    loop.command(8 * P, *u, 0)
    ref.step(u)
    np.testing.assert_array_equal(loop.plant.x, ref.x)


def test_realtime_disturbance_applies_from_the_next_step_whatever_its_stamp():
    loop = make()
    ticks = Ticker(loop)
    ticks.tick()
    loop.disturbance(10 * S, 0.05, 0.0, D0)
    ref = build_plant(sim_defaults())
    ref.x = loop.plant.x.copy()
    ticks.tick()
    ref.step((0.0, 0.0), (0.05, 0.0))
    np.testing.assert_array_equal(loop.plant.x, ref.x)


def test_lockstep_equals_the_pure_plant_under_the_same_law():
    """The loop adds nothing to the plant: the lockstep run of test_sim_node.py without DDS."""
    loop = make(lockstep=True, stop_time=1.0)
    (s,) = samples(loop.open_loop(readers=1))
    loop.disturbance(500_000_000, 0.05, -0.02, 0)
    law = lambda y: (12.5 + 20.0 * (0.3 - y[0]), 3.0 * (0.5 - y[1]))  # noqa: E731
    out = []
    while not loop.stopped:
        out = loop.command(s.t_ns, *law(s.reading), 0)
        s = samples(out)[0]
    assert loop.plant.k == 200 and out[-1] is STOP
    ref = build_plant(sim_defaults())
    for _ in range(200):
        ref.step(law(ref.reading()), (0.05, -0.02) if ref.time_ns >= 500_000_000 else None)
    np.testing.assert_array_equal(loop.plant.x, ref.x)


def test_stop_time_stops_stepping_for_good():
    loop = make(lockstep=True, stop_time=0.02)
    loop.open_loop(readers=1)
    for k in range(3):
        assert loop.command(k * P, 1.0, 0.0, 0)[-1] is REARM
    last = loop.command(3 * P, 1.0, 0.0, 0)
    assert stamps(last) == [4 * P]
    assert last[-2:] == [Log(INFO, 'stop time reached (t = 0.020 s, 4 steps)'), STOP]  # no REARM
    assert loop.stopped
    assert loop.command(4 * P, 1.0, 0.0, 0) == [] and loop.timeout(10 * S) == []
    assert loop.plant.k == 4
    # realtime: a catch-up stops at the stop time too
    loop = make(stop_time=0.02)
    ticks = Ticker(loop)
    ticks.tick()
    out = ticks.tick(10 * P)
    assert stamps(out) == [2 * P, 3 * P, 4 * P] and out[-1] is STOP
    assert ticks.tick() == [] and loop.plant.k == 4


def test_stop_time_changed_while_running():
    loop = make(lockstep=True)
    loop.open_loop(readers=1)
    loop.command(0, 1.0, 0.0, 0)
    loop.configure(LoopConfig(stop_time=0.01))
    assert loop.command(P, 1.0, 0.0, 0)[-1] is STOP


def test_bad_input_is_dropped_counted_and_warned_at_most_once_a_second():
    loop = make(lockstep=True, max_torque=0.5)
    loop.open_loop(readers=1)
    loop.command(0, 4.0, 1.0, 0)
    nan = float('nan')
    first = loop.command(P, nan, 1.0, S)
    assert first == [
        Log(
            WARNING, 'dropped non-finite motor voltages [nan, 1.0]; keeping the last valid command'
        )
    ]
    assert loop.command(P, 1.0, float('inf'), S + 500 * MS) == []  # dropped, not warned again
    assert len(loop.command(P, nan, nan, 2 * S)) == 1  # a second later: warned again
    assert loop.plant.k == 1 and loop.cmd.tolist() == [4.0, 1.0]  # still waiting, last valid kept
    assert logs(loop.disturbance(0, float('inf'), 0.0, S)) == [
        'dropped non-finite disturbance torque [inf, 0.0]; keeping the last valid one'
    ]
    assert logs(loop.disturbance(0, 0.6, 0.0, S)) == [
        'dropped disturbance torque [0.6, 0.0] N·m beyond disturbance.max_torque = 0.5 N·m; '
        'keeping the last valid one'
    ]
    assert logs(loop.malformed('truncated', S)) == ['dropped malformed motor voltages: truncated']
    assert loop.dropped_messages == 6 and loop.pending_w == []
    assert loop.disturbance(0, 0.5, -0.5, S) == []  # at the limit: accepted
    assert len(loop.pending_w) == 1


def test_realtime_commands_never_step_the_plant_by_themselves():
    loop = make()
    for k in range(5):
        assert loop.command(k * P, 1.0, 0.0, k * MS) == []
    assert loop.plant.k == 0 and loop.cmd.tolist() == [1.0, 0.0] and loop.cmd_stamp_ns == 4 * P
