"""heli_smc_controller: the sliding-mode controller node, a thin rclpy adapter.

Measurements in (``/heli/measured_joint_states``; ``/heli/reference``, ``/heli/imu`` as
configured), one command and one controller state out per valid measurement, stamped like it;
motors off after a silence; live parameters. The behaviour, topics and parameters are documented
in heli_smc_controller/README.md; the logic is pure, beside this file: :mod:`.core` (the control
step), :mod:`.params` (parameters, check, live changes), :mod:`.watch` (skipped stamps, motors
off), :mod:`.fdi_mode` (fault-tolerant mode), :mod:`.reference`. This file subscribes, decodes,
calls them, encodes, publishes and logs.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState, TimeReference
from std_msgs.msg import UInt64

from heli_common.contract import graph
from heli_common.contract.errors import MalformedMessage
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
from heli_smc_controller import params
from heli_smc_controller.core import (
    NODE_NAME,
    BadMeasurement,
    ControllerCore,
    build_core,
    controller_defaults,
    overflowed,
    state_fields,
)
from heli_smc_controller.fdi_mode import FdiMode
from heli_smc_controller.reference import ExternalReference, joint_state_reference
from heli_smc_controller.watch import MeasurementWatch, measurement_age

__all__ = ['ControllerNode', 'SPECS', 'main']

#: declared in this order (as before the table moved to :mod:`.params`)
SPECS = [
    *params.CONTROLLER_SPECS,
    REALTIME_PRIORITY,
    REALTIME_HOUSEKEEPING_NICE,
    *params.MODEL_SPECS,
]


class ControllerNode(HeliNode):
    """The controller node; see heli_smc_controller/README.md for topics and behaviour."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.values: dict[str, Any] = declare_described(
            self,
            SPECS,
            controller_defaults(),
            extra_check=lambda proposed: params.check({**self.values, **proposed}),
        )
        try:
            self.core: ControllerCore = build_core(self.values)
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
        # ROS time (sim time with use_sim_time) per answered measurement from the clock's handle,
        # not Clock.now(): the same nanoseconds without a Time object per sample
        self._clock_handle = self.get_clock().handle
        self._time_ref: tuple[int, int] | None = None  # (wall ns, plant ns) of one due sample
        self.create_subscription(
            TimeReference,
            graph.private_name(graph.SIM_NODE, graph.SIM_TIME_REFERENCE),
            self._on_time_reference,
            LATCHED,
        )
        self.watch = MeasurementWatch(float(self.values['control.period']), self.core.gap)
        self._skipped_pub = self.create_publisher(UInt64, graph.CONTROLLER_SKIPPED.name, LATCHED)
        self._skipped_published = -1
        self.watchdog = self.create_timer(params.watchdog_period(self.values), self._on_watchdog)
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

    def _apply(self, changes: list[Parameter]) -> None:
        changed = {p.name: p.value for p in changes if p.name in self.values}
        if not changed:
            return
        self.values.update(changed)
        done = params.reconfigure(self.core, self.values, set(changed), self.watch, self.fdi)
        for line in done.log:
            self.get_logger().info(line)
        if done.retime:
            self.destroy_timer(self.watchdog)
            self.watchdog = self.create_timer(
                params.watchdog_period(self.values), self._on_watchdog
            )

    # -- input --------------------------------------------------------------------------------
    def _on_measurement(self, data: bytes) -> None:
        try:
            msg = decode_joint_state(data)
        except MalformedMessage as err:
            self.get_logger().warning(f'measurement dropped: {err}', throttle_duration_sec=1.0)
            return
        try:  # fdi.mode is read-only: one of the two paths for the node's life
            y, _ = joint_state_arrays(msg)
            out = None if self.fdi is not None else self.core.update(msg.stamp_ns * 1e-9, y)
        except (MalformedMessage, BadMeasurement) as err:
            self.get_logger().warning(f'measurement dropped: {err}', throttle_duration_sec=1.0)
            return
        if out is not None:
            self._publish(msg, out, out.u_raw, out.u)
        else:  # FDI: wait for the IMU sample of the same stamp (or fdi.imu_wait)
            self._pairs.add_key(msg.stamp_ns, (msg, y), time.monotonic())
            self._fdi_process()

    def _publish(self, msg: JointStateData, out, u_raw, u) -> None:
        """Publish the command ``u`` answering ``msg`` and the controller state."""
        if overflowed(out):
            self.core.reset()
            self.get_logger().warning(
                f'measurement dropped: {out.y.tolist()} rad gives a non-finite command; '
                'controller re-initialised',
                throttle_duration_sec=1.0,
            )
            return
        with self._clock_handle:
            now_ns = self._clock_handle.get_now().nanoseconds
        if self.watch.answered(msg.stamp_ns, now_ns):
            self.get_logger().info('measurements resumed; differentiator re-initialised')
        if out.reinitialised:
            self.get_logger().debug(f'controller (re)initialised at t = {out.t:.3f} s')
        u0, u1, pairs, saturated = state_fields(out, u_raw, u)
        self.cmd_pub.publish(encode_motor_voltages(msg.stamp_ns, u0, u1, msg.frame_id))
        rt = not self._sim_time  # lockstep: age 0
        age = measurement_age(time.time_ns(), msg.stamp_ns, self._time_ref) if rt else 0.0
        self.state_pub.publish(
            encode_controller_state(
                msg.stamp_ns, msg.frame_id, self.core.law_name, pairs, saturated, age
            )
        )

    def _on_time_reference(self, msg: TimeReference) -> None:
        self._time_ref = (stamp_to_ns(msg.header.stamp), stamp_to_ns(msg.time_ref))

    def _on_reference(self, msg: JointState) -> None:
        ref = self.core.reference
        if not isinstance(ref, ExternalReference):
            return
        try:
            ref.set(*joint_state_reference(msg))
        except (MalformedMessage, ValueError) as err:
            self.get_logger().warning(f'reference dropped: {err}', throttle_duration_sec=1.0)

    # -- fault-tolerant mode (fdi.mode monitor | active) ---------------------------------------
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
        log = self.get_logger()
        for pair in self._pairs.pop(time.monotonic()):
            msg, y = pair.key
            if pair.partner is None:
                log.warning(
                    f'no IMU sample stamped {pair.stamp} ns: controlled without an FDI update'
                    + ('' if self._pairs.partner_seen else ' (nothing on /heli/imu yet)'),
                    throttle_duration_sec=1.0,
                )
            if pair.reset:
                log.warning('stamps jumped back; FDI reset')
                self.fdi.reset()
            step = self.fdi.control(self.core, pair.stamp * 1e-9, y, pair.partner)
            if step.fdi_dropped:
                log.warning(step.fdi_dropped, throttle_duration_sec=1.0)
            if step.damping:
                log.info(step.damping)
            if step.dropped:
                log.warning(step.dropped, throttle_duration_sec=1.0)
                continue
            self._publish(msg, step.out, step.u_raw, step.u)
            if self.fdi.out is not None:
                self.fdi_pub.publish(
                    fdi_state_message(
                        self.fdi.out,
                        pair.stamp,
                        mode=self.fdi.mode,
                        compensating=self.fdi.compensating,
                    )
                )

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
