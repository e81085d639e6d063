"""heli_smc_controller: the sliding-mode controller node (thin rclpy adapter of :mod:`.core`).

Subscribes ``/heli/measured_joint_states`` (sensor_msgs/JointState [pitch, yaw]) and, with
``reference.profile: topic``, ``/heli/reference`` (JointState: position/velocity/effort = r, ṙ,
r̈). For every valid measurement it publishes, stamped with the measurement's own stamp (lockstep
relies on it), ``/heli/voltage_cmd`` (heli_interfaces/MotorVoltages, saturated to ±v_max) and
``/heli/controller_state`` (heli_interfaces/ControllerState). Reference, differentiator dt and
integrators use measurement stamps only, so lockstep runs are deterministic.

Bad input (wrong names, short arrays, NaN/inf) is logged (throttled) and dropped: nothing is
published for it and the controller state is untouched. A finite but absurd measurement whose
command overflows (non-finite rate estimate, sliding variable or raw command) is dropped too, and
the controller re-initialises at the next measurement.

Freshest sample wins (SPEC 2): the measurement reader keeps the newest sample only, so a
measurement that a newer one overtook is never answered late; the stamps never answered are
counted (``~/skipped_measurements``, std_msgs/UInt64, transient-local). ``ControllerState``
carries ``measurement_age``: in realtime the seconds from when the sample was due at the sim
(``/heli_sim_node/time_reference``, sensor_msgs/TimeReference: the wall time at which the
sample of plant time ``time_ref`` was due) to the answer; 0 in lockstep.

Safe action: a timer on the node's clock (sim time under ``use_sim_time``) checks ten times per
``stale.periods`` × ``control.period`` (0.5 s by default, the sim's own command timeout); when
no valid measurement arrived for that long the node publishes 0 V on both motors ("motors off")
at every check, stamped on the sim's time base (the last measurement's stamp plus the silence
since, by the node's clock), resets differentiator and law states, and warns (throttled). The
next valid measurement re-initialises the differentiator (no difference across the gap) and
control resumes. Shorter gaps (a busy machine) change nothing: the sim holds the last command.

Fault-tolerant mode (``fdi.mode``, :mod:`.fdi_mode`; default ``disabled``, then none of this runs):
``monitor`` or ``active`` also subscribe ``/heli/imu`` (sensor_msgs/Imu), pair each measurement
with the IMU sample of the same stamp (waiting for it, at most ``fdi.imu_wait`` wall seconds),
run heli_fdi's detector on it and publish ``/heli/fdi_state`` (heli_interfaces/FdiState, stamped
with the measurement's stamp); ``active`` also applies the compensation of the isolated fault.

Live parameter changes: gains, model, reference and differentiator settings apply at once;
changing ``law`` resets the law's states; a gain change of the running law keeps its integral
state; a differentiator change re-initialises at the next measurement.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState, TimeReference
from std_msgs.msg import UInt64

from heli_common.contract import graph
from heli_common.contract.errors import MalformedMessage
from heli_common.contract.params import ParamSpec
from heli_common.runtime.node_main import (
    REALTIME_HOUSEKEEPING_NICE,
    REALTIME_PRIORITY,
    HeliNode,
    declare_described,
    realtime_scheduling,
    run_node,
)
from heli_common.runtime.qos import DATA, EVENTS, FRESHEST, LATCHED
from heli_common.wire.cdr import (
    JointStateData,
    decode_joint_state,
    encode_controller_state,
    encode_motor_voltages,
)
from heli_common.wire.conversions import joint_state_arrays, ns_to_stamp, stamp_to_ns
from heli_common.wire.imu_msg import imu_arrays
from heli_fdi.fdi_msg import fdi_state_message
from heli_fdi.pairing import StampPairer
from heli_interfaces.msg import ControllerState, FdiState, MotorVoltages
from heli_model.model import PARAM_DOC
from heli_smc_controller.core import (
    NODE_NAME,
    BadMeasurement,
    ControllerCore,
    build_differentiator,
    build_law,
    build_nominal,
    build_reference,
    controller_defaults,
)
from heli_smc_controller.differentiator import DIFFERENTIATORS
from heli_smc_controller.fdi_mode import FDI_MODES, FdiMode
from heli_smc_controller.laws import LAWS
from heli_smc_controller.reference import PROFILES, ExternalReference
from heli_smc_controller.watch import MeasurementWatch

__all__ = ['ControllerNode', 'SPECS', 'main']

_PAIR = ' [pitch, yaw]'

SPECS: list[ParamSpec] = [
    ParamSpec('law', 'control law', choices=LAWS),
    ParamSpec('control.period', 'nominal measurement period, s', min=1e-4, max=1.0),
    ParamSpec(
        'stale.periods',
        'periods without a valid measurement before motors off and a '
        'controller reset (checked ten times per stale interval)',
        min=1,
        max=100000,
    ),
    ParamSpec('surface.c', 'sliding-surface slope c of s = c e + de/dt (eq 21), 1/s, > 0' + _PAIR),
    ParamSpec('reaching_law.xi', 'reaching-law gain xi (eq 26), rad/s^2, >= 0' + _PAIR),
    ParamSpec('paper_super_twisting.xi', "paper's super-twisting gain xi (eq 30), >= 0" + _PAIR),
    ParamSpec('super_twisting.k1', 'super-twisting k1 (sqrt|s| gain), >= 0' + _PAIR),
    ParamSpec('super_twisting.k2', 'super-twisting k2 (integral gain), rad/s^3, >= 0' + _PAIR),
    ParamSpec('super_twisting.z_max', 'super-twisting anti-windup bound of |z|, rad/s^2' + _PAIR),
    ParamSpec('boundary_layer.xi', 'boundary-layer SMC gain xi, rad/s^2, >= 0' + _PAIR),
    ParamSpec('boundary_layer.phi', 'boundary-layer width phi, rad/s, > 0' + _PAIR),
    ParamSpec('pid.kp', 'PID proportional gain, V/rad' + _PAIR),
    ParamSpec('pid.ki', 'PID integral gain, V/(rad s)' + _PAIR),
    ParamSpec('pid.kd', 'PID derivative gain, V s/rad' + _PAIR),
    ParamSpec('pid.i_max', 'PID bound of the integral term, V' + _PAIR),
    ParamSpec('pid.gravity_ff', 'PID: add the voltages holding the measured pitch at rest'),
    ParamSpec('differentiator.type', 'rate estimator', choices=DIFFERENTIATORS),
    ParamSpec('differentiator.order', 'Levant differentiator order (1 or 2)', min=1, max=2),
    ParamSpec(
        'differentiator.lipschitz',
        'Levant differentiator L (bound of the highest derivative), > 0' + _PAIR,
    ),
    ParamSpec(
        'differentiator.substeps', 'Levant differentiator Euler steps per sample', min=1, max=100
    ),
    ParamSpec('differentiator.cutoff', 'filtered_difference low-pass cut-off, rad/s, > 0' + _PAIR),
    ParamSpec('reference.profile', 'reference profile (topic: /heli/reference)', choices=PROFILES),
    ParamSpec('reference.initial', 'reference before start_time, rad' + _PAIR),
    ParamSpec('reference.offset', 'reference base value, rad' + _PAIR),
    ParamSpec('reference.amplitude', 'step height / square or sine amplitude, rad' + _PAIR),
    ParamSpec('reference.start_time', 'profile start, s (measurement stamp time)'),
    ParamSpec('reference.period', 'square and sine period, s', min=1e-3),
    ParamSpec('reference.slope', 'ramp rate, rad/s' + _PAIR),
    ParamSpec(
        'reference.prefilter_omega',
        'prefilter omega^2/(s+omega)^2 on jumps, rad/s (0 = plain step)' + _PAIR,
    ),
    ParamSpec(
        'fdi.mode',
        'fault-tolerant mode: disabled (passive laws only), monitor (heli_fdi detection '
        'published on /heli/fdi_state), active (monitor + compensation of the isolated fault)',
        choices=FDI_MODES,
        read_only=True,
    ),
    ParamSpec(
        'fdi.imu_wait',
        'monitor/active: longest wall time a measurement waits for the IMU '
        'sample of its stamp before it is controlled without an FDI update (no wait before '
        'the first IMU message; a later IMU or measurement ends the wait at once), s',
        min=0.0,
        max=10.0,
        read_only=True,
    ),
    REALTIME_PRIORITY,
    REALTIME_HOUSEKEEPING_NICE,
] + [ParamSpec('model.' + name, 'nominal ' + doc) for name, doc in PARAM_DOC.items()]

_LAW_PREFIXES = (
    'surface.',
    'reaching_law.',
    'paper_super_twisting.',
    'super_twisting.',
    'boundary_layer.',
    'pid.',
)


class ControllerNode(HeliNode):
    """The controller node; see the module docstring for topics and behaviour."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.values: dict[str, Any] = declare_described(
            self, SPECS, controller_defaults(), extra_check=self._check
        )
        try:
            nominal = build_nominal(self.values)
            self.core = ControllerCore(
                nominal,
                build_law(self.values['law'], self.values, nominal),
                build_differentiator(self.values),
                build_reference(self.values),
                self._gap(),
            )
        except (KeyError, ValueError) as err:
            msg = f'invalid parameters: {err}'
            raise ValueError(msg) from err
        self.fdi: FdiMode | None = None
        if self.values['fdi.mode'] != 'disabled':
            self.fdi = FdiMode(str(self.values['fdi.mode']), self.core.nominal)
        self.cmd_pub = self.create_publisher(MotorVoltages, graph.VOLTAGE_CMD.name, DATA)
        self.state_pub = self.create_publisher(
            ControllerState, graph.CONTROLLER_STATE_TOPIC.name, DATA
        )
        # the loop's topics go serialized (heli_common.wire.cdr): no rosidl message per control
        # step; keep-last 1: only the newest measurement is answered (SPEC 2, freshest sample wins)
        self.create_subscription(
            JointState, graph.MEASURED_JOINT_STATES.name, self._on_measurement, FRESHEST, raw=True
        )
        self.create_subscription(JointState, graph.REFERENCE.name, self._on_reference, EVENTS)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._time_ref: tuple[int, int] | None = None  # (wall ns, plant ns) of one due sample
        self.create_subscription(
            TimeReference,
            graph.private_name(graph.SIM_NODE, graph.SIM_TIME_REFERENCE),
            self._on_time_reference,
            LATCHED,
        )
        self.watch = MeasurementWatch(float(self.values['control.period']), self._gap())
        self._skipped_pub = self.create_publisher(UInt64, graph.CONTROLLER_SKIPPED.name, LATCHED)
        self._skipped_published = -1
        self.watchdog = self.create_timer(self._watchdog_period(), self._on_watchdog)
        if self.fdi is not None:
            self._pairs = StampPairer(wait_s=float(self.values['fdi.imu_wait']))
            self.fdi_pub = self.create_publisher(FdiState, graph.FDI_STATE_TOPIC.name, EVENTS)
            self.create_subscription(Imu, graph.IMU_TOPIC.name, self._on_imu, EVENTS)
            self.create_timer(
                0.005, self._on_imu_wait, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        self.add_post_set_parameters_callback(self._apply)
        self.get_logger().info(
            f'law {self.core.law_name}, reference {self.values["reference.profile"]}, '
            f'differentiator {self.values["differentiator.type"]}, '
            f'fdi.mode {self.values["fdi.mode"]}'
        )
        if not self._sim_time:
            realtime_scheduling(
                self,
                int(self.values['realtime.priority']),
                int(self.values['realtime.housekeeping_nice']),
            )
        self.ready()  # parameter services last: a node that answers is complete

    # -- parameters --------------------------------------------------------------------------
    def _gap(self, values: dict[str, Any] | None = None) -> float:
        v = self.values if values is None else values
        return float(v['control.period']) * float(v['stale.periods'])

    def _watchdog_period(self) -> float:
        """Ten checks per stale interval (not one per period: 200 callbacks/s for nothing)."""
        return max(float(self.values['control.period']), self._gap() / 10.0)

    def _check(self, proposed: dict[str, Any]) -> str | None:
        """Refuse a change that would not build (cross-parameter and array checks)."""
        merged = dict(self.values)
        merged.update(proposed)
        try:
            nominal = build_nominal(merged)
            for law in LAWS:  # every law's gains must stay valid, so switching law never fails
                build_law(law, merged, nominal)
            build_differentiator(merged)
            build_reference(merged)
        except (KeyError, ValueError, TypeError) as err:
            return str(err)
        return None

    def _apply(self, params: list[Parameter]) -> None:
        changed = {p.name: p.value for p in params if p.name in self.values}
        if not changed:
            return
        self.values.update(changed)
        names = set(changed)
        core = self.core
        if any(n.startswith('model.') for n in names):
            core.nominal = build_nominal(self.values)
            if self.fdi is not None:
                self.fdi.set_nominal(core.nominal)
        if 'law' in names:
            core.replace_law(
                build_law(self.values['law'], self.values, core.nominal), keep_state=False
            )
            self.get_logger().info(f'law -> {core.law_name} (law states reset)')
        elif any(n.startswith(_LAW_PREFIXES) or n.startswith('model.') for n in names):
            core.replace_law(
                build_law(self.values['law'], self.values, core.nominal), keep_state=True
            )
        if any(n.startswith('differentiator.') for n in names):
            core.replace_differentiator(build_differentiator(self.values))
        if any(n.startswith('reference.') for n in names):
            core.reference = build_reference(self.values)
        if names & {'control.period', 'stale.periods'}:
            core.gap = self._gap()
            self.watch.period_s, self.watch.gap_s = float(self.values['control.period']), core.gap
            self.destroy_timer(self.watchdog)
            self.watchdog = self.create_timer(self._watchdog_period(), self._on_watchdog)

    # -- input --------------------------------------------------------------------------------
    def _on_measurement(self, data: bytes) -> None:
        try:
            msg = decode_joint_state(data)
        except MalformedMessage as err:
            self.get_logger().warning(f'measurement dropped: {err}', throttle_duration_sec=1.0)
            return
        if self.fdi is not None:
            self._fdi_measurement(msg)
            return
        try:
            y, _ = joint_state_arrays(msg)
            out = self.core.update(msg.stamp_ns * 1e-9, y)
        except (MalformedMessage, BadMeasurement) as err:
            self.get_logger().warning(f'measurement dropped: {err}', throttle_duration_sec=1.0)
            return
        self._publish(msg, out, out.u_raw, out.u)

    def _publish(self, msg: JointStateData, out, u_raw, u) -> None:
        """Publish the command ``u`` answering ``msg`` and the controller state."""
        if not all(math.isfinite(float(v)) for a in (out.u_raw, out.y_dot, out.s) for v in a):
            # finite but absurd input (e.g. 1e300 rad) overflowed: forget it, or the
            # differentiator and the law would carry NaN into every later command
            self.core.reset()
            self.get_logger().warning(
                f'measurement dropped: {out.y.tolist()} rad gives a non-finite command; '
                'controller re-initialised',
                throttle_duration_sec=1.0,
            )
            return
        if self.watch.answered(msg.stamp_ns, self.get_clock().now().nanoseconds):
            self.get_logger().info('measurements resumed; differentiator re-initialised')
        if out.reinitialised:
            self.get_logger().debug(f'controller (re)initialised at t = {out.t:.3f} s')
        u0, u1 = float(u[0]), float(u[1])
        self.cmd_pub.publish(encode_motor_voltages(msg.stamp_ns, u0, u1, msg.frame_id))
        pairs = (
            out.r,
            out.r_dot,
            out.r_ddot,
            out.y,
            out.y_dot,
            out.e,
            out.e_dot,
            out.s,
            u_raw,
            (u0, u1),
            out.r_set,
        )  # heli_common.contract.graph.CONTROLLER_STATE_PAIRS order
        saturated = u0 != float(u_raw[0]) or u1 != float(u_raw[1])
        self.state_pub.publish(
            encode_controller_state(
                msg.stamp_ns,
                msg.frame_id,
                self.core.law_name,
                pairs,
                saturated,
                self._age(msg.stamp_ns),
            )
        )

    def _on_time_reference(self, msg: TimeReference) -> None:
        self._time_ref = (stamp_to_ns(msg.header.stamp), stamp_to_ns(msg.time_ref))

    def _age(self, stamp_ns: int) -> float:
        """Seconds since the sample stamped ``stamp_ns`` was due at the sim (realtime)."""
        if self._sim_time:
            return 0.0
        if self._time_ref is None:
            return math.nan
        wall, plant = self._time_ref
        return (time.time_ns() - wall - (stamp_ns - plant)) * 1e-9

    # -- fault-tolerant mode (fdi.mode monitor | active) ---------------------------------------
    def _fdi_measurement(self, msg: JointStateData) -> None:
        try:
            y, _ = joint_state_arrays(msg)
        except MalformedMessage as err:
            self.get_logger().warning(f'measurement dropped: {err}', throttle_duration_sec=1.0)
            return
        self._pairs.add_key(msg.stamp_ns, (msg, y), time.monotonic())
        self._fdi_process()

    def _on_imu(self, msg: Imu) -> None:
        try:
            sample = imu_arrays(msg)
        except MalformedMessage as err:
            self.get_logger().warning(f'IMU sample dropped: {err}', throttle_duration_sec=1.0)
            return
        self._pairs.add_partner(stamp_to_ns(msg.header.stamp), sample)
        self._fdi_process()

    def _on_imu_wait(self) -> None:
        if self._pairs.pending:
            self._fdi_process()

    def _fdi_process(self) -> None:
        """Control the measurements in stamp order, each with its IMU sample when it came
        (:class:`heli_fdi.pairing.StampPairer`: waiting at most ``fdi.imu_wait``)."""
        for pair in self._pairs.pop(time.monotonic()):
            msg, y = pair.key
            if pair.partner is None:
                self.get_logger().warning(
                    f'no IMU sample stamped {pair.stamp} ns: controlled without an FDI update'
                    + ('' if self._pairs.partner_seen else ' (nothing on /heli/imu yet)'),
                    throttle_duration_sec=1.0,
                )
            if pair.reset:
                self.get_logger().warning('stamps jumped back; FDI reset')
                self.fdi.reset()
            self._fdi_control(pair.stamp, msg, y, pair.partner)

    def _fdi_control(self, stamp: int, msg: JointState, y, imu) -> None:
        fdi = self.fdi
        t = stamp * 1e-9
        try:
            fdi.observe(t, y, imu)
        except ValueError as err:
            self.get_logger().warning(f'FDI sample dropped: {err}', throttle_duration_sec=1.0)
        b = fdi.damping_update()
        if b is not None:
            self.core.law.nominal = self.core.nominal.replace(b_p=float(b[0]), b_y=float(b[1]))
            self.get_logger().info(f'active FTC: nominal damping B = {b.tolist()} N*m*s/rad')
        try:
            out = self.core.update(t, fdi.measurement(y))
        except BadMeasurement as err:
            self.get_logger().warning(f'measurement dropped: {err}', throttle_duration_sec=1.0)
            return
        u_raw, u = fdi.command(out.u_raw, out.u)
        fdi.sent(u)
        self._publish(msg, out, u_raw, u)
        if fdi.out is not None:
            self.fdi_pub.publish(
                fdi_state_message(fdi.out, stamp, mode=fdi.mode, compensating=fdi.compensating)
            )

    def _on_reference(self, msg: JointState) -> None:
        ref = self.core.reference
        if not isinstance(ref, ExternalReference):
            return
        try:
            r, _ = joint_state_arrays(msg)
            names = list(msg.name)
            order = [names.index(j) for j in graph.JOINT_NAMES]
            rd = [msg.velocity[i] for i in order] if len(msg.velocity) == len(names) else None
            rdd = [msg.effort[i] for i in order] if len(msg.effort) == len(names) else None
            if (msg.velocity and rd is None) or (msg.effort and rdd is None):
                raise MalformedMessage('velocity/effort must be empty or have one value per joint')
            ref.set(r, rd, rdd)
        except (MalformedMessage, ValueError) as err:
            self.get_logger().warning(f'reference dropped: {err}', throttle_duration_sec=1.0)

    def close(self) -> None:
        """Called by run_node at shutdown: the counter, once."""
        print(
            f'heli_smc_controller: shutdown; measurements never answered (overtaken or lost): '
            f'{self.watch.skipped}',
            file=sys.stderr,
            flush=True,
        )

    # -- watchdog -----------------------------------------------------------------------------
    def _on_watchdog(self) -> None:
        skipped = self.watch.skipped
        if skipped != self._skipped_published:
            self._skipped_published = skipped
            self._skipped_pub.publish(UInt64(data=skipped))
        off = self.watch.check(self.get_clock().now().nanoseconds)
        if off is None:
            return
        if off.first:
            self.core.reset()
        self.get_logger().warning(
            f'no valid measurement for {off.silent_s:.3f} s '
            f'(> {int(self.values["stale.periods"])} periods): '
            'motors off (0 V), controller reset',
            throttle_duration_sec=1.0,
        )
        cmd = MotorVoltages()  # stamped on the sim's time base (heli_smc_controller.watch)
        ns_to_stamp(off.stamp_ns, cmd.header.stamp)
        cmd.pitch = 0.0
        cmd.yaw = 0.0
        self.cmd_pub.publish(cmd)


def main(argv: list[str] | None = None) -> int:
    """Console script ``heli_smc_controller``."""
    return run_node(
        ControllerNode,
        argv,
        'Sliding-mode controller of the 2-DOF helicopter (heli-ftc): measured angles in, '
        'motor voltages out, one command per measurement, stamped like it.',
        SPECS,
        epilog='topics: /heli/measured_joint_states, /heli/reference -> /heli/voltage_cmd, '
        '/heli/controller_state\ndefaults: share/heli_smc_controller/config/controller.yaml',
    )


if __name__ == '__main__':
    sys.exit(main())
