"""The injector's loop policy without ROS (pure Python and NumPy, no rclpy).

:class:`InjectorCore` is what :mod:`heli_fault_injector.injector_node` runs under its
subscriptions, services, clients and timers. It holds the faults (a
:class:`~heli_fault_injector.faults.FaultSet`), the fault time, the input watchdog, the hold of
voltage commands and the damping sync with the sim, and it is driven by calls that pass every
time in: ``t`` a message stamp (s, plant time in both modes), ``now`` the wall clock (monotonic
s), ``clock`` the sim clock (s; only read before the first message, None without use_sim_time or
before a ``/clock``). It never reads a clock and never sends anything: each call returns the
*actions* for the node to carry out, in order:

* :class:`Log`: log ``text`` at ``level`` (throttled here already, on ``now``);
* :class:`PublishState`: publish ``/heli/fault_state`` with these faults and active flags;
* :class:`GetNominal`: call ``<sim_node>/get_parameters`` for the damping names (request ``seq``);
* :class:`SetDamping`: call ``<sim_node>/set_parameters`` with the damping ``values``
  (request ``seq``);
* :class:`Abandon`: stop waiting for request ``seq`` (remove it from its client);
* :class:`Relay`: publish these held voltage commands, in order.

An answer comes back as :meth:`InjectorCore.on_nominal` / :meth:`InjectorCore.on_set_result`
with the request's ``seq``; an answer to a request that is no longer awaited (abandoned after
``hold_timeout``) is ignored.

Fault time. "Now" of the faults is the latest relayed stamp (:meth:`InjectorCore.on_sample`,
even when it goes back: a restarted sim), before any message the sim clock, else unknown (a
requested start is then kept as given, and nothing shows as active). At each stamp ended
faults are dropped, the state is published when the active set changed, and the sim's damping
is brought in line.

The damping sync (component faults, eqs 49-50: ``B = B_nom + Phi`` or ``(1 - phi) B_nom``), one
request at a time, in the states of :class:`Sync`:

* ``UNKNOWN``: the nominal damping ``B_nom`` is not read yet; :meth:`InjectorCore.poll` (the
  node's poll timer) or a component fault to apply sends :class:`GetNominal` once the sim's
  ``get_parameters`` is reachable -> ``READING``;
* ``READING``: the answer sets ``B_nom`` (and drops scheduled component additive faults with
  ``Phi < -B_nom``, which could not be checked before) -> ``READY``; a non-numeric answer logs
  an error -> ``UNKNOWN`` (read again at the next poll);
* ``READY``: whenever the damping the faults call for at a stamp differs from the sim's, a
  :class:`SetDamping` -> ``SETTING`` (a target the sim refused is not sent again until the
  faults call for another);
* ``SETTING``: the answer acknowledges (or refuses) the values -> ``READY``.

While a request is in flight, every voltage command stamped at or after the stamp that called
for the change is held (:meth:`InjectorCore.hold`), and so is any command after a held one;
they are relayed (:class:`Relay`) when no request is left in flight, or after ``hold_timeout``
s of wall time (:meth:`InjectorCore.check_hold_timeout`, with an error; the request is
abandoned). A change asked for while a request is in flight is made when it is answered.

Input watchdog: :meth:`InjectorCore.heard` on every message of an input of :data:`INPUTS`;
:meth:`InjectorCore.check_inputs` warns (every 10 s per input) while one that was flowing has
been silent for ``input_timeout`` s, and :meth:`InjectorCore.heard` says when it is back.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, NamedTuple, Sequence, Union

import numpy as np

from heli_common.contract import graph
from heli_fault_injector.faults import (
    FaultError,
    FaultSet,
    FaultSpec,
    check_component_range,
)

__all__ = [
    'INPUTS',
    'GET_SERVICE',
    'SET_SERVICE',
    'Sync',
    'Log',
    'PublishState',
    'GetNominal',
    'SetDamping',
    'Abandon',
    'Relay',
    'Action',
    'Injected',
    'Cleared',
    'InjectorCore',
]

#: Inputs watched for silence, and who publishes them.
INPUTS: dict[str, str] = {
    graph.JOINT_STATES.name: 'heli_sim_node',
    graph.VOLTAGE_CMD.name: 'the controller',
}
#: the sim's services, as :class:`InjectorCore`'s ``ready`` predicate names them
GET_SERVICE, SET_SERVICE = 'get_parameters', 'set_parameters'


class Sync(enum.Enum):
    """State of the damping sync with the sim (see the module docstring)."""

    UNKNOWN = 'nominal damping not read'
    READING = 'get_parameters in flight'
    READY = 'nominal damping known, no request in flight'
    SETTING = 'set_parameters in flight'


class Log(NamedTuple):
    """Log ``text`` at ``level`` (``info``, ``warning`` or ``error``)."""

    level: str
    text: str


class PublishState(NamedTuple):
    """Publish ``/heli/fault_state``: ``faults`` are ``(id, spec, active)``, by id."""

    faults: tuple[tuple[int, FaultSpec, bool], ...]


class GetNominal(NamedTuple):
    """Ask the sim for its damping parameters (request ``seq``)."""

    seq: int


class SetDamping(NamedTuple):
    """Set the sim's damping to ``values`` = ``(B_p, B_y)``, N*m*s/rad (request ``seq``)."""

    seq: int
    values: tuple[float, float]


class Abandon(NamedTuple):
    """Stop waiting for request ``seq``: its answer, if any, is ignored."""

    seq: int


class Relay(NamedTuple):
    """Publish these held voltage commands, in order (the items :meth:`InjectorCore.hold` took)."""

    items: tuple[Any, ...]


Action = Union[Log, PublishState, GetNominal, SetDamping, Abandon, Relay]


class Injected(NamedTuple):
    """The answer to an inject request and what to carry out before answering."""

    success: bool
    message: str
    id: int
    actions: list[Action]


class Cleared(NamedTuple):
    """The answer to a clear request and what to carry out before answering."""

    success: bool
    message: str
    cleared: list[int]
    actions: list[Action]


#: what most calls return: nothing to do
NOTHING: tuple[Action, ...] = ()


@dataclass
class _Request:
    """The get/set request in flight."""

    seq: int
    since: float  # wall clock when it was sent, s
    target: np.ndarray | None  # the damping a set asks for (None: a get)


class InjectorCore:
    """The injector's policy, stepped by stamps and times; see the module docstring.

    Args:
        v_max: ``[V_p, V_y]``, V (the actuator additive fault scales by them).
        sim_node: the sim's node name (``/heli_sim_node``), for the log lines.
        damping_names: the sim's parameters ``[B_p, B_y]`` (what :class:`GetNominal` reads).
        hold_timeout: longest wall time a request is waited for while commands are held, s
            (0: no limit).
        input_timeout: wall time without an input, once it flowed, before a warning, s
            (0: never).
        ready: ``ready(service)`` is True when the sim's ``service`` (:data:`GET_SERVICE`,
            :data:`SET_SERVICE`) is reachable; asked just before a request would be sent.
        inputs: ``{topic: who publishes it}`` watched for silence.
    """

    def __init__(
        self,
        v_max: Sequence[float],
        *,
        sim_node: str = '/' + graph.SIM_NODE,
        damping_names: Sequence[str] = ('damping.pitch', 'damping.yaw'),
        hold_timeout: float = 2.0,
        input_timeout: float = 0.5,
        ready: Callable[[str], bool] = lambda service: True,
        inputs: Mapping[str, str] = INPUTS,
    ) -> None:
        self.faults = FaultSet(v_max)
        self.sim_node = sim_node
        self.damping_names = [str(n) for n in damping_names]
        self.hold_timeout = float(hold_timeout)
        self.input_timeout = float(input_timeout)
        self._ready = ready
        self._unchecked: set[int] = set()  # component additive faults awaiting B_nom
        # fault time
        self.t_latest: float | None = None  # latest relayed stamp, s
        self._last_active: frozenset[int] = frozenset()
        # damping sync (component faults)
        self.nominal: np.ndarray | None = None  # B_nom read from the sim
        self.applied: np.ndarray | None = None  # what we last set on the sim (None: untouched)
        self.failed: np.ndarray | None = None  # a target the sim refused (not retried)
        self._pending: _Request | None = None
        self._seq = 0
        self._resync = False  # look again once the request in flight is answered
        self.hold_from: float | None = None  # hold voltage stamps >= this while pending
        self._held: list[Any] = []
        # input watchdog (wall clock: sim time stands still when the sim is gone)
        self._inputs = dict(inputs)
        self._last_input: dict[str, float | None] = {t: None for t in self._inputs}
        self._silent: set[str] = set()
        self._warned: dict[str, float] = {}  # topic -> when its silence was last warned about
        self._logged: dict[str, float] = {}  # throttled log line -> when it was last logged

    # -- state -------------------------------------------------------------------------------
    @property
    def sync(self) -> Sync:
        """Where the damping sync is (:class:`Sync`)."""
        if self._pending is not None:
            return Sync.READING if self._pending.target is None else Sync.SETTING
        return Sync.UNKNOWN if self.nominal is None else Sync.READY

    @property
    def held(self) -> int:
        """How many voltage commands are held."""
        return len(self._held)

    def now(self, clock: float | None = None) -> float | None:
        """Fault time, s: the latest relayed stamp, else ``clock`` (the sim clock, or None)."""
        return self.t_latest if self.t_latest is not None else clock

    def _throttled(self, key: str, period: float, now: float) -> bool:
        """True if the log line ``key`` was logged less than ``period`` s before ``now``
        (else it counts as logged now); rclpy's ``throttle_duration_sec`` rule."""
        if now < self._logged.get(key, -math.inf) + period:
            return True
        self._logged[key] = now
        return False

    # -- faults ------------------------------------------------------------------------------
    def schedule(self, spec: FaultSpec) -> list[Action]:
        """Hold a fault of the ``schedule`` parameter (a component additive one is checked
        against ``B_nom`` once that is read)."""
        fault = self.faults.add(spec, require_nominal=False)
        if (spec.target, spec.model) == ('component', 'additive'):
            self._unchecked.add(fault.id)
        return [Log('info', f'scheduled fault {fault.id}: {spec.describe()}')]

    def publish_state(self, clock: float | None = None) -> PublishState:
        """The fault state now (active flags at :meth:`now`); it counts as published."""
        t = self.now(clock)
        entries, active = [], set()
        for f in self.faults.faults:
            on = t is not None and f.active_at(t)
            if on:
                active.add(f.id)
            entries.append((f.id, f.spec, on))
        self._last_active = frozenset(active)
        return PublishState(tuple(entries))

    def inject(
        self,
        target: str,
        model: str,
        magnitude: Sequence[float],
        start: float,
        duration: float,
        seed: int,
        *,
        now: float,
        clock: float | None = None,
    ) -> Injected:
        """An inject request (``heli_interfaces/srv/InjectFault``'s fields): validated
        (:meth:`FaultSpec.create`, ``Phi >= -B_nom`` when known), held, a start in the past
        moved to :meth:`now`; a component fault is applied at once when the time is known."""
        t = self.now(clock)
        try:
            spec = FaultSpec.create(target, model, list(magnitude), start, duration, seed)
            fault = self.faults.add(spec, now=t, nominal_damping=self.nominal)
        except FaultError as err:
            return Injected(False, str(err), 0, [Log('warning', f'refused fault: {err}')])
        note = ''
        if fault.spec.start != spec.start:
            note = f' (requested start {spec.start:g} s is past: starts now)'
        if spec.target == 'component' and self.nominal is None:
            note += f'; {self.sim_node} not reached yet: the damping is set when it is'
        message = f'fault {fault.id}: {fault.spec.describe()}{note}'
        out: list[Action] = [Log('info', f'injected {message}'), self.publish_state(clock)]
        if spec.target == 'component' and t is not None:
            self._sync_damping(t, now, out)
        return Injected(True, message, fault.id, out)

    def clear(self, ids: Iterable[int], *, now: float, clock: float | None = None) -> Cleared:
        """A clear request (empty ``ids``: all); the damping follows at once when time is known."""
        ids = [int(i) for i in ids]
        cleared = self.faults.remove(ids)
        self._unchecked.difference_update(cleared)
        unknown = sorted(set(ids) - set(cleared))
        message = (
            f'cleared {len(cleared)} fault(s): {cleared}'
            if not unknown
            else f'no fault with id {unknown}; cleared {cleared}'
        )
        out: list[Action] = [Log('info', message), self.publish_state(clock)]
        t = self.now(clock)
        if (self.applied is not None or self._pending is not None) and t is not None:
            self._sync_damping(t, now, out)
        return Cleared(not unknown, message, cleared, out)

    # -- relays ------------------------------------------------------------------------------
    def on_sample(self, t: float, now: float) -> Sequence[Action]:
        """A measurement or a voltage command stamped ``t`` is being relayed: at ``t``, drop
        ended faults, publish the state if the active set changed, bring the damping in line."""
        self.t_latest = t
        if not self.faults and not self._last_active and self.applied is None:
            return NOTHING  # no fault, none just ended, the sim's damping untouched
        out: list[Action] = []
        expired = self.faults.expire(t)
        active = self.faults.active_ids(t)
        for fid in expired:
            self._unchecked.discard(fid)
            out.append(Log('info', f'fault {fid} ended at t = {t:.6f} s'))
        if expired or active != self._last_active:
            for fid in sorted(active - self._last_active):
                out.append(Log('info', f'fault {fid} active from t = {t:.6f} s'))
            out.append(self.publish_state())
        if self.faults.has_target('component') or self.applied is not None:
            self._sync_damping(t, now, out)
        return out

    def hold(self, t: float, item: Any) -> bool:
        """A voltage command stamped ``t`` (``item``, whatever the node relays): True if it is
        held (it comes back in a :class:`Relay`), False if the node publishes it now."""
        if self._held or (
            self._pending is not None and self.hold_from is not None and t >= self.hold_from
        ):
            self._held.append(item)
            return True
        return False

    def _flush_held(self, out: list[Action]) -> None:
        held, self._held, self.hold_from = self._held, [], None
        if held:
            out.append(Relay(tuple(held)))

    # -- input watchdog ----------------------------------------------------------------------
    def heard(self, topic: str, now: float) -> Sequence[Action]:
        """A message of input ``topic`` arrived (before it is decoded)."""
        self._last_input[topic] = now
        if topic in self._silent:
            self._silent.discard(topic)
            self._warned.pop(topic, None)
            return [Log('info', f'{topic} is back ({self._inputs[topic]} up again): relaying')]
        return NOTHING

    def check_inputs(self, now: float) -> list[Action]:
        """Warn while an input that was flowing has been silent for ``input_timeout`` s."""
        out: list[Action] = []
        if self.input_timeout <= 0.0:
            return out
        for topic, last in self._last_input.items():
            if last is None or now - last < self.input_timeout:
                continue
            self._silent.add(topic)
            # throttled per topic: one throttled call site for both inputs let a warning about
            # one silence hide the other's for 10 s
            if now - self._warned.get(topic, -math.inf) < 10.0:
                continue
            self._warned[topic] = now
            out.append(
                Log(
                    'warning',
                    f'no {topic} for {now - last:.1f} s (input_timeout {self.input_timeout:g} s): '
                    f'is {self._inputs[topic]} running? Relaying resumes when it is back',
                )
            )
        return out

    # -- damping on the sim (component faults, eqs 49-50) ------------------------------------
    def poll(self, now: float) -> list[Action]:
        """The poll timer: read ``B_nom`` once the sim's get_parameters is reachable."""
        out: list[Action] = []
        if self.nominal is None and self._pending is None and self._ready(GET_SERVICE):
            self._request_nominal(now, out)
        return out

    def _request_nominal(self, now: float, out: list[Action]) -> None:
        self._seq += 1
        self._pending = _Request(self._seq, now, None)
        out.append(GetNominal(self._seq))

    def _awaited(self, seq: int) -> _Request | None:
        """The request in flight if it is ``seq`` (it is answered: none is in flight then)."""
        req = self._pending
        if req is None or req.seq != seq:
            return None
        self._pending = None
        return req

    def on_nominal(
        self,
        seq: int,
        values: Sequence[float | None] | None,
        now: float,
        clock: float | None = None,
    ) -> list[Action]:
        """The answer to :class:`GetNominal` ``seq``: the damping parameters' values (None for
        one that is not a number; ``values`` None: no answer)."""
        out: list[Action] = []
        if self._awaited(seq) is None:
            return out
        got = [] if values is None else list(values)
        if len(got) != 2 or any(v is None or not math.isfinite(v) for v in got):
            if not self._throttled('no numeric parameters', 5.0, now):
                out.append(
                    Log(
                        'error',
                        f'{self.sim_node} has no numeric parameters '
                        f'{self.damping_names} (got {got}); '
                        'component faults cannot be applied',
                    )
                )
        else:
            self.nominal = np.array(got, dtype=float)
            out.append(
                Log(
                    'info',
                    f'nominal damping from {self.sim_node}: '
                    f'B = [{got[0]:g}, {got[1]:g}] N*m*s/rad',
                )
            )
            self._check_deferred(clock, out)
        self._after_pending(now, clock, out)
        return out

    def _check_deferred(self, clock: float | None, out: list[Action]) -> None:
        """Check scheduled component additive faults now that B_nom is known; drop bad ones."""
        bad = []
        for f in self.faults.faults:
            if f.id in self._unchecked:
                try:
                    check_component_range(f.spec, self.nominal)
                except FaultError as err:
                    out.append(Log('error', f'scheduled fault {f.id} dropped: {err}'))
                    bad.append(f.id)
        self._unchecked.clear()
        if bad:
            self.faults.remove(bad)
            out.append(self.publish_state(clock))

    def _sync_damping(self, t: float, now: float, out: list[Action]) -> None:
        """Make the sim's damping what the component faults call for at stamp ``t``."""
        if self._pending is not None:  # one request at a time; look again when it is answered
            self._resync = True
            if self.hold_from is None and self.faults.has_target('component'):
                self.hold_from = t
            return
        if self.nominal is None:
            if self._ready(GET_SERVICE):
                self._request_nominal(now, out)
                self.hold_from = t if self.hold_from is None else min(self.hold_from, t)
                self._resync = True
            elif not self._throttled('get unreachable', 2.0, now):
                out.append(
                    Log(
                        'warning',
                        f'component fault pending but {self.sim_node}/get_parameters '
                        'is not reachable',
                    )
                )
            return
        nominal = self.nominal
        # FaultSet.damping on floats, compared as np.array_equal compares two pairs (per message:
        # no NumPy call on 2-element arrays while nothing changes)
        d0, d1 = self.faults.damping_floats(t, float(nominal[0]), float(nominal[1]))
        current = nominal if self.applied is None else self.applied
        if d0 == current[0] and d1 == current[1]:
            self.failed = None
            return
        desired = np.array((d0, d1))
        if self.failed is not None and np.array_equal(desired, self.failed):
            return
        if not self._ready(SET_SERVICE):
            if not self._throttled('set unreachable', 2.0, now):
                out.append(
                    Log(
                        'warning',
                        f'cannot set damping: {self.sim_node}/set_parameters is not reachable',
                    )
                )
            return
        self._seq += 1
        self._pending = _Request(self._seq, now, desired)
        out.append(SetDamping(self._seq, (float(desired[0]), float(desired[1]))))
        self.hold_from = t if self.hold_from is None else min(self.hold_from, t)

    def on_set_result(
        self,
        seq: int,
        results: Sequence[tuple[bool, str]] | None,
        now: float,
        clock: float | None = None,
    ) -> list[Action]:
        """The answer to :class:`SetDamping` ``seq``: ``(successful, reason)`` per parameter
        (None: no answer). Anything but two successes is a refusal."""
        out: list[Action] = []
        req = self._awaited(seq)
        if req is None:
            return out
        target = req.target
        reasons = [] if results is None else [reason for ok, reason in results if not ok]
        if results is None or reasons or len(results) != 2:
            self.failed = target
            out.append(
                Log('error', f'{self.sim_node} refused damping {target.tolist()}: {reasons}')
            )
        else:
            self.applied = None if np.array_equal(target, self.nominal) else target
            self.failed = None
            out.append(
                Log(
                    'info',
                    f'damping on {self.sim_node}: B = [{target[0]:g}, {target[1]:g}] N*m*s/rad',
                )
            )
        self._after_pending(now, clock, out)
        return out

    def _after_pending(self, now: float, clock: float | None, out: list[Action]) -> None:
        if self._resync:
            self._resync = False
            t = self.now(clock)
            if t is not None:
                self._sync_damping(t, now, out)
        if self._pending is None:
            self._flush_held(out)

    def check_hold_timeout(self, now: float) -> list[Action]:
        """The hold timer: after ``hold_timeout`` s without an answer, abandon the request and
        relay the held commands (with an error)."""
        out: list[Action] = []
        req = self._pending
        if req is None or self.hold_timeout <= 0.0:
            if req is None and self._held:
                self._flush_held(out)
            return out
        if now - req.since > self.hold_timeout:
            if not self._throttled('no answer', 2.0, now):
                out.append(
                    Log(
                        'error',
                        f'{self.sim_node} did not answer a parameter request '
                        f'within {self.hold_timeout:g} s;'
                        f' relaying {len(self._held)} held command(s)',
                    )
                )
            out.append(Abandon(req.seq))
            self._pending = None
            self._resync = False
            self._flush_held(out)
        return out

    def restore(self) -> tuple[float, float] | None:
        """At shutdown: the nominal damping to set back if a fault changed the sim's, else None."""
        if self.applied is None or self.nominal is None:
            return None
        return (float(self.nominal[0]), float(self.nominal[1]))
