"""heli_smc_controller's parameters, pure (no rclpy): what each one is, the cross-parameter
check, and what a live change rebuilds.

:mod:`.controller_node` declares :data:`CONTROLLER_SPECS`, the realtime scheduling parameters of
:mod:`heli_common.runtime.node_main` and :data:`MODEL_SPECS`, in that order (defaults:
``config/controller.yaml``); :func:`check` refuses a change that would not build,
:func:`reconfigure` applies an accepted one to the running :class:`~.core.ControllerCore` (and
the node's :class:`~.watch.MeasurementWatch` and :class:`~.fdi_mode.FdiMode`).
"""

from __future__ import annotations

from typing import Any, Mapping, NamedTuple

from heli_common.contract.params import ParamSpec
from heli_model.model import PARAM_DOC
from heli_smc_controller.core import (
    ControllerCore,
    build_differentiator,
    build_law,
    build_nominal,
    build_reference,
)
from heli_smc_controller.differentiator import DIFFERENTIATORS
from heli_smc_controller.fdi_mode import FDI_MODES, FdiMode
from heli_smc_controller.laws import LAWS
from heli_smc_controller.reference import PROFILES
from heli_smc_controller.watch import MeasurementWatch

__all__ = [
    'CONTROLLER_SPECS',
    'LAW_PREFIXES',
    'MODEL_SPECS',
    'Reconfigured',
    'check',
    'gap',
    'reconfigure',
    'watchdog_period',
]

_PAIR = ' [pitch, yaw]'

#: The node's own parameters; the node adds the realtime scheduling ones
#: (heli_common.runtime.node_main) and then :data:`MODEL_SPECS`.
CONTROLLER_SPECS: list[ParamSpec] = [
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
]

#: The nominal model of the equivalent control (same names as heli_sim_node's ``model.*``).
MODEL_SPECS: list[ParamSpec] = [
    ParamSpec('model.' + name, 'nominal ' + doc) for name, doc in PARAM_DOC.items()
]

#: Prefixes of the gains of the laws: a change of one rebuilds the running law, keeping its state.
LAW_PREFIXES = (
    'surface.',
    'reaching_law.',
    'paper_super_twisting.',
    'super_twisting.',
    'boundary_layer.',
    'pid.',
)


def gap(values: Mapping[str, Any]) -> float:
    """``control.period`` x ``stale.periods``, s: the silence before motors off, and the stamp
    gap that re-initialises the controller."""
    return float(values['control.period']) * float(values['stale.periods'])


def watchdog_period(values: Mapping[str, Any]) -> float:
    """Ten checks per stale interval (not one per period: 200 callbacks/s for nothing), s."""
    return max(float(values['control.period']), gap(values) / 10.0)


def check(values: Mapping[str, Any]) -> str | None:
    """Cross-parameter and array checks of the values a change would leave (all of the node's
    own parameters): every law, the differentiator and the reference must build, so switching
    ``law`` later never fails. A reason to refuse, or None."""
    try:
        nominal = build_nominal(values)
        for law in LAWS:
            build_law(law, values, nominal)
        build_differentiator(values)
        build_reference(values)
    except (KeyError, ValueError, TypeError) as err:
        return str(err)
    return None


class Reconfigured(NamedTuple):
    """What :func:`reconfigure` did that the node must act on."""

    #: info lines to log
    log: list[str]
    #: ``control.period`` or ``stale.periods`` changed: the watchdog timer's period
    #: (:func:`watchdog_period`) must be renewed
    retime: bool


def reconfigure(
    core: ControllerCore,
    values: Mapping[str, Any],
    names: set[str],
    watch: MeasurementWatch | None = None,
    fdi: FdiMode | None = None,
) -> Reconfigured:
    """Apply an accepted live change of ``names`` (``values``: every parameter, new values in).

    * ``model.*``: new nominal model (core, the running law, ``fdi``'s damping base);
    * ``law``: the new law with its states reset;
    * a gain (:data:`LAW_PREFIXES`) or ``model.*``: the running law rebuilt, its integral
      states kept;
    * ``differentiator.*``: a new differentiator, initialised at the next sample;
    * ``reference.*``: a new reference profile, from the next sample;
    * ``control.period``, ``stale.periods``: the core's gap and the ``watch``.
    """
    log = []
    if any(n.startswith('model.') for n in names):
        core.nominal = build_nominal(values)
        if fdi is not None:
            fdi.set_nominal(core.nominal)
    if 'law' in names:
        core.replace_law(build_law(values['law'], values, core.nominal), keep_state=False)
        log.append(f'law -> {core.law_name} (law states reset)')
    elif any(n.startswith(LAW_PREFIXES) or n.startswith('model.') for n in names):
        core.replace_law(build_law(values['law'], values, core.nominal), keep_state=True)
    if any(n.startswith('differentiator.') for n in names):
        core.replace_differentiator(build_differentiator(values))
    if any(n.startswith('reference.') for n in names):
        core.reference = build_reference(values)
    retime = bool(names & {'control.period', 'stale.periods'})
    if retime:
        core.gap = gap(values)
        if watch is not None:
            watch.period_s, watch.gap_s = float(values['control.period']), core.gap
    return Reconfigured(log, retime)
