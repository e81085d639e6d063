"""ROS 2 node ``heli_fdi_node``: fault detection and isolation (thin adapter around :mod:`.fdi`).

Subscribes (names are parameters ``topics.*``):

* ``/heli/measured_joint_states`` (sensor_msgs/JointState): the angles the controller sees;
* ``/heli/imu`` (sensor_msgs/Imu): the body IMU (:mod:`heli_model.imu`; the sim publishes
  ``/heli/imu_raw``, the injector relays it here with the IMU faults). The controller runs the
  same core in the loop with ``fdi.mode`` monitor/active (deterministic in lockstep); this node is
  the standalone monitor (heli_experiment starts it for a case with a ``heli_fdi_node:`` key);
* ``/heli/voltage_cmd`` (heli_interfaces/MotorVoltages): the command answering each measurement;
* ``/heli/controller_state`` (heli_interfaces/ControllerState): its ``command`` is used when a
  voltage_cmd is missing for a stamp.

Samples are processed in stamp order when the joint state and the IMU reading of one stamp are
both in; the command used over ``[t_{k−1}, t_k)`` is the one stamped ``t_{k−1}`` (the lockstep
answer), held from before if it never came (counted). Everything is evaluated at the message
stamps, never the wall clock, so lockstep runs are deterministic.

Publishes ``/heli/fdi_state`` (heli_interfaces/msg/FdiState, :mod:`heli_fdi.fdi_msg`, stamped
with the measurement's stamp) once per processed sample.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from sensor_msgs.msg import Imu, JointState

from heli_common.contract import graph
from heli_common.contract.errors import MalformedMessage
from heli_common.contract.params import ParamSpec, package_defaults
from heli_common.runtime.node_main import HeliNode, declare_described, run_node
from heli_common.runtime.qos import EVENTS
from heli_common.wire.conversions import joint_state_arrays, stamp_to_ns
from heli_common.wire.imu_msg import imu_arrays
from heli_fdi.fdi import CHANNELS, FdiConfig, FdiCore
from heli_fdi.fdi_msg import fdi_state_message
from heli_fdi.pairing import CommandedPairs
from heli_interfaces.msg import ControllerState, FdiState, MotorVoltages
from heli_model.model import PARAM_DOC, HeliParams

__all__ = ['FdiNode', 'SPECS', 'main']

NODE_NAME = graph.FDI_NODE

_FDI_DOC = {
    'rate_hz': 'sample rate, Hz (one test per channel per sample)',
    'complementary_tau': 'pitch complementary filter time constant, s',
    'yaw_reference_tau': 'slow reference of the yaw residual, s',
    'rate_filter_tau': 'low-pass of the rate residual, s',
    'observer_gain': 'momentum observer bandwidth K_O, 1/s',
    'window': 'moving-mean window of the test, s',
    'false_alarms_per_hour': 'false-alarm budget of the union bound, 1/h',
    'sigma_margin': 'factor on the calibrated sigmas (>= 1 more conservative)',
    'arm_time': 'time after the first sample before alarms, s',
    'isolation_window': 'time after the first alarm collecting fired channels, s',
    'estimate_tau': 'forgetting time of the actuator/component regression, s',
    'estimate_min_time': 'time after detection before actuator/component estimates apply, s',
    'bias_tau': 'low-pass of the sensor residual (bias estimate), s',
    'tie_tolerance': 'relative RSS difference under which hypotheses tie',
    'min_loss': 'smallest actuator loss reported as a faulty axis',
    'min_damping': 'smallest damping change reported as a faulty axis, N·m·s/rad',
    'max_loss': 'largest loss the compensation uses (< 1)',
}

SPECS = [
    *(ParamSpec(f'fdi.{k}', d, min=0.0, read_only=True) for k, d in _FDI_DOC.items()),
    *(
        ParamSpec(
            f'fdi.sigma.{c}',
            f'fault-free std of the window mean of {c} (rad, rad/s or N·m)',
            min=0.0,
            read_only=True,
        )
        for c in CHANNELS
    ),
    ParamSpec('topics.measured', 'measured joint states topic', read_only=True),
    ParamSpec('topics.imu', 'IMU topic (sensor_msgs/Imu)', read_only=True),
    ParamSpec('topics.command', 'controller command topic (MotorVoltages)', read_only=True),
    ParamSpec('topics.controller_state', 'controller state topic', read_only=True),
    ParamSpec('topics.state', 'FDI state output topic (heli_interfaces/FdiState)', read_only=True),
    ParamSpec(
        'sync.max_pending',
        'samples kept while waiting for the matching IMU/command',
        min=1,
        max=100000,
        read_only=True,
    ),
    *(
        ParamSpec(f'model.{k}', f'nominal {d}', min=0.0, read_only=True)
        for k, d in PARAM_DOC.items()
    ),
]


class FdiNode(HeliNode):
    """The FDI node; see the module docstring and docs/fdi.md."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        defaults = package_defaults('heli_fdi', 'fdi.yaml', NODE_NAME)
        self._values = declare_described(self, SPECS, defaults)
        v = self._values
        self.core = FdiCore(FdiConfig.from_mapping(v), HeliParams.from_mapping(v, prefix='model.'))
        self._max_pending = int(v['sync.max_pending'])
        self._sync = CommandedPairs(self._max_pending)
        self.processed = 0
        self.dropped_messages = 0
        self._pub = self.create_publisher(FdiState, v['topics.state'], EVENTS)
        self.create_subscription(JointState, v['topics.measured'], self._on_measured, EVENTS)
        self.create_subscription(Imu, v['topics.imu'], self._on_imu, EVENTS)
        self.create_subscription(MotorVoltages, v['topics.command'], self._on_command, EVENTS)
        self.create_subscription(
            ControllerState, v['topics.controller_state'], self._on_controller_state, EVENTS
        )
        self.get_logger().info(
            f'FDI on {v["topics.measured"]} + {v["topics.imu"]} + {v["topics.command"]} -> '
            f'{v["topics.state"]}; threshold h = {self.core.h:.3f} '
            f'({v["fdi.false_alarms_per_hour"]:g} false alarms/h bound)'
        )
        self.ready()  # parameter services last: a node that answers is complete

    # -- inputs -------------------------------------------------------------------------------
    def _drop(self, what: str, err: Exception | str) -> None:
        self.dropped_messages += 1
        self.get_logger().warning(f'dropped {what}: {err}', throttle_duration_sec=1.0)

    def _on_measured(self, msg: JointState) -> None:
        try:
            pos, _ = joint_state_arrays(msg)
        except MalformedMessage as err:
            self._drop('joint state', err)
            return
        self._sync.pairs.add_key(stamp_to_ns(msg.header.stamp), pos)
        self._process()

    def _on_imu(self, msg: Imu) -> None:
        try:
            sample = imu_arrays(msg)
        except MalformedMessage as err:
            self._drop('IMU reading', err)
            return
        self._sync.pairs.add_partner(stamp_to_ns(msg.header.stamp), sample)
        self._process()

    def _on_command(self, msg: MotorVoltages) -> None:
        u = np.array([msg.pitch, msg.yaw], dtype=float)
        if not np.all(np.isfinite(u)):
            self._drop('command', f'non-finite {u.tolist()}')
            return
        self._sync.add_command(stamp_to_ns(msg.header.stamp), u)
        self._process()

    def _on_controller_state(self, msg: ControllerState) -> None:
        u = np.array(list(msg.command), dtype=float)
        if u.shape != (2,) or not np.all(np.isfinite(u)):
            self._drop('controller state', f'bad command {u.tolist()}')
            return
        self._sync.add_command(stamp_to_ns(msg.header.stamp), u, fallback=True)

    # -- processing ---------------------------------------------------------------------------
    def _process(self) -> None:
        """Process what :class:`heli_fdi.pairing.CommandedPairs` releases, in stamp order."""
        while (item := self._sync.next()) is not None:
            pair, u, held = item
            if pair.reset:  # a restarted sim
                self.get_logger().warning('stamps jumped back; FDI reset')
                self.core.reset()
            if held:
                self.get_logger().warning(
                    'no command for the previous sample; holding the last one',
                    throttle_duration_sec=1.0,
                )
            self._step(pair.stamp, pair.key, pair.partner, u)

    @property
    def held_commands(self) -> int:
        return self._sync.held

    def _step(self, stamp: int, y: np.ndarray, imu, u) -> None:
        try:
            out = self.core.update(stamp * 1e-9, y, imu.gyro, imu.accel, u)
        except ValueError as err:
            self._drop('sample', err)
            return
        self._sync.done(stamp, u)
        self.processed += 1
        msg = fdi_state_message(out, stamp)
        self._pub.publish(msg)
        if msg.detected and self.core.k > 0 and msg.detect_time == msg.header.stamp:
            self.get_logger().warning(f'fault detected at t = {stamp * 1e-9:.3f} s')

    def close(self) -> None:
        print(
            f'heli_fdi_node: {self.processed} samples processed, {self.held_commands} held '
            f'commands, {self.dropped_messages} dropped messages',
            file=sys.stderr,
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    """Console script ``heli_fdi_node``."""
    return run_node(
        FdiNode,
        argv,
        description='Fault detection and isolation for the 2-DOF '
        'helicopter: residuals from the nominal model and the IMU, windowed test, '
        'isolation and estimation; publishes /heli/fdi_state (FdiState).',
        specs=SPECS,
        epilog='see docs/fdi.md',
    )


if __name__ == '__main__':
    sys.exit(main())
