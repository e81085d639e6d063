"""The sim's stepping policy as a pure, time-driven state machine (no rclpy): :class:`SimLoop`.

:mod:`.sim_node` is its adapter: it decodes each message, reads the clocks, calls one method of
:class:`SimLoop` per event and carries out, in order, the effects the method returns
(:class:`Sample`: publish it; :class:`Log`; :class:`Counter`; :class:`TickGap`;
:class:`TimeReference`; :data:`REARM`; :data:`OPEN_LOOP`; :data:`STOP`). Nothing here reads a
clock: every ``now_ns`` is monotonic time in integer nanoseconds, passed in. A method's effects are
what the node did at that point before, in the same order, with the same texts.

The plant (:class:`heli_model.plant.Plant`: eqs 7–15 of the paper, RK4, saturation, encoders)
steps one period at a time with the held command (zero-order hold) and the current external
torque ``w`` (the lumped disturbance of eq 15); every step gives one :class:`Sample`, stamped
with plant time ``t_k = k·T_s``.

Realtime (:meth:`SimLoop.tick`, :meth:`SimLoop.second`)
    The first tick (also the first after a pause) anchors plant time on the tick's grid point
    (``deadline_ns``, not when it ran), with half a period of slack, so that it steps exactly
    once from any ``k``. Each later tick steps as many periods as the clock says are due, at
    most :data:`MAX_CATCH_UP` (the rest follow on the next ticks): periods beyond one per tick
    are *missed periods*; a step whose sample's answer had not arrived (the newest command's stamp
    is older than the sample) counts a *late answer*; the interval between two stepping ticks is
    the *tick gap*. :meth:`SimLoop.second` returns the last second's gap, the changed counters
    and one warning each with its share of that second.
Lockstep (:meth:`SimLoop.command`, :meth:`SimLoop.timeout`, :meth:`SimLoop.open_loop`)
    Only a command stamped with the current sample's time steps the plant (others are ignored).
    When the timeout fires without one, the plant steps with the held command (counted, and as
    consecutive timeouts towards ``command_timeout``) unless the timeout fired more than
    :data:`STALL_S` after it was due: then this process was stalled, the answer may be queued
    behind the event, and it waits another period (stepping would not be deterministic). A
    period that expired while the process was stalled and is dispatched at once (under 0.9 of
    the timeout since it was armed) is ignored. Until the first answer closes the loop it
    re-publishes the current sample (sample 0) on each timeout instead of stepping.
    Disturbances apply from the first step that starts at or after their stamp.
Both
    Safe voltages: ``command_timeout`` without a command (realtime: wall time; lockstep:
    consecutive timeouts × ``lockstep.timeout``) replaces the command by ``safe_voltages``
    until the next one ("commands are back"). Before the first command the safe voltages apply.
    Non-finite voltages or torques, and torques beyond ``disturbance.max_torque``, are dropped
    (counted, a warning at most once a second) and the last valid value is kept. At
    ``stop_time`` the plant stops stepping for good (:data:`STOP`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from heli_model.model import HeliParams
from heli_model.plant import Plant

__all__ = [
    'MAX_CATCH_UP',
    'STALL_S',
    'DEBUG',
    'INFO',
    'WARNING',
    'LoopConfig',
    'Sample',
    'Log',
    'Counter',
    'TickGap',
    'TimeReference',
    'Rearm',
    'OpenLoop',
    'Stop',
    'REARM',
    'OPEN_LOOP',
    'STOP',
    'SimLoop',
]

#: Cap on periods stepped in one realtime tick (the rest follow on the next ticks).
MAX_CATCH_UP = 50
#: a lockstep timeout that fires later than this (s) after it was due: the process was stalled
STALL_S = 0.1

DEBUG, INFO, WARNING = 'debug', 'info', 'warning'


# -- effects: what the node must do, in the order returned ----------------------------------------
@dataclass(slots=True, eq=False)
class Sample:
    """Publish the sample of plant time ``t_ns`` (``/clock`` in lockstep, the IMU, the encoder
    ``reading``, the ground truth ``x`` with ``applied`` as effort). ``params``: the plant's
    parameters of the step that led here (the IMU's acceleration)."""

    t_ns: int
    x: np.ndarray
    applied: np.ndarray
    reading: np.ndarray
    params: HeliParams


@dataclass(slots=True)
class Log:
    """Log ``text`` at ``level`` (:data:`DEBUG`, :data:`INFO` or :data:`WARNING`); throttled
    ones are throttled here already."""

    level: str
    text: str


@dataclass(slots=True)
class Counter:
    """Publish counter ``name`` (``missed_periods``, ``late_answers``, ``lockstep_timeouts``)."""

    name: str
    value: int


@dataclass(slots=True)
class TickGap:
    """Publish the longest interval between two stepping ticks of the last second, s."""

    seconds: float


@dataclass(slots=True)
class TimeReference:
    """Publish the time reference: the sample of plant time ``t_ns`` was due at monotonic
    ``due_ns`` (the node maps it to wall time)."""

    due_ns: int
    t_ns: int


@dataclass(slots=True)
class Rearm:
    """Lockstep: restart the timeout timer now, then tell :meth:`SimLoop.armed` when."""


@dataclass(slots=True)
class OpenLoop:
    """Lockstep: call :meth:`SimLoop.open_loop` with the current reader count."""


@dataclass(slots=True)
class Stop:
    """Stepping has stopped for good (stop time): cancel the tick or timeout timer."""


REARM, OPEN_LOOP, STOP = Rearm(), OpenLoop(), Stop()


@dataclass
class LoopConfig:
    """The loop's live parameters (names as in config/sim.yaml).

    Attributes:
        command_timeout: s without a command before the safe voltages apply; 0 = never.
        safe_voltages: [V_m,p, V_m,y], V.
        max_torque: largest accepted |torque| per axis, N·m; 0 = no limit.
        lockstep_timeout: wall s to wait for the answer to the latest sample.
        min_subscribers: lockstep: readers of the samples needed before the first is sent.
        stop_time: plant time at which stepping stops, s; 0 = never.
    """

    command_timeout: float = 0.0
    safe_voltages: tuple[float, float] = (0.0, 0.0)
    max_torque: float = 0.0
    lockstep_timeout: float = 1.0
    min_subscribers: int = 0
    stop_time: float = 0.0

    @classmethod
    def from_values(cls, v: Mapping[str, Any]) -> LoopConfig:
        """From the node's flattened parameters."""
        return cls(
            command_timeout=float(v['command_timeout']),
            safe_voltages=tuple(v['safe_voltages']),
            max_torque=float(v['disturbance.max_torque']),
            lockstep_timeout=float(v['lockstep.timeout']),
            min_subscribers=int(v['lockstep.min_subscribers']),
            stop_time=float(v['stop_time']),
        )


class _Second:
    """Realtime loop health over one second: ticks that stepped, late answers, missed periods,
    the longest interval between two stepping ticks (ns)."""

    __slots__ = ('ticks', 'late', 'missed', 'gap_ns')

    def __init__(self) -> None:
        self.ticks = self.late = self.missed = self.gap_ns = 0


class SimLoop:
    """The stepping policy around ``plant`` (module docstring). Not thread-safe: the node calls
    it under one lock.

    Args:
        plant: the plant to step (its ``k`` and ``time_ns`` are the loop's clock).
        config: the live parameters (:meth:`configure` replaces them).
        lockstep: lockstep mode, else realtime.
        paused: start held (:meth:`set_paused`).
        now_ns: monotonic time of creation, ns (the command watchdog starts here).

    Attributes (counters, read by the node): ``missed_periods``, ``late_answers``,
    ``longest_tick_gap_ns``, ``lockstep_timeouts``, ``dropped_messages``.
    """

    def __init__(
        self,
        plant: Plant,
        config: LoopConfig,
        *,
        lockstep: bool,
        paused: bool = False,
        now_ns: int = 0,
    ) -> None:
        self.plant = plant
        self.lockstep = bool(lockstep)
        self.paused = bool(paused)
        self.stopped = False
        #: lockstep: an answer has arrived once (until then timeouts re-publish the sample)
        self.loop_closed = False
        #: the first sample waits for readers (:meth:`open_loop`)
        self.waiting_for_readers = False
        # command state (zero-order hold); safe voltages until the first command
        self.have_cmd = False
        self.safe_active = False
        self.last_cmd_ns = now_ns
        self.cmd_stamp_ns = -1  # stamp of the newest command received
        self.consecutive_timeouts = 0
        self.w = np.zeros(2)
        self.pending_w: list[tuple[int, np.ndarray]] = []  # lockstep: (stamp ns, torque)
        self.missed_periods = 0
        self.late_answers = 0
        self.longest_tick_gap_ns = 0
        self.lockstep_timeouts = 0
        self.dropped_messages = 0
        self.t0_ns: int | None = None  # realtime: monotonic time of plant time 0, set at a tick
        self._last_step_ns: int | None = None  # realtime: when the last stepping tick ran
        self._second = _Second()
        self.armed_ns = now_ns  # lockstep: when the timeout was last (re)started
        self._throttle: dict[str, int] = {}
        self.configure(config)

    # -- configuration --------------------------------------------------------------------------
    def configure(self, config: LoopConfig) -> None:
        """New live parameters, from the next event on (the safe voltages at once if in force)."""
        self.config = config
        self.stop_ns = int(round(config.stop_time * 1e9))
        if self.safe_active or not self.have_cmd:
            self.cmd = np.asarray(config.safe_voltages, dtype=float)

    def set_paused(self, paused: bool, now_ns: int) -> list:
        """Hold the plant, or go on: realtime re-anchors plant time (and the command watchdog)
        at the next tick; lockstep sends the current sample again and restarts the timeout."""
        paused = bool(paused)
        if paused == self.paused:
            return []
        self.paused = paused
        if paused:
            return []
        if self.lockstep:
            self.armed_ns = now_ns
            return [OPEN_LOOP, REARM]  # sample k opens the loop again
        self.t0_ns = None
        return []

    # -- inputs -------------------------------------------------------------------------------
    def malformed(self, reason: str, now_ns: int) -> list:
        """A motor-voltage message that could not be decoded: dropped."""
        self.dropped_messages += 1
        return self._throttled('malformed', now_ns, f'dropped malformed motor voltages: {reason}')

    def command(self, stamp_ns: int, pitch: float, yaw: float, now_ns: int) -> list:
        """Motor voltages stamped ``stamp_ns`` arrived. Realtime: the new held command. Lockstep:
        the one answering the current sample steps the plant; another stamp is ignored."""
        if not (math.isfinite(pitch) and math.isfinite(yaw)):
            self.dropped_messages += 1
            return self._throttled(
                'voltages',
                now_ns,
                f'dropped non-finite motor voltages {[pitch, yaw]}; keeping the last valid '
                'command',
            )
        if self.stopped:
            return []
        self.cmd_stamp_ns = stamp_ns
        u = np.array((pitch, yaw))
        if not self.lockstep:
            return self._accept(u, now_ns)
        if self.paused:
            return []
        if stamp_ns != self.plant.time_ns:
            return [
                Log(
                    DEBUG,
                    f'ignored motor voltages stamped {stamp_ns} ns, waiting for '
                    f'{self.plant.time_ns} ns',
                )
            ]
        out = self._accept(u, now_ns)
        self.loop_closed = True
        self.consecutive_timeouts = 0
        self._step(out)
        if not self.stopped:
            self.armed_ns = now_ns
            out.append(REARM)
        return out

    def disturbance(self, stamp_ns: int, w_pitch: float, w_yaw: float, now_ns: int) -> list:
        """External torques (eq 15's w) stamped ``stamp_ns``: realtime applies them from the next
        step, lockstep from the first step that starts at or after the stamp (deterministic)."""
        w = np.array([w_pitch, w_yaw], dtype=float)
        if not np.all(np.isfinite(w)):
            self.dropped_messages += 1
            return self._throttled(
                'torque',
                now_ns,
                f'dropped non-finite disturbance torque {w.tolist()}; keeping the last valid one',
            )
        w_max = self.config.max_torque
        if w_max > 0.0 and np.any(np.abs(w) > w_max):
            self.dropped_messages += 1
            return self._throttled(
                'torque_limit',
                now_ns,
                f'dropped disturbance torque {w.tolist()} N·m beyond '
                f'disturbance.max_torque = {w_max:g} N·m; keeping the last valid one',
            )
        if self.lockstep:
            self.pending_w.append((stamp_ns, w))
            self.pending_w.sort(key=lambda e: e[0])
        else:
            self.w = w
        return []

    def _accept(self, u: np.ndarray, now_ns: int) -> list:
        self.cmd = u
        self.have_cmd = True
        self.last_cmd_ns = now_ns
        back, self.safe_active = self.safe_active, False
        if back:
            return [Log(INFO, f'commands are back, applying them ({u.tolist()} V)')]
        return []

    def _safe_check(self, no_command_s: float, out: list) -> None:
        timeout = self.config.command_timeout
        if timeout <= 0.0 or self.safe_active or no_command_s < timeout:
            return
        self.safe_active = True
        self.cmd = np.asarray(self.config.safe_voltages, dtype=float)
        out.append(
            Log(
                WARNING,
                f'no command for {no_command_s:.3g} s (command_timeout '
                f'{timeout:g} s): applying safe voltages {self.cmd.tolist()} V',
            )
        )

    # -- stepping -----------------------------------------------------------------------------
    def sample(self) -> Sample:
        """The current sample (what a step publishes; also sent again without a step)."""
        p = self.plant
        return Sample(p.time_ns, p.x, p.applied, p.reading(), p.params)

    def _disturbance_now(self) -> np.ndarray:
        t = self.plant.time_ns
        while self.pending_w and self.pending_w[0][0] <= t:
            self.w = self.pending_w.pop(0)[1]
        return self.w

    def _step(self, out: list) -> None:
        self.plant.step(self.cmd, self._disturbance_now())
        out.append(self.sample())
        if self.stop_ns > 0 and self.plant.time_ns >= self.stop_ns:
            self.stopped = True
            out.append(
                Log(
                    INFO,
                    f'stop time reached (t = {self.plant.time:.3f} s, {self.plant.k} steps)',
                )
            )
            out.append(STOP)

    # -- realtime -----------------------------------------------------------------------------
    def tick(self, now_ns: int, deadline_ns: int) -> list:
        """A realtime tick due at ``deadline_ns`` ran at ``now_ns``: step as many periods as are
        due (at most :data:`MAX_CATCH_UP`), count the extra ones and a late answer."""
        if self.stopped or self.paused:
            return []
        out: list = []
        period = self.plant.period_ns
        if self.t0_ns is None:
            # anchored on this tick's grid point (not on when it ran: a first tick that ran late
            # would shift every later one against the anchor) so that it steps once (also after
            # a pause, from any k), with half a period of slack: a tick a little late would
            # otherwise step twice and the next one not at all (a missed period that was not)
            self.t0_ns = deadline_ns - (self.plant.k + 1) * period - period // 2
            self.last_cmd_ns = now_ns
            self._last_step_ns = None
            # sample j is due at the tick with monotonic >= t0 + j T, about t0 + (j + 1/2) T
            out.append(
                TimeReference(self.t0_ns + self.plant.k * period + period // 2, self.plant.time_ns)
            )
        due = (now_ns - self.t0_ns) // period
        n = min(due - self.plant.k, MAX_CATCH_UP)
        if n <= 0:
            return out
        self._safe_check((now_ns - self.last_cmd_ns) * 1e-9, out)
        sec = self._second
        sec.ticks += 1
        if self._last_step_ns is not None:
            gap = now_ns - self._last_step_ns
            sec.gap_ns = max(sec.gap_ns, gap)
            self.longest_tick_gap_ns = max(self.longest_tick_gap_ns, gap)
        self._last_step_ns = now_ns
        if self.have_cmd and self.cmd_stamp_ns < self.plant.time_ns:
            # the answer to the sample published last has not come in time for this step
            self.late_answers += 1
            sec.late += 1
        if n > 1:
            self.missed_periods += n - 1
            sec.missed += n - 1
        for _ in range(n):
            self._step(out)
            if self.stopped:
                break
        return out

    def second(self) -> list:
        """Realtime, once a second: the tick gap, the changed counters, a warning each with the
        shares of the second that ended."""
        sec, self._second = self._second, _Second()
        out: list = []
        if sec.ticks:
            out.append(TickGap(sec.gap_ns * 1e-9))
        if sec.missed:
            out.append(Counter('missed_periods', self.missed_periods))
            out.append(
                Log(
                    WARNING,
                    f'late for {sec.missed} period(s) in the last second, stepped in catch-ups '
                    f'({sec.missed / (sec.ticks + sec.missed):.1%} of the periods; '
                    f'{self.missed_periods} so far)',
                )
            )
        if sec.late:
            out.append(Counter('late_answers', self.late_answers))
            out.append(
                Log(
                    WARNING,
                    f'{sec.late} of {sec.ticks} answer(s) in the last second came after the next '
                    f'tick ({sec.late / max(sec.ticks, 1):.1%}; the plant used the previous '
                    f'command; {self.late_answers} so far)',
                )
            )
        return out

    # -- lockstep -----------------------------------------------------------------------------
    def open_loop(self, readers: int) -> list:
        """Send the current sample if ``readers`` (the fewer of the two sample topics' readers)
        suffice (lockstep: ``min_subscribers``); else :attr:`waiting_for_readers`, ask again."""
        need = self.config.min_subscribers if self.lockstep else 0
        self.waiting_for_readers = readers < need
        return [] if self.waiting_for_readers else [self.sample()]

    def armed(self, now_ns: int) -> None:
        """The node restarted the timeout timer at ``now_ns`` (after :data:`REARM`)."""
        self.armed_ns = now_ns

    def timeout(self, now_ns: int) -> list:
        """The lockstep timeout timer fired at ``now_ns``: step with the held command, or wait
        (stall rule), or re-publish the sample before the loop has closed."""
        if self.stopped or self.paused:
            return []
        elapsed = (now_ns - self.armed_ns) * 1e-9
        timeout = self.config.lockstep_timeout
        if elapsed < 0.9 * timeout:
            return []  # a period that expired during a stall, dispatched late: not a silence
        if elapsed - timeout > STALL_S and self.loop_closed:
            # the timer fired well after it was due: this process was not running (a loaded
            # machine, a blocked disk write), so the answer may be queued behind this event. A
            # lost answer fires the timer on time a period from now; stepping now would not be
            # deterministic.
            self.armed_ns = now_ns
            return [REARM] + self._throttled(
                'stall',
                now_ns,
                f'lockstep: timeout fired {elapsed - timeout:.2f} s late '
                '(process stalled); waiting another period',
                level=INFO,
                period_s=5.0,
            )
        self.armed_ns = now_ns
        if not self.loop_closed:
            if self.waiting_for_readers:
                return []
            # discovery may have lost sample 0: send it again
            return [self.sample()] + self._throttled(
                'first',
                now_ns,
                'lockstep: waiting for the first command, re-published sample 0',
                level=INFO,
                period_s=5.0,
            )
        self.lockstep_timeouts += 1
        self.consecutive_timeouts += 1
        out: list = [Counter('lockstep_timeouts', self.lockstep_timeouts)]
        out += self._throttled(
            'timeout',
            now_ns,
            f'lockstep: no command stamped t = {self.plant.time:.3f} s within '
            f'{timeout:g} s; stepping with the held command '
            f'({self.lockstep_timeouts} timeouts)',
        )
        self._safe_check(self.consecutive_timeouts * timeout, out)
        self._step(out)
        return out

    # -- logging ------------------------------------------------------------------------------
    def summary(self) -> str:
        """The shutdown line: where the plant stopped and the loop's counters."""
        p = self.plant
        return (
            f'heli_sim_node: shutdown at t = {p.time:.3f} s after {p.k} steps; '
            f'missed periods: {self.missed_periods}; late answers: {self.late_answers}; '
            f'longest tick gap: {self.longest_tick_gap_ns * 1e-6:.1f} ms; lockstep timeouts: '
            f'{self.lockstep_timeouts}; dropped messages: {self.dropped_messages}'
        )

    def _throttled(
        self, key: str, now_ns: int, text: str, level: str = WARNING, period_s: float = 1.0
    ) -> list:
        """``[Log(level, text)]`` if the last one of ``key`` went out ``period_s`` ago or more
        (rclpy's throttle rule: the first always does), else ``[]``."""
        last = self._throttle.get(key)
        if last is not None and now_ns < last + period_s * 1e9:
            return []
        self._throttle[key] = now_ns
        return [Log(level, text)]
