"""ROS 2 node ``heli_sim_node``: the simulated 2-DOF helicopter (thin adapter around :mod:`.plant`).

Publishes ``/heli/joint_states`` (encoder angles), ``/heli/ground_truth`` (true angles, rates
and the applied voltages as effort) and, with ``imu.enable``, ``/heli/imu_raw`` (sensor_msgs/Imu,
the body IMU of :mod:`.imu`; the injector relays it to ``/heli/imu``) once per sample, stamped with the plant's own time
``t_k = k · T_s`` (0 at the first sample, in both modes); applies ``/heli/motor_voltages`` with a
zero-order hold and ``/heli/disturbance`` torques (``torque.y`` pitch, ``torque.z`` yaw).

Modes (parameter ``mode``):

* ``realtime``: a 200 Hz steady-clock timer; on each tick the plant steps as many periods as the
  wall clock says (rclpy skips late ticks), the extra ones are counted as missed periods
  (``~/missed_periods``, std_msgs/UInt64, transient-local; also logged at shutdown).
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
import time
from typing import Any, Callable

import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import UInt64

from heli_common.cdr import decode_motor_voltages, encode_clock, encode_joint_state
from heli_common.conversions import JOINT_NAMES, MalformedMessage, stamp_to_ns
from heli_common.node_main import HeliNode, declare_described, run_node
from heli_common.params import ParamSpec, package_defaults
from heli_interfaces.msg import MotorVoltages
from heli_model.imu import ImuModel, ImuParams
from heli_common.imu_msg import sample_to_message
from heli_model.model import PARAM_DOC, dynamics
from heli_model.plant import EndStops, Plant, plant_params

__all__ = ['SimNode', 'SPECS', 'main']

NODE_NAME = 'heli_sim_node'

_MODEL_SPECS = [
    ParamSpec(f'model.{name}', f'{doc}; live, must be > 0 (and <= 1e6, a sanity bound)',
              min=0.0, max=1e6)
    for name, doc in PARAM_DOC.items() if name not in ('b_p', 'b_y')
]

#: Every parameter of the node (defaults in config/sim.yaml).
SPECS = [
    ParamSpec('mode', 'timing: realtime (wall-clock timer, zero-order hold) or lockstep '
              '(publish /clock, step when the command answering the latest sample arrives)',
              choices=('realtime', 'lockstep'), read_only=True),
    ParamSpec('rate_hz', 'sample and control rate, Hz (period T_s = 1/rate_hz)',
              min=1.0, max=10000.0, read_only=True),
    ParamSpec('substeps', 'RK4 steps per sample period (integration step T_s/substeps)',
              min=1, max=1000),
    ParamSpec('encoder.counts_pitch', 'pitch encoder resolution, counts/rev', min=1, max=2**31 - 1),
    ParamSpec('encoder.counts_yaw', 'yaw encoder resolution, counts/rev', min=1, max=2**31 - 1),
    ParamSpec('end_stops.enable', 'pitch end stops on (θ clipped, inelastic) or off'),
    ParamSpec('end_stops.pitch_min', 'lower pitch stop, rad (real rig rests at -0.7069)',
              min=-math.pi, max=math.pi),
    ParamSpec('end_stops.pitch_max', 'upper pitch stop, rad', min=-math.pi, max=math.pi),
    ParamSpec('initial_state', '[θ, ψ, θ̇, ψ̇] at t = 0, rad and rad/s', read_only=True),
    ParamSpec('damping.pitch', 'B_p, viscous damping about the pitch axis (eq 13), N·m·s/rad; live',
              min=0.0),
    ParamSpec('damping.yaw', 'B_y, viscous damping about the yaw axis (eq 14), N·m·s/rad; live',
              min=0.0),
    ParamSpec('command_timeout', 'seconds without motor voltages before safe_voltages apply '
              '(realtime: wall time; lockstep: consecutive lockstep timeouts x lockstep.timeout); '
              '0 = never', min=0.0),
    ParamSpec('safe_voltages', '[V_m,p, V_m,y] applied on command timeout, V (default motors off); '
              'within the limits model.v_max_p, model.v_max_y'),
    ParamSpec('disturbance.max_torque', 'largest |torque| per axis accepted on /heli/disturbance, '
              'N·m; larger ones are dropped like NaN (0 = no limit)', min=0.0),
    ParamSpec('lockstep.timeout', 'wall seconds to wait for the command answering the latest '
              'sample before stepping with the held command', min=0.001, max=3600.0),
    ParamSpec('lockstep.min_subscribers', 'lockstep: publish the first sample only once '
              '/heli/joint_states and /heli/ground_truth each have this many subscribers '
              '(heli_experiment: the recorder must not miss sample 0)', min=0, max=1000),
    ParamSpec('stop_time', 'plant time at which stepping stops, s; 0 = never', min=0.0),
    ParamSpec('exit_at_stop', 'exit with code 0 when stop_time is reached'),
    ParamSpec('paused', 'hold the plant (no stepping; lockstep publishes nothing) until set to '
              'false; heli_experiment starts the sim paused and unpauses it once the graph is up'),
    ParamSpec('imu.enable', 'publish the body IMU on /heli/imu_raw each sample (sensor_msgs/Imu)',
              read_only=True),
    ParamSpec('imu.gyro_noise', 'gyro white-noise std per sample [x, y, z], rad/s, >= 0',
              read_only=True),
    ParamSpec('imu.accel_noise', 'accelerometer white-noise std per sample [x, y, z], m/s², >= 0',
              read_only=True),
    ParamSpec('imu.gyro_bias', 'gyro constant bias [x, y, z], rad/s', read_only=True),
    ParamSpec('imu.accel_bias', 'accelerometer constant bias [x, y, z], m/s²', read_only=True),
    ParamSpec('imu.lever_arm', 'IMU position from the pivot, body FRD [x, y, z], m', read_only=True),
    ParamSpec('imu.centripetal', 'add the tangential and centripetal terms of the lever arm',
              read_only=True),
    ParamSpec('imu.g', 'gravity the accelerometer reads, m/s²', min=1e-6, read_only=True),
    ParamSpec('imu.seed', 'IMU noise generator seed', min=0, max=2**32 - 1, read_only=True),
    *_MODEL_SPECS,
]

# Depth 100, not 10: catching up missed periods in realtime sends up to 50 samples in one burst,
# and a reliable keep-last writer drops what a slower reader (the recorder) has not acknowledged.
_RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
_LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Cap on periods stepped in one realtime tick (the rest follow on the next ticks).
_MAX_CATCH_UP = 50


def _finite_list(value: Any, n: int) -> bool:
    return (isinstance(value, (list, tuple)) and len(value) == n
            and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value))


#: a lockstep timeout that fires later than this after it was due means the process was stalled
_STALL_S = 0.1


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
        self.plant = Plant(plant_params(v), rate_hz=v['rate_hz'], substeps=v['substeps'],
                           x0=v['initial_state'], counts_per_rev=self._counts(v),
                           end_stops=self._end_stops(v))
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
        self.lockstep_timeouts = 0
        self.dropped_messages = 0
        self._loop_closed = False
        self._stopped = False
        self._paused = bool(v['paused'])

        self._pub_js = self.create_publisher(JointState, '/heli/joint_states', _RELIABLE)
        self._pub_gt = self.create_publisher(JointState, '/heli/ground_truth', _RELIABLE)
        self._imu = ImuModel(ImuParams.from_mapping(v)) if v['imu.enable'] else None
        self._imu_msg: Imu | None = None
        self._imu_ns = -1
        self._pub_imu = (self.create_publisher(Imu, '/heli/imu_raw', _RELIABLE)
                         if self._imu is not None else None)
        self._pub_missed = self.create_publisher(UInt64, '~/missed_periods', _LATCHED)
        self._pub_timeouts = self.create_publisher(UInt64, '~/lockstep_timeouts', _LATCHED)
        self._pub_clock = (self.create_publisher(ClockMsg, '/clock', _RELIABLE)
                           if self._lockstep else None)
        self.create_subscription(MotorVoltages, '/heli/motor_voltages', self._on_voltages, _RELIABLE,
                                 raw=True)
        self.create_subscription(WrenchStamped, '/heli/disturbance', self._on_disturbance, _RELIABLE)
        self._publish_counter(self._pub_missed, 0)
        self._publish_counter(self._pub_timeouts, 0)

        self._wait_timer = None
        if not self._paused:
            self._open_loop()
        if self._lockstep:
            self._armed_at = time.monotonic()   # when the lockstep timeout was last (re)started
            self._timer = self.create_timer(v['lockstep.timeout'], self._on_lockstep_timeout,
                                            clock=self._steady)
        else:
            self._t0_ns: int | None = None  # anchored at the first tick (spinning has begun)
            self._timer = self.create_timer(self.plant.dt, self._on_tick, clock=self._steady)
        self.get_logger().info(
            f'{v["mode"]} at {v["rate_hz"]:g} Hz, {self.plant.substeps} RK4 substeps, '
            f'x0 = {self.plant.x.tolist()}, B = [{v["damping.pitch"]}, {v["damping.yaw"]}], '
            f'stop_time = {v["stop_time"]:g} s')
        self.ready()  # parameter services last: a node that answers is complete

    # -- parameters ---------------------------------------------------------------------------
    @staticmethod
    def _counts(v: dict[str, Any]) -> tuple[int, int]:
        return int(v['encoder.counts_pitch']), int(v['encoder.counts_yaw'])

    @staticmethod
    def _end_stops(v: dict[str, Any]) -> EndStops | None:
        if not v['end_stops.enable']:
            return None
        return EndStops(float(v['end_stops.pitch_min']), float(v['end_stops.pitch_max']))

    def _stop_time_ns(self, v: dict[str, Any]) -> int:
        return int(round(float(v['stop_time']) * 1e9))

    def _check(self, own: dict[str, Any]) -> str | None:
        """Cross-parameter validation of a proposed change; a reason to refuse, or None."""
        cand = {**self._values, **own}
        if not _finite_list(cand['initial_state'], 4):
            return f'initial_state must be 4 finite numbers [θ, ψ, θ̇, ψ̇], got {cand["initial_state"]}'
        if not _finite_list(cand['safe_voltages'], 2):
            return f'safe_voltages must be 2 finite numbers [V_m,p, V_m,y], got {cand["safe_voltages"]}'
        v_lim = (cand['model.v_max_p'], cand['model.v_max_y'])
        if any(abs(v) > lim for v, lim in zip(cand['safe_voltages'], v_lim)):
            return (f'safe_voltages {list(cand["safe_voltages"])} V exceed the limits '
                    f'[{v_lim[0]:g}, {v_lim[1]:g}] V (model.v_max_p, model.v_max_y)')
        # RK4 on the damping mode x' = -(B/J) x is stable for h*B/J < 2.78: keep a margin
        h = 1.0 / (float(cand['rate_hz']) * int(cand['substeps']))
        for axis, j_name in (('pitch', 'model.j_eq_p'), ('yaw', 'model.j_eq_y')):
            stiff = h * float(cand[f'damping.{axis}']) / float(cand[j_name])
            if stiff > 2.5:
                return (f'damping.{axis} = {cand[f"damping.{axis}"]:g} N·m·s/rad with {j_name} = '
                        f'{cand[j_name]:g} kg·m² and an RK4 step of {h:g} s is beyond the '
                        f'integrator\'s stability (h·B/J = {stiff:.3g} > 2.5); raise substeps')
        if cand['end_stops.pitch_min'] >= cand['end_stops.pitch_max']:
            return (f'end_stops.pitch_min = {cand["end_stops.pitch_min"]} must be below '
                    f'end_stops.pitch_max = {cand["end_stops.pitch_max"]}')
        try:
            plant_params(cand)
        except (KeyError, ValueError) as err:
            return f'model parameters refused: {err}'
        try:
            ImuParams.from_mapping(cand)
        except (KeyError, ValueError, TypeError) as err:
            return f'IMU parameters refused: {err}'
        return None

    def _after_set(self, params: list[Parameter]) -> None:
        """Apply accepted parameter changes to the running plant (from the next step on)."""
        own = {p.name: p.value for p in params if p.name in self._values}
        if not own:
            return
        self._values.update(own)
        v = self._values
        self.plant.set_params(plant_params(v))
        self.plant.set_substeps(v['substeps'])
        self.plant.set_counts(self._counts(v))
        self.plant.end_stops = self._end_stops(v)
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
        self.get_logger().info('parameters set: ' + ', '.join(f'{k} = {val}' for k, val in own.items()))

    # -- inputs -------------------------------------------------------------------------------
    def _on_voltages(self, data: bytes) -> None:
        # a raw subscription (heli_common.cdr): no rosidl message built per control step
        try:
            msg = decode_motor_voltages(data)
        except MalformedMessage as err:
            self.dropped_messages += 1
            self.get_logger().warning(f'dropped malformed motor voltages: {err}',
                                      throttle_duration_sec=1.0)
            return
        u = np.array([msg.pitch, msg.yaw], dtype=float)
        if not np.all(np.isfinite(u)):
            self.dropped_messages += 1
            self.get_logger().warning(f'dropped non-finite motor voltages {u.tolist()}; '
                                      'keeping the last valid command', throttle_duration_sec=1.0)
            return
        if self._stopped:
            return
        if self._lockstep:
            if self._paused:
                return
            stamp = msg.stamp_ns
            if stamp != self.plant.time_ns:
                self.get_logger().debug(f'ignored motor voltages stamped {stamp} ns, waiting for '
                                        f'{self.plant.time_ns} ns')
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
        self._cmd = u
        self._have_cmd = True
        self._last_cmd_wall = time.monotonic()
        if self._safe_active:
            self._safe_active = False
            self.get_logger().info(f'commands are back, applying them ({u.tolist()} V)')

    def _on_disturbance(self, msg: WrenchStamped) -> None:
        w = np.array([msg.wrench.torque.y, msg.wrench.torque.z], dtype=float)
        if not np.all(np.isfinite(w)):
            self.dropped_messages += 1
            self.get_logger().warning(f'dropped non-finite disturbance torque {w.tolist()}; '
                                      'keeping the last valid one', throttle_duration_sec=1.0)
            return
        w_max = float(self._values['disturbance.max_torque'])
        if w_max > 0.0 and np.any(np.abs(w) > w_max):
            self.dropped_messages += 1
            self.get_logger().warning(f'dropped disturbance torque {w.tolist()} N·m beyond '
                                      f'disturbance.max_torque = {w_max:g} N·m; keeping the last '
                                      'valid one', throttle_duration_sec=1.0)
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
        self.get_logger().warning(f'no command for {no_command_s:.3g} s (command_timeout '
                                  f'{timeout:g} s): applying safe voltages {self._cmd.tolist()} V')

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

    def _on_tick(self) -> None:
        """Realtime: step as many periods as the wall clock says, count the extra ones."""
        if self._stopped or self._paused:
            return
        now = time.monotonic_ns()
        if self._t0_ns is None:
            # half a period of slack: a tick slightly later than the first one would otherwise
            # step twice and the next one not at all (a missed period that was not;
            # benchmarks/results.md section 2)
            self._t0_ns = now - self.plant.period_ns - self.plant.period_ns // 2
            self._last_cmd_wall = time.monotonic()
        due = (now - self._t0_ns) // self.plant.period_ns
        n = min(due - self.plant.k, _MAX_CATCH_UP)
        if n <= 0:
            return
        self._safe_check(time.monotonic() - self._last_cmd_wall)
        if n > 1:
            self.missed_periods += n - 1
            self._publish_counter(self._pub_missed, self.missed_periods)
            self.get_logger().warning(f'late by {n - 1} period(s), stepping them now '
                                      f'({self.missed_periods} missed so far)',
                                      throttle_duration_sec=1.0)
        for _ in range(n):
            self._step_once()
            if self._stopped:
                break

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
            self.get_logger().info(f'lockstep: timeout fired {elapsed - timeout:.2f} s late '
                                   '(process stalled); waiting another period',
                                   throttle_duration_sec=5.0)
            return
        self._armed_at = now
        if not self._loop_closed:
            if self._wait_timer is not None:
                return  # still waiting for subscribers
            self._publish_sample()  # discovery may have lost sample 0: send it again
            self.get_logger().info('lockstep: waiting for the first command, re-published sample 0',
                                   throttle_duration_sec=5.0)
            return
        self.lockstep_timeouts += 1
        self._consecutive_timeouts += 1
        self._publish_counter(self._pub_timeouts, self.lockstep_timeouts)
        self.get_logger().warning(
            f'lockstep: no command stamped t = {self.plant.time:.3f} s within '
            f'{self._values["lockstep.timeout"]:g} s; stepping with the held command '
            f'({self.lockstep_timeouts} timeouts)', throttle_duration_sec=1.0)
        self._safe_check(self._consecutive_timeouts * float(self._values['lockstep.timeout']))
        self._step_once()

    def _open_loop(self) -> None:
        """Publish the current sample; lockstep waits for ``lockstep.min_subscribers`` first."""
        need = int(self._values['lockstep.min_subscribers']) if self._lockstep else 0
        if min(self._pub_js.get_subscription_count(), self._pub_gt.get_subscription_count()) >= need:
            if self._wait_timer is not None:
                self.destroy_timer(self._wait_timer)
                self._wait_timer = None
            self._publish_sample()
        elif self._wait_timer is None:
            self._wait_timer = self.create_timer(0.01, self._open_loop, clock=self._steady)

    def _stop(self) -> None:
        self._stopped = True
        self._timer.cancel()
        self.get_logger().info(f'stop time reached (t = {self.plant.time:.3f} s, '
                               f'{self.plant.k} steps)')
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
        if self._imu is not None:  # before the encoders: a consumer pairing by stamp has it first
            if self._imu_msg is None or self._imu_ns != t_ns:  # a re-published sample: same draw
                x = self.plant.x
                acc = (dynamics(self.plant.params, x, self.plant.applied)[2:]
                       if self._imu.needs_acceleration else None)
                self._imu_msg, self._imu_ns = sample_to_message(self._imu, t_ns, x, acc), t_ns
            self._pub_imu.publish(self._imu_msg)
        # serialized directly (heli_common.cdr): the loop's hot path builds no rosidl messages
        reading = self.plant.reading()
        self._pub_js.publish(encode_joint_state(t_ns, JOINT_NAMES,
                                                (float(reading[0]), float(reading[1]))))
        x, u = self.plant.x, self.plant.applied
        self._pub_gt.publish(encode_joint_state(t_ns, JOINT_NAMES, (float(x[0]), float(x[1])),
                                                (float(x[2]), float(x[3])),
                                                (float(u[0]), float(u[1]))))

    @staticmethod
    def _publish_counter(pub, value: int) -> None:
        pub.publish(UInt64(data=int(value)))

    def close(self) -> None:
        """Called by run_node at shutdown: the counters, once."""
        line = (f'heli_sim_node: shutdown at t = {self.plant.time:.3f} s after {self.plant.k} steps; '
                f'missed periods: {self.missed_periods}; lockstep timeouts: '
                f'{self.lockstep_timeouts}; dropped messages: {self.dropped_messages}')
        print(line, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Console script ``heli_sim_node``."""
    return run_node(SimNode, argv, description='Simulated 2-DOF helicopter plant (paper eqs 7-15): '
                    'publishes /heli/joint_states and /heli/ground_truth, applies '
                    '/heli/motor_voltages and /heli/disturbance.', specs=SPECS,
                    epilog='modes: realtime (default) or lockstep; see heli_sim_node/README.md')


if __name__ == '__main__':
    sys.exit(main())
