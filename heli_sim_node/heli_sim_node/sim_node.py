"""ROS 2 node ``heli_sim_node``: the simulated 2-DOF helicopter
(thin adapter around :mod:`.plant`).

Publishes ``/heli/joint_states`` (encoder angles), ``/heli/ground_truth`` (true angles, rates
and the applied voltages as effort) and, with ``imu.enable``, ``/heli/imu_raw`` (sensor_msgs/Imu,
the body IMU of :mod:`.imu`; the injector relays it to ``/heli/imu``; in realtime only while it
has a reader) once per sample, stamped with the plant's own time
``t_k = k · T_s`` (0 at the first sample, in both modes); applies ``/heli/motor_voltages`` with a
zero-order hold and ``/heli/disturbance`` torques (``torque.y`` pitch, ``torque.z`` yaw).

Modes (parameter ``mode``):

* ``realtime``: a 200 Hz tick on absolute monotonic deadlines, in a thread of its own
  (:class:`heli_common.system.periodic.PeriodicThread`; rclpy's timers drift); on each tick the
  plant steps as many periods as the wall clock says with the newest command (zero-order hold). Two
  counters (std_msgs/UInt64, transient-local, published once a second when they changed, and
  logged at shutdown): ``~/missed_periods``, the periods the sim was late for (stepped in a
  catch-up); ``~/late_answers``, the samples whose answer had not arrived by the next tick (the
  step used an older command). Either one warns at most once a second with its share over that
  second. ``~/tick_gap`` (std_msgs/Float64, each second): the longest interval between two
  ticks that stepped over the last second, s (5 ms when all is well; a tick held up shows
  here, however it was caught up). ``~/time_reference`` (sensor_msgs/TimeReference,
  transient-local) maps plant time to wall time: ``header.stamp`` is the wall time at which the
  sample of plant time ``time_ref`` was due; the controller reports each answer's
  ``measurement_age`` from it.
* ``lockstep``: publishes ``/clock = t_k`` then the samples, and steps only when
  ``/heli/motor_voltages`` stamped ``t_k`` arrives; after ``lockstep.timeout`` wall seconds it
  logs, holds the last command and steps (counted in ``~/lockstep_timeouts``). Until the first
  answer it re-publishes sample 0 each timeout instead of stepping.

References
----------
The paper (``shared/paper``), eqs 7–15; SPEC §2 (graph), §3 (model).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any, Callable

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState, TimeReference
from std_msgs.msg import Float64, UInt64

from heli_common.contract import graph
from heli_common.contract.errors import MalformedMessage
from heli_common.contract.params import package_defaults
from heli_common.runtime.node_main import (
    REALTIME_HOUSEKEEPING_NICE,
    REALTIME_PRIORITY,
    HeliNode,
    declare_described,
    realtime_scheduling,
    run_node,
)
from heli_common.runtime.qos import DATA, FRESHEST, LATCHED
from heli_common.system.periodic import PeriodicThread
from heli_common.wire.cdr import decode_motor_voltages, encode_clock, encode_joint_state
from heli_common.wire.conversions import ns_to_stamp, stamp_to_ns
from heli_common.wire.imu_msg import sample_to_cdr
from heli_interfaces.msg import MotorVoltages
from heli_model.imu import ImuModel, ImuParams
from heli_model.model import dynamics
from heli_sim_node.params import MODEL_SPECS, SIM_SPECS, build_plant, check, configure_plant

__all__ = ['SimNode', 'SPECS', 'main']

NODE_NAME = graph.SIM_NODE

#: Every parameter of the node (defaults in config/sim.yaml).
SPECS = [*SIM_SPECS, REALTIME_PRIORITY, REALTIME_HOUSEKEEPING_NICE, *MODEL_SPECS]

#: Cap on periods stepped in one realtime tick (the rest follow on the next ticks).
_MAX_CATCH_UP = 50


#: a lockstep timeout that fires later than this after it was due means the process was stalled
_STALL_S = 0.1


#: realtime: the GIL switch interval, s (Python's 5 ms default would let a callback of the
#: executor thread hold the tick thread back by a whole period)
_SWITCH_S = 0.0005


class _Second:
    """Realtime loop health over one second: ticks that stepped, late answers, missed periods,
    the longest interval between two stepping ticks (ns)."""

    __slots__ = ('ticks', 'late', 'missed', 'gap_ns')

    def __init__(self) -> None:
        self.ticks = self.late = self.missed = self.gap_ns = 0


class SimNode(HeliNode):
    """The plant node; see the module docstring and heli_sim_node/README.md."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        #: called once stop_time is reached with exit_at_stop (default :meth:`_exit`: ends the
        #: process); a process hosting several nodes replaces it (heli_stack)
        self.on_exit: Callable[[], None] = self._exit
        defaults = package_defaults('heli_sim_node', 'sim.yaml', NODE_NAME)
        try:
            self._values = declare_described(self, SPECS, defaults, self._check)
        except ParameterException as err:  # wrong type or range given at start-up
            hint = ' (floats need a decimal point, e.g. 1.0)' if 'INTEGER' in str(err) else ''
            raise ValueError(f'{err}{hint}') from err
        reason = self._check({})
        if reason:
            raise ValueError(reason)
        self.add_post_set_parameters_callback(self._after_set)
        v = self._values
        self._lockstep = v['mode'] == 'lockstep'
        self.plant = build_plant(v)
        self._stop_ns = self._stop_time_ns(v)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        # command state (zero-order hold); safe voltages until the first command
        self._cmd = np.asarray(v['safe_voltages'], dtype=float)
        self._have_cmd = False
        self._safe_active = False
        self._last_cmd_wall = time.monotonic()
        self._consecutive_timeouts = 0
        self._w = np.zeros(2)
        self._pending_w: list[tuple[int, np.ndarray]] = []  # lockstep: (stamp ns, torque)

        # counters a test or a runner can read without parameters
        self.missed_periods = 0
        self.late_answers = 0
        self._cmd_stamp_ns = -1  # stamp of the newest command received
        self._second = _Second()  # realtime: what the last second held, for the warnings
        self._last_step_ns: int | None = None  # realtime: monotonic time of the last stepping tick
        self.longest_tick_gap_ns = 0
        self.lockstep_timeouts = 0
        self.dropped_messages = 0
        self._loop_closed = False
        self._stopped = False
        self._paused = bool(v['paused'])
        self._lock = threading.Lock()  # plant and command state: executor vs realtime tick

        # deep writers: a catch-up sends up to 50 samples in one burst, and a reliable keep-last
        # writer drops what a slower reader (the recorder) has not acknowledged yet
        self._pub_js = self.create_publisher(JointState, graph.JOINT_STATES.name, DATA)
        self._pub_gt = self.create_publisher(JointState, graph.GROUND_TRUTH.name, DATA)
        self._imu = ImuModel(ImuParams.from_mapping(v)) if v['imu.enable'] else None
        self._imu_msg: bytes | None = None  # the serialized sample (re-published as it is)
        self._imu_ns = -1
        self._pub_imu = (
            self.create_publisher(Imu, graph.IMU_RAW.name, DATA) if self._imu is not None else None
        )
        # realtime: the IMU only while someone reads it (looked at twice a second); lockstep
        # always, or the noise draws would depend on when discovery matched a reader
        self._imu_wanted = self._imu is not None
        if self._imu is not None and not self._lockstep:
            self._imu_wanted = False
            self.create_timer(0.5, self._watch_imu_readers, clock=self._steady)
        self._pub_missed = self.create_publisher(UInt64, graph.SIM_MISSED_PERIODS.name, LATCHED)
        self._pub_late = self.create_publisher(UInt64, graph.SIM_LATE_ANSWERS.name, LATCHED)
        self._pub_timeouts = self.create_publisher(
            UInt64, graph.SIM_LOCKSTEP_TIMEOUTS.name, LATCHED
        )
        self._pub_time_ref = self.create_publisher(
            TimeReference, graph.SIM_TIME_REFERENCE.name, LATCHED
        )
        self._pub_gap = (
            None
            if self._lockstep
            else self.create_publisher(Float64, graph.SIM_TICK_GAP.name, LATCHED)
        )
        self._pub_clock = (
            self.create_publisher(ClockMsg, graph.CLOCK_TOPIC.name, DATA)
            if self._lockstep
            else None
        )
        # keep-last 1: the newest command is the one applied (SPEC 2, freshest sample wins)
        self.create_subscription(
            MotorVoltages, graph.MOTOR_VOLTAGES_TOPIC.name, self._on_voltages, FRESHEST, raw=True
        )
        self.create_subscription(WrenchStamped, graph.DISTURBANCE.name, self._on_disturbance, DATA)
        self._publish_counter(self._pub_missed, 0)
        self._publish_counter(self._pub_late, 0)
        self._publish_counter(self._pub_timeouts, 0)

        self._wait_timer = None
        if not self._paused:
            self._open_loop()
        if self._lockstep:
            self._armed_at = time.monotonic()  # when the lockstep timeout was last (re)started
            self._timer = self.create_timer(
                v['lockstep.timeout'], self._on_lockstep_timeout, clock=self._steady
            )
        else:
            self._t0_ns: int | None = None  # anchored at the first tick
            self._timer = PeriodicThread(
                self.plant.dt,
                self._tick_in_thread,
                name='heli_sim_tick',
                priority=int(v['realtime.priority']),
            )
            self.create_timer(1.0, self._each_second, clock=self._steady)
        self.get_logger().info(
            f'{v["mode"]} at {v["rate_hz"]:g} Hz, {self.plant.substeps} RK4 substeps, '
            f'x0 = {self.plant.x.tolist()}, B = [{v["damping.pitch"]}, {v["damping.yaw"]}], '
            f'stop_time = {v["stop_time"]:g} s'
        )
        # Parameter services before the tick thread starts: rclpy holds the GIL while it creates
        # each (over 120 ms for one, seen here), which starved the started tick of 64-67
        # periods at every few start-ups. Requests are served once the node spins, after
        # __init__, so a node that answers is still complete.
        self.ready()
        if not self._lockstep:
            realtime_scheduling(
                self,
                int(v['realtime.priority']),
                int(v['realtime.housekeeping_nice']),
            )
            sys.setswitchinterval(_SWITCH_S)
            self._timer.start()

    # -- parameters ---------------------------------------------------------------------------
    def _stop_time_ns(self, v: dict[str, Any]) -> int:
        return int(round(float(v['stop_time']) * 1e9))

    def _check(self, own: dict[str, Any]) -> str | None:
        """Cross-parameter validation of a proposed change; a reason to refuse, or None."""
        return check({**self._values, **own})

    def _after_set(self, params: list[Parameter]) -> None:
        """Apply accepted parameter changes to the running plant (from the next step on)."""
        own = {p.name: p.value for p in params if p.name in self._values}
        if not own:
            return
        with self._lock:  # the realtime tick thread steps this plant
            self._values.update(own)
            v = self._values
            configure_plant(self.plant, v)
            self._stop_ns = self._stop_time_ns(v)
            if self._safe_active or not self._have_cmd:
                self._cmd = np.asarray(v['safe_voltages'], dtype=float)
        if 'paused' in own and bool(own['paused']) != self._paused:
            self._paused = bool(own['paused'])
            if not self._paused:
                self._last_cmd_wall = time.monotonic()
                if self._lockstep:
                    self._open_loop()  # sample k opens the loop again
                    self._reset_lockstep_timer()
                else:
                    self._t0_ns = None  # re-anchor plant time to the wall clock at the next tick
        self.get_logger().info(
            'parameters set: ' + ', '.join(f'{k} = {val}' for k, val in own.items())
        )

    # -- inputs -------------------------------------------------------------------------------
    def _on_voltages(self, data: bytes) -> None:
        # a raw subscription (heli_common.wire.cdr): no rosidl message built per control step
        try:
            msg = decode_motor_voltages(data)
        except MalformedMessage as err:
            self.dropped_messages += 1
            self.get_logger().warning(
                f'dropped malformed motor voltages: {err}', throttle_duration_sec=1.0
            )
            return
        if not (math.isfinite(msg.pitch) and math.isfinite(msg.yaw)):
            self.dropped_messages += 1
            self.get_logger().warning(
                f'dropped non-finite motor voltages {[msg.pitch, msg.yaw]}; keeping the last '
                'valid command',
                throttle_duration_sec=1.0,
            )
            return
        u = np.array((msg.pitch, msg.yaw))
        if self._stopped:
            return
        self._cmd_stamp_ns = msg.stamp_ns
        if self._lockstep:
            if self._paused:
                return
            stamp = msg.stamp_ns
            if stamp != self.plant.time_ns:
                self.get_logger().debug(
                    f'ignored motor voltages stamped {stamp} ns, waiting for '
                    f'{self.plant.time_ns} ns'
                )
                return
            self._accept_command(u)
            self._loop_closed = True
            self._consecutive_timeouts = 0
            self._step_once()
            if not self._stopped:
                self._reset_lockstep_timer()
        else:
            self._accept_command(u)

    def _accept_command(self, u: np.ndarray) -> None:
        with self._lock:
            self._cmd = u
            self._have_cmd = True
            self._last_cmd_wall = time.monotonic()
            back, self._safe_active = self._safe_active, False
        if back:
            self.get_logger().info(f'commands are back, applying them ({u.tolist()} V)')

    def _on_disturbance(self, msg: WrenchStamped) -> None:
        w = np.array([msg.wrench.torque.y, msg.wrench.torque.z], dtype=float)
        if not np.all(np.isfinite(w)):
            self.dropped_messages += 1
            self.get_logger().warning(
                f'dropped non-finite disturbance torque {w.tolist()}; keeping the last valid one',
                throttle_duration_sec=1.0,
            )
            return
        w_max = float(self._values['disturbance.max_torque'])
        if w_max > 0.0 and np.any(np.abs(w) > w_max):
            self.dropped_messages += 1
            self.get_logger().warning(
                f'dropped disturbance torque {w.tolist()} N·m beyond '
                f'disturbance.max_torque = {w_max:g} N·m; keeping the last '
                'valid one',
                throttle_duration_sec=1.0,
            )
            return
        if self._lockstep:
            # deterministic: applied from the first step that starts at or after its stamp
            self._pending_w.append((stamp_to_ns(msg.header.stamp), w))
            self._pending_w.sort(key=lambda e: e[0])
        else:
            self._w = w

    def _safe_check(self, no_command_s: float) -> None:
        timeout = float(self._values['command_timeout'])
        if timeout <= 0.0 or self._safe_active or no_command_s < timeout:
            return
        self._safe_active = True
        self._cmd = np.asarray(self._values['safe_voltages'], dtype=float)
        self.get_logger().warning(
            f'no command for {no_command_s:.3g} s (command_timeout '
            f'{timeout:g} s): applying safe voltages {self._cmd.tolist()} V'
        )

    # -- stepping -----------------------------------------------------------------------------
    def _disturbance_now(self) -> np.ndarray:
        t = self.plant.time_ns
        while self._pending_w and self._pending_w[0][0] <= t:
            self._w = self._pending_w.pop(0)[1]
        return self._w

    def _step_once(self) -> None:
        self.plant.step(self._cmd, self._disturbance_now())
        self._publish_sample()
        if self._stop_ns > 0 and self.plant.time_ns >= self._stop_ns:
            self._stop()

    def _tick_in_thread(self) -> None:
        with self._lock:
            try:
                self._on_tick()
            except Exception as err:  # noqa: BLE001 - a thread's exception would end the sim
                if not self.context.ok():
                    self._timer.cancel()
                    return
                self.get_logger().error(
                    f'realtime tick failed: {err!r}', throttle_duration_sec=1.0
                )

    def _on_tick(self) -> None:
        """Realtime: step as many periods as the wall clock says, count the extra ones."""
        if self._stopped or self._paused:
            return
        now = time.monotonic_ns()
        period = self.plant.period_ns
        if self._t0_ns is None:
            # anchored on this tick's grid point (not on when it ran: a first tick that ran late
            # would shift every later one against the anchor) so that it steps once (also after
            # a pause, from any k), with half a period of slack: a tick a little late would
            # otherwise step twice and the next one not at all (a missed period that was not)
            self._t0_ns = self._timer.deadline_ns - (self.plant.k + 1) * period - period // 2
            self._last_cmd_wall = time.monotonic()
            self._last_step_ns = None
            self._publish_time_reference(self._t0_ns)
        due = (now - self._t0_ns) // period
        n = min(due - self.plant.k, _MAX_CATCH_UP)
        if n <= 0:
            return
        self._safe_check(time.monotonic() - self._last_cmd_wall)
        sec = self._second
        sec.ticks += 1
        if self._last_step_ns is not None:
            gap = now - self._last_step_ns
            sec.gap_ns = max(sec.gap_ns, gap)
            self.longest_tick_gap_ns = max(self.longest_tick_gap_ns, gap)
        self._last_step_ns = now
        if self._have_cmd and self._cmd_stamp_ns < self.plant.time_ns:
            # the answer to the sample published last has not come in time for this step
            self.late_answers += 1
            sec.late += 1
        if n > 1:
            self.missed_periods += n - 1
            sec.missed += n - 1
        for _ in range(n):
            self._step_once()
            if self._stopped:
                break

    def _each_second(self) -> None:
        """Realtime: publish changed counters; warn with the shares of the last second."""
        with self._lock:
            sec, self._second = self._second, _Second()
        if sec.ticks:
            self._pub_gap.publish(Float64(data=sec.gap_ns * 1e-9))
        if sec.missed:
            self._publish_counter(self._pub_missed, self.missed_periods)
            self.get_logger().warning(
                f'late for {sec.missed} period(s) in the last second, stepped in catch-ups '
                f'({sec.missed / (sec.ticks + sec.missed):.1%} of the periods; '
                f'{self.missed_periods} so far)'
            )
        if sec.late:
            self._publish_counter(self._pub_late, self.late_answers)
            self.get_logger().warning(
                f'{sec.late} of {sec.ticks} answer(s) in the last second came after the next tick '
                f'({sec.late / max(sec.ticks, 1):.1%}; the plant used the previous command; '
                f'{self.late_answers} so far)'
            )

    def _publish_time_reference(self, t0_mono_ns: int) -> None:
        """Plant time <-> wall time on the system clock. Sample ``j`` is due at the tick with
        ``monotonic >= t0 + j T``; with the half period of slack that tick comes at about
        ``t0 + (j + 1/2) T``."""
        wall_t0 = time.time_ns() - (time.monotonic_ns() - t0_mono_ns)
        period = self.plant.period_ns
        msg = TimeReference(
            source='heli_sim_node realtime: wall time at which the sample of '
            'plant time time_ref was due'
        )
        ns_to_stamp(wall_t0 + self.plant.k * period + period // 2, msg.header.stamp)
        ns_to_stamp(self.plant.time_ns, msg.time_ref)
        self._pub_time_ref.publish(msg)

    def _reset_lockstep_timer(self) -> None:
        self._timer.reset()
        self._armed_at = time.monotonic()

    def _on_lockstep_timeout(self) -> None:
        if self._stopped or self._paused:
            return
        now = time.monotonic()
        elapsed = now - self._armed_at
        timeout = float(self._values['lockstep.timeout'])
        if elapsed < 0.9 * timeout:
            return  # a period that expired during a stall, dispatched late: not a silence
        if elapsed - timeout > _STALL_S and self._loop_closed:
            # the timer fired well after it was due: this process was not running (a loaded
            # machine, a blocked disk write), so the answer may be queued behind this event. A
            # lost answer fires the timer on time a period from now; stepping now would not be
            # deterministic.
            self._reset_lockstep_timer()
            self.get_logger().info(
                f'lockstep: timeout fired {elapsed - timeout:.2f} s late '
                '(process stalled); waiting another period',
                throttle_duration_sec=5.0,
            )
            return
        self._armed_at = now
        if not self._loop_closed:
            if self._wait_timer is not None:
                return  # still waiting for subscribers
            self._publish_sample()  # discovery may have lost sample 0: send it again
            self.get_logger().info(
                'lockstep: waiting for the first command, re-published sample 0',
                throttle_duration_sec=5.0,
            )
            return
        self.lockstep_timeouts += 1
        self._consecutive_timeouts += 1
        self._publish_counter(self._pub_timeouts, self.lockstep_timeouts)
        self.get_logger().warning(
            f'lockstep: no command stamped t = {self.plant.time:.3f} s within '
            f'{self._values["lockstep.timeout"]:g} s; stepping with the held command '
            f'({self.lockstep_timeouts} timeouts)',
            throttle_duration_sec=1.0,
        )
        self._safe_check(self._consecutive_timeouts * float(self._values['lockstep.timeout']))
        self._step_once()

    def _open_loop(self) -> None:
        """Publish the current sample; lockstep waits for ``lockstep.min_subscribers`` first."""
        need = int(self._values['lockstep.min_subscribers']) if self._lockstep else 0
        if (
            min(self._pub_js.get_subscription_count(), self._pub_gt.get_subscription_count())
            >= need
        ):
            if self._wait_timer is not None:
                self.destroy_timer(self._wait_timer)
                self._wait_timer = None
            self._publish_sample()
        elif self._wait_timer is None:
            self._wait_timer = self.create_timer(0.01, self._open_loop, clock=self._steady)

    def _stop(self) -> None:
        self._stopped = True
        self._timer.cancel()
        self.get_logger().info(
            f'stop time reached (t = {self.plant.time:.3f} s, {self.plant.k} steps)'
        )
        if self._values['exit_at_stop']:
            self.on_exit()

    def _exit(self) -> None:
        """Let the readers in other processes acknowledge the last sample, then shut down."""
        for pub in (self._pub_js, self._pub_gt):
            pub.wait_for_all_acked(Duration(seconds=2.0))
        rclpy.try_shutdown(context=self.context)

    # -- outputs ------------------------------------------------------------------------------
    def _publish_sample(self) -> None:
        t_ns = self.plant.time_ns
        if self._pub_clock is not None:
            self._pub_clock.publish(encode_clock(t_ns))
        if self._imu_wanted:  # before the encoders: a consumer pairing by stamp has it first
            if self._imu_msg is None or self._imu_ns != t_ns:  # a re-published sample: same draw
                x = self.plant.x
                acc = (
                    dynamics(self.plant.params, x, self.plant.applied)[2:]
                    if self._imu.needs_acceleration
                    else None
                )
                self._imu_msg, self._imu_ns = sample_to_cdr(self._imu, t_ns, x, acc), t_ns
            self._pub_imu.publish(self._imu_msg)
        # serialized directly (heli_common.wire.cdr): the loop's hot path builds no rosidl messages
        reading = self.plant.reading()
        self._pub_js.publish(
            encode_joint_state(t_ns, graph.JOINT_NAMES, (float(reading[0]), float(reading[1])))
        )
        x, u = self.plant.x, self.plant.applied
        self._pub_gt.publish(
            encode_joint_state(
                t_ns,
                graph.JOINT_NAMES,
                (float(x[0]), float(x[1])),
                (float(x[2]), float(x[3])),
                (float(u[0]), float(u[1])),
            )
        )

    def _watch_imu_readers(self) -> None:
        self._imu_wanted = self._pub_imu.get_subscription_count() > 0

    @staticmethod
    def _publish_counter(pub, value: int) -> None:
        pub.publish(UInt64(data=int(value)))

    def close(self) -> None:
        """Called by run_node at shutdown: stop the realtime tick, then the counters, once."""
        if not self._lockstep:
            self._timer.cancel()
        line = (
            f'heli_sim_node: shutdown at t = {self.plant.time:.3f} s after {self.plant.k} steps; '
            f'missed periods: {self.missed_periods}; late answers: {self.late_answers}; '
            f'longest tick gap: {self.longest_tick_gap_ns * 1e-6:.1f} ms; lockstep timeouts: '
            f'{self.lockstep_timeouts}; dropped messages: {self.dropped_messages}'
        )
        print(line, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Console script ``heli_sim_node``."""
    return run_node(
        SimNode,
        argv,
        description='Simulated 2-DOF helicopter plant (paper eqs 7-15): '
        'publishes /heli/joint_states and /heli/ground_truth, applies '
        '/heli/motor_voltages and /heli/disturbance.',
        specs=SPECS,
        epilog='modes: realtime (default) or lockstep; see heli_sim_node/README.md',
    )


if __name__ == '__main__':
    sys.exit(main())
