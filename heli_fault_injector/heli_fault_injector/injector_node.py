"""heli_fault_injector: the fault-injecting relay between plant and controller (SPEC sections
2, 4), as an rclpy adapter.

Its subscriptions, services, clients and timers decode, call the pure parts and publish or
carry out what they return: :mod:`.relay` (the three relays, faults at the message stamp),
:class:`.core.InjectorCore` (fault time, input watchdog, hold of the voltage commands, damping
sync with the sim), :mod:`.params` (the parameters). What the node does, its topics, services,
parameters and the one exception to "no buffering" (component faults): the package's
README.md.
"""

from __future__ import annotations

import sys
import time
from functools import partial
from typing import Any, Sequence

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState

from heli_common.contract import graph
from heli_common.contract.errors import MalformedMessage
from heli_common.contract.params import ParamSpec, package_defaults
from heli_common.runtime.node_main import (
    REALTIME_HOUSEKEEPING_NICE,
    REALTIME_PRIORITY,
    HeliNode,
    declare_described,
    realtime_scheduling,
    run_node,
)
from heli_common.runtime.qos import DATA, FRESHEST, profile
from heli_common.wire.cdr import (
    MotorVoltagesData,
    decode_imu,
    decode_joint_state,
    decode_motor_voltages,
    encode_motor_voltages,
)
from heli_common.wire.conversions import joint_state_arrays
from heli_fault_injector import core, relay
from heli_fault_injector.faults import parse_schedule_entry
from heli_fault_injector.msgs import description_fields, fault_state, param_float, set_request
from heli_fault_injector.params import DESCRIPTION, INJECTOR_SPECS, SCHEDULE_DOC
from heli_interfaces.msg import FaultState, MotorVoltages
from heli_interfaces.srv import ClearFaults, InjectFault

__all__ = ['FaultInjectorNode', 'main', 'SPECS']

NODE_NAME = graph.INJECTOR_NODE
#: what the node declares (``schedule`` apart: :meth:`FaultInjectorNode._declare_schedule`)
SPECS = [*INJECTOR_SPECS, REALTIME_PRIORITY, REALTIME_HOUSEKEEPING_NICE]


class FaultInjectorNode(HeliNode):
    """The injector node (one instance per graph); see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        defaults = package_defaults('heli_fault_injector', 'injector.yaml', NODE_NAME)
        values = declare_described(self, SPECS, defaults)
        self._core = core.InjectorCore(
            [values['v_max.pitch'], values['v_max.yaw']],
            sim_node='/' + str(values['sim_node']).strip('/'),
            damping_names=[values['damping_parameter.pitch'], values['damping_parameter.yaw']],
            hold_timeout=float(values['hold_timeout']),
            input_timeout=float(values['input_timeout']),
            ready=self._service_ready,
        )
        self._dropout_hold = bool(values['dropout_hold_last_command'])
        for entry in self._declare_schedule(defaults.get('schedule') or []):
            self._do(self._core.schedule(parse_schedule_entry(entry)))
        self._last_motor: MotorVoltagesData | None = None
        self._fut = None  # rclpy Future of the get/set request in flight
        self._measured_pub = self.create_publisher(
            JointState, graph.MEASURED_JOINT_STATES.name, DATA
        )
        self._motor_pub = self.create_publisher(
            MotorVoltages, graph.MOTOR_VOLTAGES_TOPIC.name, DATA
        )
        self._state_pub = self.create_publisher(
            FaultState, graph.FAULT_STATE_TOPIC.name, profile(graph.FAULT_STATE_TOPIC.qos)
        )
        # the loop's topics are taken and published serialized (heli_common.wire.cdr): no rosidl
        # message is built per control step; keep-last 1: the newest input is relayed, no
        # queue of overtaken ones (SPEC 2)
        self.create_subscription(
            JointState, graph.JOINT_STATES.name, self._on_joint_states, FRESHEST, raw=True
        )
        self.create_subscription(
            MotorVoltages, graph.VOLTAGE_CMD.name, self._on_voltage_cmd, FRESHEST, raw=True
        )
        self._imu_pub = self.create_publisher(Imu, graph.IMU_TOPIC.name, DATA)
        # realtime: relay the IMU only while someone reads /heli/imu (the sim then stops
        # publishing it too); lockstep: always, so every sample's draw is relayed
        self._imu_sub = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.get_parameter('use_sim_time').value:
            self._watch_imu_readers()
        else:
            self.create_timer(0.5, self._watch_imu_readers, clock=steady)
        self.create_service(InjectFault, graph.INJECT_SERVICE, self._on_inject)
        self.create_service(ClearFaults, graph.CLEAR_SERVICE, self._on_clear)
        sim_node = self._core.sim_node
        self._get_cli = self.create_client(GetParameters, f'{sim_node}/get_parameters')
        self._set_cli = self.create_client(SetParameters, f'{sim_node}/set_parameters')
        self._poll_timer = self.create_timer(
            float(values['sim_poll_period']), self._poll_sim, clock=steady
        )
        self.create_timer(0.05, self._check_hold_timeout, clock=steady)
        self.create_timer(0.1, self._check_inputs, clock=steady)
        self._do([self._core.publish_state(self._sim_clock())])
        self.get_logger().info(
            f'relaying /heli/joint_states -> /heli/measured_joint_states and /heli/voltage_cmd -> '
            f'/heli/motor_voltages; {len(self._core.faults)} fault(s) scheduled; '
            f'damping via {sim_node}'
        )
        if not self.get_parameter('use_sim_time').value:
            realtime_scheduling(
                self, int(values['realtime.priority']), int(values['realtime.housekeeping_nice'])
            )
        self.ready()  # parameter services last: a node that answers is complete

    def _declare_schedule(self, default: Sequence[Any]) -> list[str]:
        desc = ParameterDescriptor(description=SCHEDULE_DOC, read_only=True)
        if default:
            param = self.declare_parameter('schedule', [str(e) for e in default], desc)
        else:  # an empty list has no type: declare it as a string array
            param = self.declare_parameter('schedule', Parameter.Type.STRING_ARRAY, desc)
        return list(param.value) if param.value else []

    def _sim_clock(self) -> float | None:
        """The sim clock, s (use_sim_time and a /clock received), else None: the fault time
        before the first message (:meth:`InjectorCore.now`)."""
        if self.get_parameter('use_sim_time').value:
            ns = self.get_clock().now().nanoseconds
            return ns / 1e9 if ns > 0 else None
        return None

    def _service_ready(self, service: str) -> bool:
        return (self._get_cli if service == core.GET_SERVICE else self._set_cli).service_is_ready()

    # -- the core's actions ------------------------------------------------------------------
    def _do(self, actions) -> None:
        for a in actions:
            if isinstance(a, core.Log):
                self.log_at(a.level, a.text)
            elif isinstance(a, core.PublishState):
                self._state_pub.publish(fault_state(a.faults, self.get_clock().now().to_msg()))
            elif isinstance(a, core.Relay):
                for msg in a.items:
                    self._publish_motor(msg)
            elif isinstance(a, core.GetNominal):
                names = self._core.damping_names
                self._fut = self._get_cli.call_async(GetParameters.Request(names=names))
                self._fut.add_done_callback(partial(self._on_nominal, a.seq))
            elif isinstance(a, core.SetDamping):
                names = self._core.damping_names
                self._fut = self._set_cli.call_async(set_request(names, a.values))
                self._fut.add_done_callback(partial(self._on_set, a.seq))
            elif isinstance(a, core.Abandon):
                for cli in (self._get_cli, self._set_cli):
                    try:
                        cli.remove_pending_request(self._fut)
                    except (KeyError, ValueError, AttributeError):
                        pass
                self._fut = None
            else:
                raise AssertionError(a)

    # -- relays (the transformations: heli_fault_injector.relay) -----------------------------
    def _on_joint_states(self, data: bytes) -> None:
        now = time.monotonic()
        self._do(self._core.heard(graph.JOINT_STATES.name, now))
        try:
            msg = decode_joint_state(data)
            pos, vel = joint_state_arrays(msg, need_velocity=len(msg.velocity) > 0)
        except MalformedMessage as err:
            self.get_logger().warning(
                f'dropped /heli/joint_states: {err}', throttle_duration_sec=1.0
            )
            return
        self._do(self._core.on_sample(msg.stamp_ns / 1e9, now))
        last = self._last_motor if self._dropout_hold else None
        out = relay.joint_states(data, msg, pos, vel, self._core.faults, last)
        if out.data is not None:
            self._measured_pub.publish(out.data)
        elif out.hold is not None:
            self._emit_voltage(out.hold)

    def _watch_imu_readers(self) -> None:
        wanted = (
            self.get_parameter('use_sim_time').value or self._imu_pub.get_subscription_count() > 0
        )
        if wanted and self._imu_sub is None:
            self._imu_sub = self.create_subscription(
                Imu, graph.IMU_RAW.name, self._on_imu, DATA, raw=True
            )
        elif not wanted and self._imu_sub is not None:
            self.destroy_subscription(self._imu_sub)
            self._imu_sub = None

    def _on_imu(self, data: bytes) -> None:
        try:
            msg = decode_imu(data)
        except MalformedMessage as err:
            self.get_logger().warning(f'dropped /heli/imu_raw: {err}', throttle_duration_sec=1.0)
            return
        why = relay.imu_refusal(msg)
        if why is not None:
            self.get_logger().warning(f'dropped /heli/imu_raw: {why}', throttle_duration_sec=1.0)
            return
        self._imu_pub.publish(relay.imu(data, msg, self._core.faults))

    def _on_voltage_cmd(self, data: bytes) -> None:
        now = time.monotonic()
        self._do(self._core.heard(graph.VOLTAGE_CMD.name, now))
        try:
            msg = decode_motor_voltages(data)
        except MalformedMessage as err:
            self.get_logger().warning(
                f'dropped /heli/voltage_cmd: {err}', throttle_duration_sec=1.0
            )
            return
        why = relay.voltage_refusal(msg)
        if why is not None:
            self.get_logger().warning(
                f'dropped /heli/voltage_cmd: {why}', throttle_duration_sec=1.0
            )
            return
        self._do(self._core.on_sample(msg.stamp_ns / 1e9, now))
        self._emit_voltage(*relay.voltages(data, msg, self._core.faults))

    def _emit_voltage(self, msg: MotorVoltagesData, data: bytes | None = None) -> None:
        """Publish (``data``: ``msg`` serialized already), unless the core holds it (a damping
        change the sim must see first is in flight: it comes back in a Relay)."""
        if not self._core.hold(msg.stamp_ns / 1e9, msg):
            self._publish_motor(msg, data)

    def _publish_motor(self, msg: MotorVoltagesData, data: bytes | None = None) -> None:
        if data is None:
            data = encode_motor_voltages(msg.stamp_ns, msg.pitch, msg.yaw, msg.frame_id)
        self._motor_pub.publish(data)
        self._last_motor = msg

    # -- services, answers, timers -----------------------------------------------------------
    def _on_inject(self, request: InjectFault.Request, response: InjectFault.Response):
        fields = description_fields(request.fault)
        r = self._core.inject(*fields, now=time.monotonic(), clock=self._sim_clock())
        response.success, response.message, response.id = r.success, r.message, r.id
        self._do(r.actions)
        return response

    def _on_clear(self, request: ClearFaults.Request, response: ClearFaults.Response):
        r = self._core.clear(request.ids, now=time.monotonic(), clock=self._sim_clock())
        response.cleared, response.success, response.message = r.cleared, r.success, r.message
        self._do(r.actions)
        return response

    def _on_nominal(self, seq: int, fut) -> None:
        result = fut.result()
        values = None if result is None else [param_float(v) for v in result.values]
        self._do(self._core.on_nominal(seq, values, time.monotonic(), self._sim_clock()))

    def _on_set(self, seq: int, fut) -> None:
        result = fut.result()
        results = None if result is None else [(r.successful, r.reason) for r in result.results]
        self._do(self._core.on_set_result(seq, results, time.monotonic(), self._sim_clock()))

    def _poll_sim(self) -> None:
        """Read the nominal damping from the sim once its parameter service is there."""
        if self._core.nominal is not None:
            self._poll_timer.cancel()
            return
        self._do(self._core.poll(time.monotonic()))

    def _check_hold_timeout(self) -> None:
        self._do(self._core.check_hold_timeout(time.monotonic()))

    def _check_inputs(self) -> None:
        self._do(self._core.check_inputs(time.monotonic()))

    def close(self) -> None:
        """Best effort at shutdown: restore the sim's nominal damping if a fault changed it."""
        nominal = self._core.restore()
        if nominal is None or not self.context.ok():
            return
        try:
            fut = self._set_cli.call_async(set_request(self._core.damping_names, nominal))
            rclpy.spin_until_future_complete(self, fut, timeout_sec=1.0)
        except Exception:  # noqa: BLE001 - shutting down; nothing more to do
            pass


def main(argv: Sequence[str] | None = None) -> int:
    return run_node(
        FaultInjectorNode,
        argv,
        DESCRIPTION,
        [*SPECS, ParamSpec('schedule', SCHEDULE_DOC)],
        epilog='client without the ros2 CLI: heli_fault --help',
    )


if __name__ == '__main__':
    sys.exit(main())
