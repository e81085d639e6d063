"""Pure tests of heli_fault_injector.core: the injector's policy (fault time, input watchdog,
hold of the voltage commands, damping sync with its hold timeout), fed stamps and times as the
node would, and judged by the actions it returns. No rclpy, no DDS.

The items held and relayed are strings here: the core does not look into them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heli_fault_injector.core import (
    GET_SERVICE,
    SET_SERVICE,
    Abandon,
    GetNominal,
    InjectorCore,
    Log,
    PublishState,
    Relay,
    SetDamping,
    Sync,
)
from heli_fault_injector.faults import FaultSpec, parse_schedule_entry

V_MAX = (24.0, 15.0)
B_NOM = [0.8, 0.318]
JS, CMD = '/heli/joint_states', '/heli/voltage_cmd'
OK2 = [(True, ''), (True, '')]


class Services:
    """What the core asks before a request: is the sim's service reachable (set per test)."""

    def __init__(self, get: bool = True, set: bool = True) -> None:  # noqa: A002
        self.up = {GET_SERVICE: get, SET_SERVICE: set}

    def __call__(self, service: str) -> bool:
        return self.up[service]


def make(**kwargs) -> InjectorCore:
    kwargs.setdefault('ready', Services())
    return InjectorCore(V_MAX, **kwargs)


def of(actions, kind) -> list:
    return [a for a in actions if isinstance(a, kind)]


def texts(actions, level=None) -> list[str]:
    return [a.text for a in of(actions, Log) if level is None or a.level == level]


def only(actions, kind):
    found = of(actions, kind)
    assert len(found) == 1, actions
    return found[0]


def state(actions) -> list[tuple[int, str, bool]]:
    """The last PublishState of ``actions`` as (id, target model, active)."""
    ps = of(actions, PublishState)
    assert ps, actions
    return [(i, f'{s.target} {s.model}', on) for i, s, on in ps[-1].faults]


def read_nominal(core: InjectorCore, now: float = 0.0) -> None:
    """The poll timer finds the sim and reads B_nom."""
    seq = only(core.poll(now), GetNominal).seq
    acts = core.on_nominal(seq, B_NOM, now)
    assert texts(acts) == ['nominal damping from /heli_sim_node: B = [0.8, 0.318] N*m*s/rad']
    assert core.sync is Sync.READY


def inject(core: InjectorCore, target, model, mag, start=0.0, duration=0.0, now=0.0, clock=None):
    return core.inject(target, model, mag, start, duration, 0, now=now, clock=clock)


# -- damping sync --------------------------------------------------------------------------------
def test_component_fault_sets_the_damping_holds_commands_and_restores_it():
    core = make()
    assert core.sync is Sync.UNKNOWN
    read_nominal(core)
    assert core.poll(0.1) == []  # read once
    res = inject(core, 'component', 'multiplicative', [0.5, 0.5], start=1.0, duration=1.0)
    assert res.success and res.id == 1, res.message
    assert state(res.actions) == [(1, 'component multiplicative', False)]  # time unknown yet
    assert not of(res.actions, SetDamping)

    assert not core.on_sample(0.995, 1.0)  # not active yet: the sim keeps B_nom
    assert not core.hold(0.995, 'u0.995')
    acts = core.on_sample(1.0, 1.1)
    assert texts(acts) == ['fault 1 active from t = 1.000000 s']
    assert state(acts) == [(1, 'component multiplicative', True)]
    s = only(acts, SetDamping)
    assert s.values == pytest.approx((0.4, 0.159), rel=1e-15)
    assert core.sync is Sync.SETTING and core.hold_from == 1.0
    # a command stamped before the change passes while nothing is held; from it on, all wait
    assert not core.hold(0.995, 'late 0.995')
    assert core.hold(1.0, 'u1.0')
    assert core.hold(0.999, 'u0.999')  # behind a held one: held too, order kept
    assert core.held == 2

    acts = core.on_set_result(s.seq, OK2, 1.2)
    assert texts(acts) == ['damping on /heli_sim_node: B = [0.4, 0.159] N*m*s/rad']
    assert only(acts, Relay).items == ('u1.0', 'u0.999')
    assert core.sync is Sync.READY and core.held == 0 and core.hold_from is None
    np.testing.assert_allclose(core.applied, [0.4, 0.159], rtol=1e-15)
    assert core.restore() == tuple(B_NOM)  # shutdown would set B_nom back
    assert not core.on_sample(1.5, 1.3)  # in line: nothing sent
    assert not core.hold(1.5, 'u1.5')

    acts = core.on_sample(2.0, 1.4)  # the window [1, 2) ended: B_nom back, commands held again
    assert texts(acts) == ['fault 1 ended at t = 2.000000 s']
    assert state(acts) == []
    s = only(acts, SetDamping)
    assert s.values == tuple(B_NOM)
    assert core.hold(2.0, 'u2.0')
    acts = core.on_set_result(s.seq, OK2, 1.5)
    assert only(acts, Relay).items == ('u2.0',)
    assert core.applied is None and core.restore() is None
    assert not core.on_sample(2.005, 1.6)  # nothing held, nothing to do


def test_clear_restores_and_a_change_asked_in_flight_is_made_when_answered():
    core = make()
    read_nominal(core)
    core.on_sample(0.5, 0.0)
    res = inject(core, 'component', 'additive', [0.2, -0.1], now=0.1)
    assert res.success
    s1 = only(res.actions, SetDamping)  # time known: applied at once, from t = 0.5
    assert s1.values == pytest.approx((1.0, 0.218), rel=1e-15)
    assert core.hold(0.5, 'u0.5')
    res = core.clear([], now=0.2)
    assert res.success and res.cleared == [1] and res.message == 'cleared 1 fault(s): [1]'
    assert texts(res.actions) == [res.message] and state(res.actions) == []
    assert not of(res.actions, SetDamping)  # one request at a time
    acts = core.on_set_result(s1.seq, OK2, 0.3)
    s2 = only(acts, SetDamping)  # the clear, made now
    assert s2.values == tuple(B_NOM)
    assert not of(acts, Relay)  # still in flight: still held
    acts = core.on_set_result(s2.seq, OK2, 0.4)
    assert only(acts, Relay).items == ('u0.5',)
    assert core.applied is None


def test_a_hold_times_out_relays_with_an_error_and_ignores_the_late_answer():
    core = make(hold_timeout=0.5)
    read_nominal(core)
    inject(core, 'component', 'multiplicative', [0.5, 0.5], start=1.0)
    s = only(core.on_sample(1.0, 10.0), SetDamping)
    assert core.hold(1.0, 'a') and core.hold(1.005, 'b')
    assert core.check_hold_timeout(10.4) == []
    assert core.check_hold_timeout(10.5) == []  # not yet: more than hold_timeout
    acts = core.check_hold_timeout(10.51)
    assert texts(acts, 'error') == [
        '/heli_sim_node did not answer a parameter request within 0.5 s; '
        'relaying 2 held command(s)'
    ]
    assert only(acts, Abandon).seq == s.seq
    assert only(acts, Relay).items == ('a', 'b')
    assert [type(a) for a in acts] == [Log, Abandon, Relay]
    assert core.sync is Sync.READY and core.held == 0
    assert core.on_set_result(s.seq, OK2, 10.55) == []  # given up on: ignored
    assert core.applied is None
    # the next stamp asks again (nothing was acknowledged); a second timeout within 2 s of the
    # first error abandons and relays without logging again (throttled)
    s2 = only(core.on_sample(1.01, 10.6), SetDamping)
    assert s2.seq != s.seq and core.hold(1.01, 'c')
    acts = core.check_hold_timeout(11.2)
    assert texts(acts) == [] and only(acts, Relay).items == ('c',)
    assert only(acts, Abandon).seq == s2.seq
    s3 = only(core.on_sample(1.015, 11.3), SetDamping)
    acts = core.check_hold_timeout(12.6)  # 2.09 s after the first error: logged
    assert texts(acts, 'error') == [
        '/heli_sim_node did not answer a parameter request within 0.5 s; '
        'relaying 0 held command(s)'
    ]
    assert core.on_set_result(s3.seq, OK2, 12.7) == []


def test_no_hold_timeout_waits_for_the_answer():
    core = make(hold_timeout=0.0)
    read_nominal(core)
    inject(core, 'component', 'multiplicative', [0.5, 0.5], start=1.0)
    s = only(core.on_sample(1.0, 0.0), SetDamping)
    assert core.hold(1.0, 'a')
    assert core.check_hold_timeout(1000.0) == []
    assert core.held == 1
    assert only(core.on_set_result(s.seq, OK2, 1001.0), Relay).items == ('a',)


@pytest.mark.parametrize(
    'results, reasons',
    [
        ([(False, 'parameter is read-only'), (True, '')], "['parameter is read-only']"),
        (None, '[]'),  # no answer
        ([(True, '')], '[]'),  # one result for two parameters
    ],
)
def test_a_refused_set_is_logged_relays_and_is_not_retried(results, reasons):
    core = make()
    read_nominal(core)
    inject(core, 'component', 'multiplicative', [0.5, 0.5], start=1.0, duration=1.0)
    s = only(core.on_sample(1.0, 0.0), SetDamping)
    assert core.hold(1.0, 'a')
    acts = core.on_set_result(s.seq, results, 0.1)
    assert texts(acts, 'error') == [f'/heli_sim_node refused damping [0.4, 0.159]: {reasons}']
    assert only(acts, Relay).items == ('a',)
    assert core.applied is None
    np.testing.assert_allclose(core.failed, [0.4, 0.159])
    assert not core.on_sample(1.005, 0.2)  # the same target: not sent again
    assert not core.hold(1.005, 'b')
    assert not core.on_sample(1.5, 0.3)
    # the end of the fault: the sim has B_nom still, nothing to send
    acts = core.on_sample(2.0, 0.4)
    assert texts(acts) == ['fault 1 ended at t = 2.000000 s'] and not of(acts, SetDamping)


def test_nominal_unknown_then_arriving_drops_a_bad_scheduled_fault():
    services = Services(get=False)
    core = make(ready=services)
    bad = core.schedule(parse_schedule_entry('component additive -0.9 0 0.5'))
    good = core.schedule(parse_schedule_entry('component additive 0.1 0 0.5'))
    assert texts(bad) == ['scheduled fault 1: component additive [-0.9, 0] from 0.5 s, permanent']
    assert texts(good) == ['scheduled fault 2: component additive [0.1, 0] from 0.5 s, permanent']
    # an additive component fault cannot be checked without B_nom: refused when requested
    res = inject(core, 'component', 'additive', [0.1, 0.0])
    assert not res.success and 'nominal damping not known' in res.message
    assert texts(res.actions, 'warning') == [f'refused fault: {res.message}']
    # a multiplicative one is accepted, with a note
    res = inject(core, 'component', 'multiplicative', [0.0, 0.0], start=100.0)
    assert res.success and res.message.endswith(
        '; /heli_sim_node not reached yet: the damping is set when it is'
    )
    assert core.poll(0.0) == []  # the sim's service is not there

    unreachable = ['component fault pending but /heli_sim_node/get_parameters is not reachable']
    assert texts(core.on_sample(0.5, 1.0), 'warning') == unreachable
    assert texts(core.on_sample(0.505, 2.9)) == []  # throttled: 2 s
    assert texts(core.on_sample(0.51, 3.0), 'warning') == unreachable
    assert not core.hold(0.51, 'u0.51')  # nothing in flight: nothing held

    services.up[GET_SERVICE] = True
    acts = core.on_sample(0.515, 3.1)  # a component fault to apply reads B_nom itself
    g = only(acts, GetNominal)
    assert core.sync is Sync.READING and core.hold_from == 0.515
    assert core.hold(0.515, 'u0.515')
    assert core.poll(3.2) == []  # one request at a time
    acts = core.on_nominal(g.seq, B_NOM, 3.3)
    assert texts(acts) == [
        'nominal damping from /heli_sim_node: B = [0.8, 0.318] N*m*s/rad',
        'scheduled fault 1 dropped: component additive Phi must be >= -B_nom = [-0.8, -0.318] '
        'N*m*s/rad so the damping stays >= 0, got [-0.9, 0]',
    ]
    assert state(acts) == [
        (2, 'component additive', True),
        (3, 'component multiplicative', False),
    ]
    s = only(acts, SetDamping)  # then the damping of the faults kept, at 0.515
    assert s.values == pytest.approx((0.9, 0.318), rel=1e-15)
    assert not of(acts, Relay)
    assert only(core.on_set_result(s.seq, OK2, 3.4), Relay).items == ('u0.515',)
    assert 1 not in core.faults and 2 in core.faults


def test_a_non_numeric_nominal_is_an_error_and_read_again():
    core = make()
    g = only(core.poll(0.0), GetNominal)
    acts = core.on_nominal(g.seq, [None, 0.318], 0.1)
    assert texts(acts, 'error') == [
        "/heli_sim_node has no numeric parameters ['damping.pitch', 'damping.yaw'] "
        '(got [None, 0.318]); component faults cannot be applied'
    ]
    assert core.sync is Sync.UNKNOWN
    g = only(core.poll(0.5), GetNominal)
    assert texts(core.on_nominal(g.seq, [math.nan, 0.3], 1.0)) == []  # throttled: 5 s
    g = only(core.poll(5.0), GetNominal)
    assert len(texts(core.on_nominal(g.seq, None, 5.1), 'error')) == 1  # no answer
    g = only(core.poll(5.5), GetNominal)
    assert core.on_nominal(g.seq + 1, B_NOM, 5.6) == []  # not the request in flight: ignored
    assert core.sync is Sync.READING
    assert texts(core.on_nominal(g.seq, B_NOM, 6.0)) == [
        'nominal damping from /heli_sim_node: B = [0.8, 0.318] N*m*s/rad'
    ]
    assert core.sync is Sync.READY


def test_set_unreachable_is_warned_throttled():
    services = Services(set=False)
    core = make(ready=services)
    read_nominal(core)
    inject(core, 'component', 'multiplicative', [0.5, 0.5])
    warn = ['cannot set damping: /heli_sim_node/set_parameters is not reachable']
    acts = core.on_sample(0.0, 1.0)
    assert texts(acts) == ['fault 1 active from t = 0.000000 s', *warn]
    assert texts(core.on_sample(0.005, 2.0)) == []
    assert not core.hold(0.005, 'u')
    services.up[SET_SERVICE] = True
    assert only(core.on_sample(0.01, 2.1), SetDamping).values == pytest.approx((0.4, 0.159))


# -- fault time ----------------------------------------------------------------------------------
def test_a_fault_expiring_is_logged_published_and_dropped():
    core = make()
    res = inject(core, 'sensor', 'additive', [0.2, 0.2], start=2.0, duration=1.0)
    assert res.success and state(res.actions) == [(1, 'sensor additive', False)]
    assert not core.on_sample(1.995, 0.0)
    acts = core.on_sample(2.0, 0.0)
    assert texts(acts) == ['fault 1 active from t = 2.000000 s']
    assert state(acts) == [(1, 'sensor additive', True)]
    np.testing.assert_allclose(core.faults.measure(2.0, [1.0, 2.0]), [1.2, 2.2])
    assert not core.on_sample(2.995, 0.0)  # still active: nothing new
    acts = core.on_sample(3.0, 0.0)
    assert texts(acts) == ['fault 1 ended at t = 3.000000 s']
    assert state(acts) == []
    assert len(core.faults) == 0
    assert not core.on_sample(3.005, 0.0)  # nothing held, nothing ended: the fast path
    assert not core.faults.has_target('sensor')


def test_stamps_going_back_follow_the_latest_stamp():
    """A restarted sim stamps from 0 again: the fault time is the latest stamp, not the
    largest, so a fault that had started shows as pending again and its damping goes back."""
    core = make()
    read_nominal(core)
    inject(core, 'sensor', 'additive', [0.2, 0.2], start=5.0)
    inject(core, 'component', 'multiplicative', [0.5, 0.5], start=5.0)
    acts = core.on_sample(5.0, 1.0)
    assert state(acts) == [(1, 'sensor additive', True), (2, 'component multiplicative', True)]
    s = only(acts, SetDamping)
    core.on_set_result(s.seq, OK2, 1.1)
    acts = core.on_sample(0.0, 2.0)  # back to 0
    assert texts(acts) == []  # nothing ended, nothing became active
    assert state(acts) == [(1, 'sensor additive', False), (2, 'component multiplicative', False)]
    assert only(acts, SetDamping).values == tuple(B_NOM)
    assert core.now() == 0.0
    # a request for "start 0" now starts at the new latest stamp
    res = inject(core, 'sensor', 'drift', [0.0, 0.1], now=2.1)
    assert res.message.endswith('from 0 s, permanent')
    core.on_sample(0.005, 2.2)
    res = inject(core, 'sensor', 'drift', [0.0, 0.1], start=0.0, now=2.3)
    assert '(requested start 0 s is past: starts now)' in res.message
    assert core.faults.faults[-1].spec.start == 0.005


def test_before_any_message_the_fault_time_is_the_sim_clock_or_unknown():
    core = make()
    assert core.now() is None and core.now(clock=3.0) == 3.0
    res = inject(core, 'sensor', 'additive', [0.2, 0.2], start=1.0, clock=3.0)
    assert 'requested start 1 s is past: starts now' in res.message
    assert state(res.actions) == [(1, 'sensor additive', True)]
    assert state([core.publish_state()]) == [(1, 'sensor additive', False)]  # time unknown
    res = inject(core, 'sensor', 'additive', [0.2, 0.2], start=1.0)  # no clock: kept as given
    assert res.success and core.faults.faults[-1].spec.start == 1.0


@pytest.mark.parametrize(
    'bad',
    [
        dict(target='sensor', model='additive', magnitude=[math.nan, 0.2], why='finite'),
        dict(target='sensor', model='additive', magnitude=[0.2, math.inf], why='finite'),
        dict(
            target='sensor', model='teleport', magnitude=[0.2, 0.2], why="unknown model 'teleport'"
        ),
        dict(
            target='gearbox',
            model='additive',
            magnitude=[0.2, 0.2],
            why="unknown target 'gearbox'",
        ),
        dict(target='actuator', model='multiplicative', magnitude=[1.3, 0.2], why='[0, 1]'),
        dict(
            target='sensor', model='additive', magnitude=[0.2, 0.2], duration=-1.0, why='duration'
        ),
        dict(target='sensor', model='additive', magnitude=[0.2], why='2 values'),
        dict(
            target='component',
            model='additive',
            magnitude=[-0.1, 0.0],
            why='nominal damping not known',
        ),
    ],
    ids=lambda b: b['why'],
)
def test_bad_requests_refused_with_their_reason_and_nothing_changes(bad):
    """What test_injector_node's refusal test checked over DDS case by case (it keeps two)."""
    core = make()
    core.on_sample(1.0, 0.0)
    why = bad.pop('why')
    res = core.inject(
        bad['target'],
        bad['model'],
        bad['magnitude'],
        bad.get('start', 0.0),
        bad.get('duration', 0.0),
        0,
        now=0.1,
    )
    assert not res.success and why in res.message and res.id == 0, res.message
    assert res.actions == [Log('warning', f'refused fault: {res.message}')]  # no state published
    assert len(core.faults) == 0
    assert not core.on_sample(1.005, 0.2)


def test_clear_of_an_unknown_id_fails_and_says_which():
    core = make()
    inject(core, 'sensor', 'additive', [0.2, 0.2])
    res = core.clear([42, 1], now=0.0)
    assert not res.success and res.cleared == [1]
    assert res.message == 'no fault with id [42]; cleared [1]'
    assert state(res.actions) == []


# -- input watchdog ------------------------------------------------------------------------------
def test_input_silence_warned_per_input_and_recovery_logged():
    core = make(input_timeout=0.5)
    assert core.check_inputs(100.0) == []  # never heard: not watched
    assert not core.heard(JS, 0.0) and core.heard(CMD, 0.0) == ()
    assert core.check_inputs(0.45) == []
    acts = core.check_inputs(0.6)
    assert texts(acts, 'warning') == [
        'no /heli/joint_states for 0.6 s (input_timeout 0.5 s): is heli_sim_node running? '
        'Relaying resumes when it is back',
        'no /heli/voltage_cmd for 0.6 s (input_timeout 0.5 s): is the controller running? '
        'Relaying resumes when it is back',
    ]
    assert core.check_inputs(5.0) == []  # each warned at most every 10 s
    assert texts(core.heard(CMD, 6.0)) == [
        '/heli/voltage_cmd is back (the controller up again): relaying'
    ]
    assert not core.heard(CMD, 6.005)  # back once
    acts = core.check_inputs(7.0)  # the controller's new silence is not hidden by the sim's
    assert texts(acts) == [
        'no /heli/voltage_cmd for 1.0 s (input_timeout 0.5 s): is the controller running? '
        'Relaying resumes when it is back'
    ]
    assert texts(core.check_inputs(10.6)) == [
        'no /heli/joint_states for 10.6 s (input_timeout 0.5 s): is heli_sim_node running? '
        'Relaying resumes when it is back'
    ]
    assert texts(core.heard(JS, 11.0)) == [
        '/heli/joint_states is back (heli_sim_node up again): relaying'
    ]


def test_input_timeout_zero_never_warns():
    core = make(input_timeout=0.0)
    core.heard(JS, 0.0)
    assert core.check_inputs(1000.0) == []
    assert not core.heard(JS, 1001.0)


# -- what the node relays ------------------------------------------------------------------------
def test_actuator_and_sensor_effects_come_from_the_fault_set():
    core = make()
    spec = FaultSpec.create('actuator', 'additive', [0.5, 0.0], 2.5)
    assert texts(core.schedule(spec)) == [
        'scheduled fault 1: actuator additive [0.5, 0] from 2.5 s, permanent'
    ]
    core.on_sample(3.5, 0.0)
    np.testing.assert_allclose(core.faults.actuate(3.5, [20.0, 1.0]), [8.0, 1.0])
    np.testing.assert_allclose(core.faults.actuate(2.495, [20.0, 1.0]), [20.0, 1.0])
    assert not core.hold(3.5, 'u')  # no component fault: nothing is ever held
