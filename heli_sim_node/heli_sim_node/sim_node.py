"""ROS 2 node ``heli_sim_node``: the simulated 2-DOF helicopter (the paper's eqs 7-15).

An adapter: it decodes what arrives, reads the clocks, calls the pure stepping policy
:class:`.loop.SimLoop` (realtime tick and lockstep handshake, safe voltages, disturbances, stop
time) and publishes what it returns, serialized by :class:`.outputs.SampleEncoder`; the plant is
:class:`heli_model.plant.Plant`, its parameters :mod:`.params`. The realtime tick thread, the
timers and the lock are the node's own.

Publishes ``/heli/joint_states``, ``/heli/ground_truth`` and (``imu.enable``) ``/heli/imu_raw``
once per sample, stamped with plant time ``t_k = k · T_s``; in lockstep ``/clock`` first.
Applies ``/heli/motor_voltages`` (zero-order hold) and ``/heli/disturbance``. Modes, counters
(``~/missed_periods``, ``~/late_answers``, ``~/tick_gap``, ``~/time_reference``,
``~/lockstep_timeouts``) and parameters: heli_sim_node/README.md; the graph: SPEC §2.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, Callable

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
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
from heli_common.wire.cdr import decode_motor_voltages
from heli_common.wire.conversions import ns_to_stamp, stamp_to_ns
from heli_interfaces.msg import MotorVoltages
from heli_model.imu import ImuModel, ImuParams
from heli_sim_node import loop
from heli_sim_node.outputs import SampleEncoder
from heli_sim_node.params import MODEL_SPECS, SIM_SPECS, build_plant, check, configure_plant

__all__ = ['SimNode', 'SPECS', 'main']

NODE_NAME = graph.SIM_NODE

#: Every parameter of the node (defaults in config/sim.yaml).
SPECS = [*SIM_SPECS, REALTIME_PRIORITY, REALTIME_HOUSEKEEPING_NICE, *MODEL_SPECS]

#: realtime: the GIL switch interval, s (Python's 5 ms default would let a callback of the
#: executor thread hold the tick thread back by a whole period)
_SWITCH_S = 0.0005


class SimNode(HeliNode):
    """The plant node; see the module docstring and heli_sim_node/README.md."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        #: called once stop_time is reached with exit_at_stop (default :meth:`_exit`: ends the
        #: process); a process hosting several nodes replaces it (heli_stack)
        self.on_exit: Callable[[], None] = self._exit
        defaults = package_defaults('heli_sim_node', 'sim.yaml', NODE_NAME)
        self._values = declare_described(self, SPECS, defaults, self._check)
        reason = self._check({})
        if reason:
            raise ValueError(reason)
        self.add_post_set_parameters_callback(self._after_set)
        v = self._values
        self._lockstep = v['mode'] == 'lockstep'
        self.plant = build_plant(v)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        #: the stepping policy (counters: missed_periods, late_answers, lockstep_timeouts, ...)
        self.loop = loop.SimLoop(
            self.plant,
            loop.LoopConfig.from_values(v),
            lockstep=self._lockstep,
            paused=bool(v['paused']),
            now_ns=time.monotonic_ns(),
        )
        self._lock = threading.Lock()  # the loop and its plant: executor vs realtime tick

        # deep writers: a catch-up sends up to 50 samples in one burst, and a reliable keep-last
        # writer drops what a slower reader (the recorder) has not acknowledged yet
        self._pub_js = self.create_publisher(JointState, graph.JOINT_STATES.name, DATA)
        self._pub_gt = self.create_publisher(JointState, graph.GROUND_TRUTH.name, DATA)
        self._imu = ImuModel(ImuParams.from_mapping(v)) if v['imu.enable'] else None
        self._encoder = SampleEncoder(self._imu, clock=self._lockstep)
        self._pub_imu = (
            self.create_publisher(Imu, graph.IMU_RAW.name, DATA) if self._imu is not None else None
        )
        # realtime: the IMU only while someone reads it (looked at twice a second); lockstep
        # always, or the noise draws would depend on when discovery matched a reader
        self._imu_wanted = self._imu is not None
        if self._imu is not None and not self._lockstep:
            self._imu_wanted = False
            self.create_timer(0.5, self._watch_imu_readers, clock=self._steady)
        self._pub_counter = {
            'missed_periods': self.create_publisher(
                UInt64, graph.SIM_MISSED_PERIODS.name, LATCHED
            ),
            'late_answers': self.create_publisher(UInt64, graph.SIM_LATE_ANSWERS.name, LATCHED),
            'lockstep_timeouts': self.create_publisher(
                UInt64, graph.SIM_LOCKSTEP_TIMEOUTS.name, LATCHED
            ),
        }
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
        for name in self._pub_counter:
            self._publish_counter(loop.Counter(name, 0))
        self._do = {
            loop.Sample: self._publish_sample,
            loop.Log: lambda e: self.log_at(e.level, e.text),
            loop.Counter: self._publish_counter,
            loop.TickGap: lambda e: self._pub_gap.publish(Float64(data=e.seconds)),
            loop.TimeReference: self._publish_time_reference,
            loop.Rearm: lambda _e: self._reset_lockstep_timer(),
            loop.OpenLoop: lambda _e: self._open_loop(),
            loop.Stop: self._stop,
        }

        self._wait_timer = None
        if not v['paused']:
            self._open_loop()
        if self._lockstep:
            self._timer = self.create_timer(
                v['lockstep.timeout'], self._on_lockstep_timeout, clock=self._steady
            )
            self.loop.armed(time.monotonic_ns())
        else:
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

    # counters a test or a runner can read without parameters
    missed_periods = property(lambda self: self.loop.missed_periods)
    late_answers = property(lambda self: self.loop.late_answers)
    longest_tick_gap_ns = property(lambda self: self.loop.longest_tick_gap_ns)
    lockstep_timeouts = property(lambda self: self.loop.lockstep_timeouts)
    dropped_messages = property(lambda self: self.loop.dropped_messages)

    # -- parameters ---------------------------------------------------------------------------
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
            configure_plant(self.plant, self._values)
            self.loop.configure(loop.LoopConfig.from_values(self._values))
            effects = (
                self.loop.set_paused(bool(own['paused']), time.monotonic_ns())
                if 'paused' in own
                else []
            )
        self._apply(effects)
        self.get_logger().info(
            'parameters set: ' + ', '.join(f'{k} = {val}' for k, val in own.items())
        )

    # -- inputs: decode, call the loop under the lock, carry out what it returns -----------------
    def _apply(self, effects: list) -> None:
        for effect in effects:
            self._do[type(effect)](effect)

    def _on_voltages(self, data: bytes) -> None:
        # a raw subscription (heli_common.wire.cdr): no rosidl message built per control step
        now = time.monotonic_ns()
        try:
            msg = decode_motor_voltages(data)
        except MalformedMessage as err:
            with self._lock:
                effects = self.loop.malformed(str(err), now)
        else:
            with self._lock:
                effects = self.loop.command(msg.stamp_ns, msg.pitch, msg.yaw, now)
        self._apply(effects)

    def _on_disturbance(self, msg: WrenchStamped) -> None:
        torque, stamp = msg.wrench.torque, stamp_to_ns(msg.header.stamp)
        with self._lock:
            effects = self.loop.disturbance(stamp, torque.y, torque.z, time.monotonic_ns())
        self._apply(effects)

    def _tick_in_thread(self) -> None:
        with self._lock:  # held while the samples go out, as the executor's callbacks wait
            try:
                self._apply(self.loop.tick(time.monotonic_ns(), self._timer.deadline_ns))
            except Exception as err:  # noqa: BLE001 - a thread's exception would end the sim
                if not self.context.ok():
                    self._timer.cancel()
                    return
                self.get_logger().error(
                    f'realtime tick failed: {err!r}', throttle_duration_sec=1.0
                )

    def _each_second(self) -> None:
        with self._lock:
            effects = self.loop.second()
        self._apply(effects)

    def _on_lockstep_timeout(self) -> None:
        with self._lock:
            effects = self.loop.timeout(time.monotonic_ns())
        self._apply(effects)

    def _reset_lockstep_timer(self) -> None:
        self._timer.reset()
        self.loop.armed(time.monotonic_ns())

    def _open_loop(self) -> None:
        """Publish the current sample; lockstep waits for ``lockstep.min_subscribers`` first."""
        readers = min(self._pub_js.get_subscription_count(), self._pub_gt.get_subscription_count())
        with self._lock:
            effects = self.loop.open_loop(readers)
        if not self.loop.waiting_for_readers:
            if self._wait_timer is not None:
                self.destroy_timer(self._wait_timer)
                self._wait_timer = None
        elif self._wait_timer is None:
            self._wait_timer = self.create_timer(0.01, self._open_loop, clock=self._steady)
        self._apply(effects)

    def _stop(self, _effect: loop.Stop) -> None:
        self._timer.cancel()
        if self._values['exit_at_stop']:
            self.on_exit()

    def _exit(self) -> None:
        """Let the readers in other processes acknowledge the last sample, then shut down."""
        for pub in (self._pub_js, self._pub_gt):
            pub.wait_for_all_acked(Duration(seconds=2.0))
        rclpy.try_shutdown(context=self.context)

    # -- outputs ------------------------------------------------------------------------------
    def _publish_sample(self, s: loop.Sample) -> None:
        out = self._encoder.encode(s, self._imu_wanted)
        if out.clock is not None:
            self._pub_clock.publish(out.clock)
        if out.imu is not None:
            self._pub_imu.publish(out.imu)
        self._pub_js.publish(out.joint_states)
        self._pub_gt.publish(out.ground_truth)

    def _publish_counter(self, e: loop.Counter) -> None:
        self._pub_counter[e.name].publish(UInt64(data=int(e.value)))

    def _publish_time_reference(self, e: loop.TimeReference) -> None:
        """Plant time <-> wall time on the system clock: the wall time at which the sample of
        plant time ``time_ref`` was due."""
        msg = TimeReference(
            source='heli_sim_node realtime: wall time at which the sample of '
            'plant time time_ref was due'
        )
        ns_to_stamp(time.time_ns() - (time.monotonic_ns() - e.due_ns), msg.header.stamp)
        ns_to_stamp(e.t_ns, msg.time_ref)
        self._pub_time_ref.publish(msg)

    def _watch_imu_readers(self) -> None:
        self._imu_wanted = self._pub_imu.get_subscription_count() > 0

    def close(self) -> None:
        """Called by run_node at shutdown: stop the realtime tick, then the counters, once."""
        if not self._lockstep:
            self._timer.cancel()
        print(self.loop.summary(), file=sys.stderr, flush=True)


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
