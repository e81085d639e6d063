"""heli_fault_injector's parameters, pure (no rclpy): what each one is (defaults in
config/injector.yaml).

:mod:`.injector_node` declares :data:`INJECTOR_SPECS`, then the realtime scheduling parameters
of :mod:`heli_common.runtime.node_main`, then ``schedule`` (:data:`SCHEDULE_DOC`; a string
array, declared apart because an empty list has no type).
"""

from __future__ import annotations

from heli_common.contract.params import ParamSpec

__all__ = ['INJECTOR_SPECS', 'SCHEDULE_DOC', 'DESCRIPTION']

INJECTOR_SPECS = [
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
]

SCHEDULE_DOC = (
    'faults scheduled at start, list of strings "TARGET MODEL PITCH YAW START '
    '[DURATION [SEED]]" or YAML mappings (see config/schedule_example.yaml)'
)

#: ``heli_fault_injector --help``
DESCRIPTION = (
    'Fault-injecting relay between heli_sim_node and the controller: sensor faults on '
    '/heli/joint_states -> /heli/measured_joint_states, actuator faults on '
    "/heli/voltage_cmd -> /heli/motor_voltages, component faults on the sim's damping "
    'parameters. Services /heli/fault_injector/inject and /heli/fault_injector/clear; '
    'state on /heli/fault_state.'
)
