"""heli_sim_node's parameters, pure (no rclpy): what each one is, the cross-parameter check,
and the plant made from them (:class:`heli_model.plant.Plant`, paper eqs 7–15).

:mod:`.sim_node` declares :data:`SIM_SPECS`, the realtime scheduling parameters of
:mod:`heli_common.runtime.node_main` and :data:`MODEL_SPECS`, in that order; :func:`check`
refuses a start-up value or a change, :func:`build_plant` and :func:`configure_plant` apply them.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from heli_common.contract.params import ParamSpec
from heli_model.imu import ImuParams
from heli_model.model import PARAM_DOC
from heli_model.plant import EndStops, Plant, plant_params

__all__ = ['SIM_SPECS', 'MODEL_SPECS', 'check', 'build_plant', 'configure_plant']

MODEL_SPECS = [
    ParamSpec(
        f'model.{name}', f'{doc}; live, must be > 0 (and <= 1e6, a sanity bound)', min=0.0, max=1e6
    )
    for name, doc in PARAM_DOC.items()
    if name not in ('b_p', 'b_y')
]

#: The node's own parameters (defaults in config/sim.yaml); the node adds the realtime
#: scheduling ones (heli_common.runtime.node_main) and then :data:`MODEL_SPECS`.
SIM_SPECS = [
    ParamSpec(
        'mode',
        'timing: realtime (wall-clock timer, zero-order hold) or lockstep '
        '(publish /clock, step when the command answering the latest sample arrives)',
        choices=('realtime', 'lockstep'),
        read_only=True,
    ),
    ParamSpec(
        'rate_hz',
        'sample and control rate, Hz (period T_s = 1/rate_hz)',
        min=1.0,
        max=10000.0,
        read_only=True,
    ),
    ParamSpec(
        'substeps', 'RK4 steps per sample period (integration step T_s/substeps)', min=1, max=1000
    ),
    ParamSpec(
        'encoder.counts_pitch', 'pitch encoder resolution, counts/rev', min=1, max=2**31 - 1
    ),
    ParamSpec('encoder.counts_yaw', 'yaw encoder resolution, counts/rev', min=1, max=2**31 - 1),
    ParamSpec('end_stops.enable', 'pitch end stops on (θ clipped, inelastic) or off'),
    ParamSpec(
        'end_stops.pitch_min',
        'lower pitch stop, rad (real rig rests at -0.7069)',
        min=-math.pi,
        max=math.pi,
    ),
    ParamSpec('end_stops.pitch_max', 'upper pitch stop, rad', min=-math.pi, max=math.pi),
    ParamSpec('initial_state', '[θ, ψ, θ̇, ψ̇] at t = 0, rad and rad/s', read_only=True),
    ParamSpec(
        'damping.pitch',
        'B_p, viscous damping about the pitch axis (eq 13), N·m·s/rad; live',
        min=0.0,
    ),
    ParamSpec(
        'damping.yaw', 'B_y, viscous damping about the yaw axis (eq 14), N·m·s/rad; live', min=0.0
    ),
    ParamSpec(
        'command_timeout',
        'seconds without motor voltages before safe_voltages apply '
        '(realtime: wall time; lockstep: consecutive lockstep timeouts x lockstep.timeout); '
        '0 = never',
        min=0.0,
    ),
    ParamSpec(
        'safe_voltages',
        '[V_m,p, V_m,y] applied on command timeout, V (default motors off); '
        'within the limits model.v_max_p, model.v_max_y',
    ),
    ParamSpec(
        'disturbance.max_torque',
        'largest |torque| per axis accepted on /heli/disturbance, '
        'N·m; larger ones are dropped like NaN (0 = no limit)',
        min=0.0,
    ),
    ParamSpec(
        'lockstep.timeout',
        'wall seconds to wait for the command answering the latest '
        'sample before stepping with the held command',
        min=0.001,
        max=3600.0,
    ),
    ParamSpec(
        'lockstep.min_subscribers',
        'lockstep: publish the first sample only once '
        '/heli/joint_states and /heli/ground_truth each have this many subscribers '
        '(heli_experiment: the recorder must not miss sample 0)',
        min=0,
        max=1000,
    ),
    ParamSpec('stop_time', 'plant time at which stepping stops, s; 0 = never', min=0.0),
    ParamSpec('exit_at_stop', 'exit with code 0 when stop_time is reached'),
    ParamSpec(
        'paused',
        'hold the plant (no stepping; lockstep publishes nothing) until set to '
        'false; heli_experiment starts the sim paused and unpauses it once the graph is up',
    ),
    ParamSpec(
        'imu.enable',
        'publish the body IMU on /heli/imu_raw each sample (sensor_msgs/Imu)',
        read_only=True,
    ),
    ParamSpec(
        'imu.gyro_noise', 'gyro white-noise std per sample [x, y, z], rad/s, >= 0', read_only=True
    ),
    ParamSpec(
        'imu.accel_noise',
        'accelerometer white-noise std per sample [x, y, z], m/s², >= 0',
        read_only=True,
    ),
    ParamSpec('imu.gyro_bias', 'gyro constant bias [x, y, z], rad/s', read_only=True),
    ParamSpec('imu.accel_bias', 'accelerometer constant bias [x, y, z], m/s²', read_only=True),
    ParamSpec(
        'imu.lever_arm', 'IMU position from the pivot, body FRD [x, y, z], m', read_only=True
    ),
    ParamSpec(
        'imu.centripetal',
        'add the tangential and centripetal terms of the lever arm',
        read_only=True,
    ),
    ParamSpec('imu.g', 'gravity the accelerometer reads, m/s²', min=1e-6, read_only=True),
    ParamSpec('imu.seed', 'IMU noise generator seed', min=0, max=2**32 - 1, read_only=True),
]


def _finite_list(value: Any, n: int) -> bool:
    return (
        isinstance(value, (list, tuple))
        and len(value) == n
        and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)
    )


def check(cand: Mapping[str, Any]) -> str | None:
    """Cross-parameter validation of the values a change would leave (all of the node's own
    parameters); a reason to refuse, or None."""
    if not _finite_list(cand['initial_state'], 4):
        return f'initial_state must be 4 finite numbers [θ, ψ, θ̇, ψ̇], got {cand["initial_state"]}'
    if not _finite_list(cand['safe_voltages'], 2):
        return (
            f'safe_voltages must be 2 finite numbers [V_m,p, V_m,y], got {cand["safe_voltages"]}'
        )
    v_lim = (cand['model.v_max_p'], cand['model.v_max_y'])
    if any(abs(v) > lim for v, lim in zip(cand['safe_voltages'], v_lim)):
        return (
            f'safe_voltages {list(cand["safe_voltages"])} V exceed the limits '
            f'[{v_lim[0]:g}, {v_lim[1]:g}] V (model.v_max_p, model.v_max_y)'
        )
    # RK4 on the damping mode x' = -(B/J) x is stable for h*B/J < 2.78: keep a margin
    h = 1.0 / (float(cand['rate_hz']) * int(cand['substeps']))
    for axis, j_name in (('pitch', 'model.j_eq_p'), ('yaw', 'model.j_eq_y')):
        stiff = h * float(cand[f'damping.{axis}']) / float(cand[j_name])
        if stiff > 2.5:
            return (
                f'damping.{axis} = {cand[f"damping.{axis}"]:g} N·m·s/rad with {j_name} = '
                f'{cand[j_name]:g} kg·m² and an RK4 step of {h:g} s is beyond the '
                f"integrator's stability (h·B/J = {stiff:.3g} > 2.5); raise substeps"
            )
    if cand['end_stops.pitch_min'] >= cand['end_stops.pitch_max']:
        return (
            f'end_stops.pitch_min = {cand["end_stops.pitch_min"]} must be below '
            f'end_stops.pitch_max = {cand["end_stops.pitch_max"]}'
        )
    try:
        plant_params(cand)
    except (KeyError, ValueError) as err:
        return f'model parameters refused: {err}'
    try:
        ImuParams.from_mapping(cand)
    except (KeyError, ValueError, TypeError) as err:
        return f'IMU parameters refused: {err}'
    return None


def _counts(v: Mapping[str, Any]) -> tuple[int, int]:
    return int(v['encoder.counts_pitch']), int(v['encoder.counts_yaw'])


def _end_stops(v: Mapping[str, Any]) -> EndStops | None:
    if not v['end_stops.enable']:
        return None
    return EndStops(float(v['end_stops.pitch_min']), float(v['end_stops.pitch_max']))


def build_plant(v: Mapping[str, Any]) -> Plant:
    """The plant the node steps, from its (checked) parameters."""
    return Plant(
        plant_params(v),
        rate_hz=v['rate_hz'],
        substeps=v['substeps'],
        x0=v['initial_state'],
        counts_per_rev=_counts(v),
        end_stops=_end_stops(v),
    )


def configure_plant(plant: Plant, v: Mapping[str, Any]) -> None:
    """Apply the live parameters to a running plant (from its next step on)."""
    plant.set_params(plant_params(v))
    plant.set_substeps(v['substeps'])
    plant.set_counts(_counts(v))
    plant.end_stops = _end_stops(v)
