"""heli_fault_injector: the fault-injecting relay between plant and controller
(SPEC sections 2, 4).

Relays, keeping every header stamp and adding no buffering (but see *component faults*):

* ``/heli/joint_states`` -> ``/heli/measured_joint_states`` with the active sensor faults applied
  to the angles (velocity and effort fields, if any, are passed on unchanged);
* ``/heli/voltage_cmd`` -> ``/heli/motor_voltages`` with the active actuator faults applied;
* ``/heli/imu_raw`` -> ``/heli/imu`` (sensor_msgs/Imu, the sim's body IMU) with the active IMU
  faults (target ``imu``) applied to the gyro rates (heli_fdi's analytical redundancy); in
  realtime only while ``/heli/imu`` has a reader (the sim then publishes it only while relayed).

Every fault window is evaluated at the **stamp of the message** being relayed, never at the wall
clock, so lockstep runs are deterministic. "Now" (for a requested start in the past, and for
the ``active`` flags of ``/heli/fault_state``) is the latest relayed stamp (the sim stamps with
plant time in both modes); before the first message it is the sim clock with use_sim_time, and
otherwise unknown (a requested start is then kept as given, and nothing shows as active).

Component faults (damping, eqs 49-50) are applied through the sim's parameter service
(``<sim_node>/set_parameters``, ``damping.pitch`` / ``damping.yaw``). The nominal damping is read
from the sim (``get_parameters``) as soon as its service is reachable, once, before any change.
Whenever the damping the faults call for at a message stamp differs from what the sim has, the
node sends the new values, and **holds the relay of every voltage command stamped at or after
that stamp until the sim has acknowledged** (or ``hold_timeout`` s of wall time passed). In
lockstep the sim therefore integrates the step that starts at the fault's start (or end) with
the new damping. This is the single exception to "no buffering". When a component fault ends or
is cleared the nominal damping is restored the same way (and on shutdown, best effort).

Services: ``/heli/fault_injector/inject`` (heli_interfaces/srv/InjectFault) and
``/heli/fault_injector/clear`` (ClearFaults, empty ids = all). ``/heli/fault_state`` (reliable,
transient-local, depth 1) is published at start and on every change: inject, clear, a fault
becoming active, a fault ending (ended faults are dropped from the list).

Faults may be scheduled at start with the ``schedule`` parameter
(``config/schedule_example.yaml``). The fault models and their composition order are in
:mod:`heli_fault_injector.faults`.

This node is an adapter: subscriptions, services, clients and timers that decode, call the pure
:class:`heli_fault_injector.core.InjectorCore` (fault time, input watchdog, hold of the voltage
commands, damping sync and its hold timeout) and carry out the actions it returns.
"""

from __future__ import annotations

import sys
import time
from functools import partial
from typing import Any, Sequence

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, ParameterValue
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
    encode_imu,
    encode_joint_state,
    encode_motor_voltages,
)
from heli_common.wire.conversions import finite, joint_state_arrays
from heli_fault_injector.core import (
    GET_SERVICE,
    Abandon,
    GetNominal,
    InjectorCore,
    Log,
    PublishState,
    Relay,
    SetDamping,
)
from heli_fault_injector.faults import FaultSpec, parse_schedule_entry
from heli_interfaces.msg import Fault as FaultMsg
from heli_interfaces.msg import FaultDescription, FaultState, MotorVoltages
from heli_interfaces.srv import ClearFaults, InjectFault

__all__ = ['FaultInjectorNode', 'main', 'SPECS']

NODE_NAME = graph.INJECTOR_NODE

SPECS = [
    ParamSpec(
        'v_max.pitch',
        'V_p, pitch voltage limit scaling the actuator additive fault '
        '(u_f = u - l*V_max), V; match heli_sim_node model.v_max_p',
        min=1e-6,
        read_only=True,
    ),
    ParamSpec(
        'v_max.yaw',
        'V_y, yaw voltage limit scaling the actuator additive fault, V; match '
        'heli_sim_node model.v_max_y',
        min=1e-6,
        read_only=True,
    ),
    ParamSpec(
        'sim_node',
        'node whose damping parameters component faults set (its '
        'get_parameters/set_parameters services)',
        read_only=True,
    ),
    ParamSpec(
        'damping_parameter.pitch',
        "name of the sim's pitch damping parameter B_p (N*m*s/rad)",
        read_only=True,
    ),
    ParamSpec(
        'damping_parameter.yaw',
        "name of the sim's yaw damping parameter B_y (N*m*s/rad)",
        read_only=True,
    ),
    ParamSpec(
        'sim_poll_period',
        "how often the sim's parameter service is looked for until the nominal damping is read, s",
        min=0.01,
        max=60.0,
        read_only=True,
    ),
    ParamSpec(
        'hold_timeout',
        'longest wall time a voltage command is held while the sim '
        'acknowledges a damping change, s',
        min=0.0,
        max=60.0,
        read_only=True,
    ),
    ParamSpec(
        'dropout_hold_last_command',
        'on a measurement dropped by a dropout fault, republish '
        'the last motor voltages with its stamp (zero-order hold; keeps lockstep stepping)',
        read_only=True,
    ),
    ParamSpec(
        'input_timeout',
        'wall seconds without /heli/joint_states (sim) or /heli/voltage_cmd '
        '(controller), after the first one, before a warning that the input went silent; '
        '0 = never',
        min=0.0,
        max=3600.0,
        read_only=True,
    ),
    REALTIME_PRIORITY,
    REALTIME_HOUSEKEEPING_NICE,
]
SCHEDULE_DOC = (
    'faults scheduled at start, list of strings "TARGET MODEL PITCH YAW START '
    '[DURATION [SEED]]" or YAML mappings (see config/schedule_example.yaml)'
)


def description_msg(spec: FaultSpec) -> FaultDescription:
    """A FaultSpec as a heli_interfaces/msg/FaultDescription."""
    return FaultDescription(
        target=spec.target,
        model=spec.model,
        magnitude=[float(v) for v in spec.magnitude],
        start=float(spec.start),
        duration=float(spec.duration),
        seed=int(spec.seed),
    )


def _param_float(value: ParameterValue) -> float | None:
    if value.type == ParameterType.PARAMETER_DOUBLE:
        return float(value.double_value)
    if value.type == ParameterType.PARAMETER_INTEGER:
        return float(value.integer_value)
    return None


class FaultInjectorNode(HeliNode):
    """The injector node (one instance per graph); see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        defaults = package_defaults('heli_fault_injector', 'injector.yaml', NODE_NAME)
        values = declare_described(self, SPECS, defaults)
        self._core = InjectorCore(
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
        if self.get_parameter('use_sim_time').value:
            self._watch_imu_readers()
        else:
            self.create_timer(
                0.5, self._watch_imu_readers, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        self.create_service(InjectFault, graph.INJECT_SERVICE, self._on_inject)
        self.create_service(ClearFaults, graph.CLEAR_SERVICE, self._on_clear)
        sim_node = self._core.sim_node
        self._get_cli = self.create_client(GetParameters, f'{sim_node}/get_parameters')
        self._set_cli = self.create_client(SetParameters, f'{sim_node}/set_parameters')
        steady = Clock(clock_type=ClockType.STEADY_TIME)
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
                self,
                int(values['realtime.priority']),
                int(values['realtime.housekeeping_nice']),
            )
        self.ready()  # parameter services last: a node that answers is complete

    def _declare_schedule(self, default: Sequence[Any]) -> list[str]:
        desc = ParameterDescriptor(description=SCHEDULE_DOC, read_only=True)
        if default:
            param = self.declare_parameter('schedule', [str(e) for e in default], desc)
        else:  # an empty list has no type: declare it as a string array
            param = self.declare_parameter('schedule', Parameter.Type.STRING_ARRAY, desc)
        value = param.value
        return list(value) if value else []

    def _sim_clock(self) -> float | None:
        """The sim clock, s (use_sim_time and a /clock received), else None: the fault time
        before the first message (:meth:`InjectorCore.now`)."""
        if self.get_parameter('use_sim_time').value:
            ns = self.get_clock().now().nanoseconds
            return ns / 1e9 if ns > 0 else None
        return None

    def _service_ready(self, service: str) -> bool:
        return (self._get_cli if service == GET_SERVICE else self._set_cli).service_is_ready()

    # -- the core's actions ------------------------------------------------------------------
    def _do(self, actions) -> None:
        for a in actions:
            if isinstance(a, Log):  # one call site per level: rclpy refuses a change of one
                if a.level == 'info':
                    self.get_logger().info(a.text)
                elif a.level == 'warning':
                    self.get_logger().warning(a.text)
                else:
                    self.get_logger().error(a.text)
            elif isinstance(a, PublishState):
                msg = FaultState()
                msg.header.stamp = self.get_clock().now().to_msg()
                msg.faults = [
                    FaultMsg(id=i, description=description_msg(spec), active=on)
                    for i, spec, on in a.faults
                ]
                self._state_pub.publish(msg)
            elif isinstance(a, Relay):
                for msg in a.items:
                    self._publish_motor(msg)
            elif isinstance(a, GetNominal):
                names = self._core.damping_names
                self._fut = self._get_cli.call_async(GetParameters.Request(names=names))
                self._fut.add_done_callback(partial(self._on_nominal, a.seq))
            elif isinstance(a, SetDamping):
                self._fut = self._set_cli.call_async(self._set_request(a.values))
                self._fut.add_done_callback(partial(self._on_set, a.seq))
            elif isinstance(a, Abandon):
                for cli in (self._get_cli, self._set_cli):
                    try:
                        cli.remove_pending_request(self._fut)
                    except (KeyError, ValueError, AttributeError):
                        pass
                self._fut = None
            else:
                raise AssertionError(a)

    def _set_request(self, values: Sequence[float]) -> SetParameters.Request:
        request = SetParameters.Request()
        for name, value in zip(self._core.damping_names, values):
            request.parameters.append(
                ParameterMsg(
                    name=name,
                    value=ParameterValue(
                        type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
                    ),
                )
            )
        return request

    # -- relays ------------------------------------------------------------------------------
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
        t = msg.stamp_ns / 1e9
        self._do(self._core.on_sample(t, now))
        faults = self._core.faults
        if not faults.has_target('sensor'):
            if msg.name == graph.JOINT_NAMES and not msg.velocity and not msg.effort:
                # no sensor fault, and the sim's own layout: the bytes it would be encoded to
                self._measured_pub.publish(data)
                return
            y = pos
        else:
            y = faults.measure(t, pos)
        if y is None:  # a dropout fault lost this measurement
            if self._dropout_hold and self._last_motor is not None:
                zoh = self._last_motor._replace(stamp_ns=msg.stamp_ns, frame_id=msg.frame_id)
                self._emit_voltage(zoh, t)
            return
        velocity = () if vel is None else (float(vel[0]), float(vel[1]))
        effort = ()
        if len(msg.effort) == len(msg.name):
            effort = tuple(float(msg.effort[msg.name.index(j)]) for j in graph.JOINT_NAMES)
        self._measured_pub.publish(
            encode_joint_state(
                msg.stamp_ns,
                graph.JOINT_NAMES,
                (float(y[0]), float(y[1])),
                velocity,
                effort,
                msg.frame_id,
            )
        )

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
        """Relay the IMU with the IMU faults active at its stamp (gyro [q, r]; nothing else)."""
        try:
            msg = decode_imu(data)
        except MalformedMessage as err:
            self.get_logger().warning(f'dropped /heli/imu_raw: {err}', throttle_duration_sec=1.0)
            return
        if not finite(*msg.angular_velocity):
            self.get_logger().warning(
                'dropped /heli/imu_raw: non-finite gyro rates', throttle_duration_sec=1.0
            )
            return
        if self._core.faults.has_target('imu'):
            g = self._core.faults.measure_imu(msg.stamp_ns / 1e9, list(msg.angular_velocity))
            data = encode_imu(
                msg.stamp_ns,
                msg.frame_id,
                msg.orientation,
                msg.orientation_covariance,
                (msg.angular_velocity[0], float(g[1]), float(g[2])),
                msg.angular_velocity_covariance,
                msg.linear_acceleration,
                msg.linear_acceleration_covariance,
            )
        self._imu_pub.publish(data)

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
        if not finite(msg.pitch, msg.yaw):
            self.get_logger().warning(
                f'dropped /heli/voltage_cmd: non-finite voltages [{msg.pitch}, {msg.yaw}]',
                throttle_duration_sec=1.0,
            )
            return
        t = msg.stamp_ns / 1e9
        self._do(self._core.on_sample(t, now))
        if not self._core.faults.has_target('actuator'):
            self._emit_voltage(msg, t, data)  # unchanged: relayed as it came
            return
        u = self._core.faults.actuate(t, [msg.pitch, msg.yaw])
        self._emit_voltage(msg._replace(pitch=float(u[0]), yaw=float(u[1])), t)

    def _emit_voltage(self, msg: MotorVoltagesData, t: float, data: bytes | None = None) -> None:
        """Publish (``data``: ``msg`` serialized already), unless the core holds it (a damping
        change the sim must see first is in flight: it comes back in a Relay)."""
        if not self._core.hold(t, msg):
            self._publish_motor(msg, data)

    def _publish_motor(self, msg: MotorVoltagesData, data: bytes | None = None) -> None:
        self._motor_pub.publish(
            data
            if data is not None
            else encode_motor_voltages(msg.stamp_ns, msg.pitch, msg.yaw, msg.frame_id)
        )
        self._last_motor = msg

    # -- services, answers, timers -----------------------------------------------------------
    def _on_inject(self, request: InjectFault.Request, response: InjectFault.Response):
        d = request.fault
        r = self._core.inject(
            d.target,
            d.model,
            list(d.magnitude),
            d.start,
            d.duration,
            d.seed,
            now=time.monotonic(),
            clock=self._sim_clock(),
        )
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
        values = None if result is None else [_param_float(v) for v in result.values]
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
            fut = self._set_cli.call_async(self._set_request(nominal))
            rclpy.spin_until_future_complete(self, fut, timeout_sec=1.0)
        except Exception:  # noqa: BLE001 - shutting down; nothing more to do
            pass


def main(argv: Sequence[str] | None = None) -> int:
    return run_node(
        FaultInjectorNode,
        argv,
        'Fault-injecting relay between heli_sim_node and the controller: sensor faults on '
        '/heli/joint_states -> /heli/measured_joint_states, actuator faults on '
        "/heli/voltage_cmd -> /heli/motor_voltages, component faults on the sim's damping "
        'parameters. Services /heli/fault_injector/inject and /heli/fault_injector/clear; '
        'state on /heli/fault_state.',
        [*SPECS, ParamSpec('schedule', SCHEDULE_DOC)],
        epilog='client without the ros2 CLI: heli_fault --help',
    )


if __name__ == '__main__':
    sys.exit(main())
