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
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Sequence

import numpy as np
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
from heli_fault_injector.faults import (
    FaultError,
    FaultSet,
    FaultSpec,
    check_component_range,
    parse_schedule_entry,
)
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


#: Inputs watched for silence, and who publishes them.
_INPUTS = {graph.JOINT_STATES.name: 'heli_sim_node', graph.VOLTAGE_CMD.name: 'the controller'}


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
        self._v_max = np.array([values['v_max.pitch'], values['v_max.yaw']], dtype=float)
        self._sim_node = '/' + str(values['sim_node']).strip('/')
        self._damping_names = [
            str(values['damping_parameter.pitch']),
            str(values['damping_parameter.yaw']),
        ]
        self._hold_timeout = float(values['hold_timeout'])
        self._dropout_hold = bool(values['dropout_hold_last_command'])

        self._faults = FaultSet(self._v_max)
        self._unchecked: set[int] = set()  # component additive faults awaiting the nominal damping
        for entry in self._declare_schedule(defaults.get('schedule') or []):
            spec = parse_schedule_entry(entry)
            fault = self._faults.add(spec, require_nominal=False)
            if (spec.target, spec.model) == ('component', 'additive'):
                self._unchecked.add(fault.id)
            self.get_logger().info(f'scheduled fault {fault.id}: {spec.describe()}')

        # relay state
        self._t_latest: float | None = None  # latest relayed stamp, s
        self._last_active: frozenset[int] = frozenset()
        self._last_motor: MotorVoltagesData | None = None
        # component-fault state (damping on the sim)
        self._nominal: np.ndarray | None = None  # B_nom read from the sim
        self._applied: np.ndarray | None = None  # what we last set on the sim (None: untouched)
        self._failed: np.ndarray | None = None  # a target the sim refused (not retried)
        self._pending = None  # rclpy Future of a get/set in flight
        self._pending_since = 0.0
        self._pending_target: np.ndarray | None = None
        self._resync = False
        self._hold_from: float | None = None  # hold voltage stamps >= this while pending
        self._held: list[MotorVoltagesData] = []
        # input watchdog (wall clock: sim time stands still when the sim is gone)
        self._input_timeout = float(values['input_timeout'])
        self._last_input: dict[str, float | None] = {t: None for t in _INPUTS}
        self._silent: set[str] = set()
        self._warned: dict[str, float] = {}  # topic -> when its silence was last warned about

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
        self._get_cli = self.create_client(GetParameters, f'{self._sim_node}/get_parameters')
        self._set_cli = self.create_client(SetParameters, f'{self._sim_node}/set_parameters')
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._poll_timer = self.create_timer(
            float(values['sim_poll_period']), self._poll_sim, clock=steady
        )
        self.create_timer(0.05, self._check_hold_timeout, clock=steady)
        self.create_timer(0.1, self._check_inputs, clock=steady)
        self._publish_state()
        self.get_logger().info(
            f'relaying /heli/joint_states -> /heli/measured_joint_states and /heli/voltage_cmd -> '
            f'/heli/motor_voltages; {len(self._faults)} fault(s) scheduled; '
            f'damping via {self._sim_node}'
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

    # -- time --------------------------------------------------------------------------------
    def _now(self) -> float | None:
        """The latest relayed stamp, s; before any message the sim clock (use_sim_time and a
        /clock received), else None: time is not known yet, so no fault is active."""
        if self._t_latest is not None:
            return self._t_latest
        if self.get_parameter('use_sim_time').value:
            ns = self.get_clock().now().nanoseconds
            return ns / 1e9 if ns > 0 else None
        return None

    def _advance(self, t: float) -> None:
        """At stamp ``t``: drop ended faults, publish the state if the active set changed,
        bring the sim's damping in line."""
        if not self._faults and not self._last_active and self._applied is None:
            return  # no fault, none just ended, the sim's damping untouched: nothing to do
        expired = self._faults.expire(t)
        active = self._faults.active_ids(t)
        for fid in expired:
            self._unchecked.discard(fid)
            self.get_logger().info(f'fault {fid} ended at t = {t:.6f} s')
        if expired or active != self._last_active:
            for fid in sorted(active - self._last_active):
                self.get_logger().info(f'fault {fid} active from t = {t:.6f} s')
            self._publish_state()
        if self._faults.has_target('component') or self._applied is not None:
            self._sync_damping(t)

    # -- relays ------------------------------------------------------------------------------
    def _heard(self, topic: str) -> None:
        self._last_input[topic] = time.monotonic()
        if topic in self._silent:
            self._silent.discard(topic)
            self._warned.pop(topic, None)
            self.get_logger().info(f'{topic} is back ({_INPUTS[topic]} up again): relaying')

    def _check_inputs(self) -> None:
        """Warn while an input that was flowing has been silent for ``input_timeout`` s."""
        if self._input_timeout <= 0.0:
            return
        now = time.monotonic()
        for topic, last in self._last_input.items():
            if last is None or now - last < self._input_timeout:
                continue
            self._silent.add(topic)
            # throttled per topic: one throttled call site for both inputs let a warning about
            # one silence hide the other's for 10 s
            if now - self._warned.get(topic, -math.inf) < 10.0:
                continue
            self._warned[topic] = now
            self.get_logger().warning(
                f'no {topic} for {now - last:.1f} s (input_timeout {self._input_timeout:g} s): is '
                f'{_INPUTS[topic]} running? Relaying resumes when it is back'
            )

    def _on_joint_states(self, data: bytes) -> None:
        self._heard(graph.JOINT_STATES.name)
        try:
            msg = decode_joint_state(data)
            pos, vel = joint_state_arrays(msg, need_velocity=len(msg.velocity) > 0)
        except MalformedMessage as err:
            self.get_logger().warning(
                f'dropped /heli/joint_states: {err}', throttle_duration_sec=1.0
            )
            return
        t = msg.stamp_ns / 1e9
        self._t_latest = t
        self._advance(t)
        if not self._faults.has_target('sensor'):
            if msg.name == graph.JOINT_NAMES and not msg.velocity and not msg.effort:
                # no sensor fault, and the sim's own layout: the bytes it would be encoded to
                self._measured_pub.publish(data)
                return
            y = pos
        else:
            y = self._faults.measure(t, pos)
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
        if self._faults.has_target('imu'):
            g = self._faults.measure_imu(msg.stamp_ns / 1e9, list(msg.angular_velocity))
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
        self._heard(graph.VOLTAGE_CMD.name)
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
        self._t_latest = t
        self._advance(t)
        if not self._faults.has_target('actuator'):
            self._emit_voltage(msg, t, data)  # unchanged: relayed as it came
            return
        u = self._faults.actuate(t, [msg.pitch, msg.yaw])
        self._emit_voltage(msg._replace(pitch=float(u[0]), yaw=float(u[1])), t)

    def _emit_voltage(self, msg: MotorVoltagesData, t: float, data: bytes | None = None) -> None:
        """Publish (``data``: ``msg`` serialized already), unless a damping change the sim must
        see first is in flight (then hold)."""
        if self._held or (
            self._pending is not None and self._hold_from is not None and t >= self._hold_from
        ):
            self._held.append(msg)
            return
        self._publish_motor(msg, data)

    def _publish_motor(self, msg: MotorVoltagesData, data: bytes | None = None) -> None:
        self._motor_pub.publish(
            data
            if data is not None
            else encode_motor_voltages(msg.stamp_ns, msg.pitch, msg.yaw, msg.frame_id)
        )
        self._last_motor = msg

    def _flush_held(self) -> None:
        held, self._held, self._hold_from = self._held, [], None
        for msg in held:
            self._publish_motor(msg)

    # -- services ----------------------------------------------------------------------------
    def _on_inject(self, request: InjectFault.Request, response: InjectFault.Response):
        d = request.fault
        now = self._now()
        try:
            spec = FaultSpec.create(
                d.target, d.model, list(d.magnitude), d.start, d.duration, d.seed
            )
            fault = self._faults.add(spec, now=now, nominal_damping=self._nominal)
        except FaultError as err:
            response.success, response.message, response.id = False, str(err), 0
            self.get_logger().warning(f'refused fault: {err}')
            return response
        note = ''
        if fault.spec.start != spec.start:
            note = f' (requested start {spec.start:g} s is past: starts now)'
        if spec.target == 'component' and self._nominal is None:
            note += f'; {self._sim_node} not reached yet: the damping is set when it is'
        response.success, response.id = True, fault.id
        response.message = f'fault {fault.id}: {fault.spec.describe()}{note}'
        self.get_logger().info(f'injected {response.message}')
        self._publish_state()
        if spec.target == 'component' and now is not None:
            self._sync_damping(now)
        return response

    def _on_clear(self, request: ClearFaults.Request, response: ClearFaults.Response):
        ids = [int(i) for i in request.ids]
        cleared = self._faults.remove(ids)
        self._unchecked.difference_update(cleared)
        unknown = sorted(set(ids) - set(cleared))
        response.cleared = cleared
        response.success = not unknown
        response.message = (
            f'cleared {len(cleared)} fault(s): {cleared}'
            if not unknown
            else f'no fault with id {unknown}; cleared {cleared}'
        )
        self.get_logger().info(response.message)
        self._publish_state()
        if (self._applied is not None or self._pending is not None) and self._now() is not None:
            self._sync_damping(self._now())
        return response

    def _publish_state(self) -> None:
        t = self._now()
        msg = FaultState()
        msg.header.stamp = self.get_clock().now().to_msg()
        active = set()
        for f in self._faults.faults:
            on = t is not None and f.active_at(t)
            if on:
                active.add(f.id)
            msg.faults.append(FaultMsg(id=f.id, description=description_msg(f.spec), active=on))
        self._last_active = frozenset(active)
        self._state_pub.publish(msg)

    # -- damping on the sim (component faults) -----------------------------------------------
    def _poll_sim(self) -> None:
        """Read the nominal damping from the sim once its parameter service is there."""
        if self._nominal is not None:
            self._poll_timer.cancel()
            return
        if self._pending is None and self._get_cli.service_is_ready():
            self._request_nominal()

    def _request_nominal(self) -> None:
        fut = self._get_cli.call_async(GetParameters.Request(names=self._damping_names))
        self._start_pending(fut, None)
        fut.add_done_callback(self._on_nominal)

    def _start_pending(self, fut, target: np.ndarray | None) -> None:
        self._pending, self._pending_target = fut, target
        self._pending_since = time.monotonic()

    def _on_nominal(self, fut) -> None:
        if fut is not self._pending:
            return
        self._pending = None
        values = [] if fut.result() is None else [_param_float(v) for v in fut.result().values]
        if len(values) != 2 or any(v is None or not np.isfinite(v) for v in values):
            self.get_logger().error(
                f'{self._sim_node} has no numeric parameters {self._damping_names} '
                f'(got {values}); component faults cannot be applied',
                throttle_duration_sec=5.0,
            )
        else:
            self._nominal = np.array(values, dtype=float)
            self.get_logger().info(
                f'nominal damping from {self._sim_node}: '
                f'B = [{values[0]:g}, {values[1]:g}] N*m*s/rad'
            )
            self._check_deferred()
        self._after_pending()

    def _check_deferred(self) -> None:
        """Check scheduled component additive faults now that B_nom is known; drop bad ones."""
        bad = []
        for f in self._faults.faults:
            if f.id in self._unchecked:
                try:
                    check_component_range(f.spec, self._nominal)
                except FaultError as err:
                    self.get_logger().error(f'scheduled fault {f.id} dropped: {err}')
                    bad.append(f.id)
        self._unchecked.clear()
        if bad:
            self._faults.remove(bad)
            self._publish_state()

    def _sync_damping(self, t: float) -> None:
        """Make the sim's damping what the component faults call for at stamp ``t``."""
        if self._pending is not None:  # one request at a time; look again when it is answered
            self._resync = True
            if self._hold_from is None and self._faults.has_target('component'):
                self._hold_from = t
            return
        if self._nominal is None:
            if self._get_cli.service_is_ready():
                self._request_nominal()
                self._hold_from = t if self._hold_from is None else min(self._hold_from, t)
                self._resync = True
            else:
                self.get_logger().warning(
                    f'component fault pending but {self._sim_node}/get_parameters '
                    'is not reachable',
                    throttle_duration_sec=2.0,
                )
            return
        desired = self._faults.damping(t, self._nominal)
        current = self._nominal if self._applied is None else self._applied
        if np.array_equal(desired, current):
            self._failed = None
            return
        if self._failed is not None and np.array_equal(desired, self._failed):
            return
        if not self._set_cli.service_is_ready():
            self.get_logger().warning(
                f'cannot set damping: {self._sim_node}/set_parameters is not reachable',
                throttle_duration_sec=2.0,
            )
            return
        request = SetParameters.Request()
        for name, value in zip(self._damping_names, desired):
            request.parameters.append(
                ParameterMsg(
                    name=name,
                    value=ParameterValue(
                        type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
                    ),
                )
            )
        fut = self._set_cli.call_async(request)
        self._start_pending(fut, desired)
        self._hold_from = t if self._hold_from is None else min(self._hold_from, t)
        fut.add_done_callback(self._on_set)

    def _on_set(self, fut) -> None:
        if fut is not self._pending:
            return
        self._pending = None
        target = self._pending_target
        result = fut.result()
        reasons = [] if result is None else [r.reason for r in result.results if not r.successful]
        if result is None or reasons or len(result.results) != 2:
            self._failed = target
            self.get_logger().error(
                f'{self._sim_node} refused damping {target.tolist()}: {reasons}'
            )
        else:
            self._applied = None if np.array_equal(target, self._nominal) else target
            self._failed = None
            self.get_logger().info(
                f'damping on {self._sim_node}: B = [{target[0]:g}, {target[1]:g}] N*m*s/rad'
            )
        self._after_pending()

    def _after_pending(self) -> None:
        if self._resync:
            self._resync = False
            if self._now() is not None:
                self._sync_damping(self._now())
        if self._pending is None:
            self._flush_held()

    def _check_hold_timeout(self) -> None:
        if self._pending is None or self._hold_timeout <= 0.0:
            if self._pending is None and self._held:
                self._flush_held()
            return
        if time.monotonic() - self._pending_since > self._hold_timeout:
            self.get_logger().error(
                f'{self._sim_node} did not answer a parameter request '
                f'within {self._hold_timeout:g} s;'
                f' relaying {len(self._held)} held command(s)',
                throttle_duration_sec=2.0,
            )
            for cli in (self._get_cli, self._set_cli):
                try:
                    cli.remove_pending_request(self._pending)
                except (KeyError, ValueError, AttributeError):
                    pass
            self._pending = None
            self._resync = False
            self._flush_held()

    def close(self) -> None:
        """Best effort at shutdown: restore the sim's nominal damping if a fault changed it."""
        if self._applied is None or self._nominal is None or not self.context.ok():
            return
        try:
            request = SetParameters.Request()
            for name, value in zip(self._damping_names, self._nominal):
                request.parameters.append(
                    ParameterMsg(
                        name=name,
                        value=ParameterValue(
                            type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
                        ),
                    )
                )
            fut = self._set_cli.call_async(request)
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
