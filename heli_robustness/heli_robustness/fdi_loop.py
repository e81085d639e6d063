"""Closed loop with FDI and (optionally) compensation on the pure core (no rclpy).

The same pieces the node graph runs, without ROS: the plant model
(:func:`heli_model.model.rk4_step`, the sim's RK4 with zero-order hold), the encoders
(:func:`~heli_model.model.quantize`), the injector's fault models
(:class:`heli_fault_injector.faults.FaultSet`), the IMU (:class:`heli_model.imu.ImuModel`), the
controller (:class:`heli_smc_controller.core.ControllerCore`), the FDI and the compensation.

Per sample ``k`` (``t_k = k dt``), the graph's lockstep order of
:class:`heli_smc_controller.loop_step.LoopStep` with the FDI as its observer: the damping of
component faults, encoder reading, sensor faults (the injector), IMU reading, FDI update (with the
command of sample ``k−1``), in active mode the compensation of the measurement and of the law's
nominal damping, controller, compensation of the command, actuator faults, the plant's
saturation, RK4 to ``t_{k+1}``.
Batches: ``x0`` of shape (B, 4) runs B loops (fault-free batches for the false-alarm runs;
fault models act on shape (2,) so faulted runs are single).
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, NamedTuple

import numpy as np

from heli_common.contract.params import package_defaults
from heli_fault_injector.faults import FaultSet, FaultSpec
from heli_fdi.compensation import compensate_command, compensate_measurement, compensated_damping
from heli_fdi.fdi import FdiConfig, FdiCore
from heli_model.imu import ImuModel, ImuParams
from heli_model.model import HeliParams, dynamics, saturate
from heli_robustness.loop_faults import RunFaults
from heli_sim_node.defaults import sim_defaults
from heli_smc_controller.core import build_core, controller_defaults
from heli_smc_controller.loop_step import LoopStep

__all__ = ['LoopResult', 'run_loop', 'fdi_defaults', 'imu_defaults', 'build_fdi', 'build_imu']

FDI_NODE = 'heli_fdi_node'


def fdi_defaults() -> dict[str, Any]:
    """Flattened defaults of ``config/fdi.yaml``."""
    return package_defaults('heli_fdi', 'fdi.yaml', FDI_NODE)


def imu_defaults() -> dict[str, Any]:
    """Flattened defaults of the sim's ``imu.*`` (heli_sim_node ``config/sim.yaml``)."""
    return package_defaults('heli_sim_node', 'sim.yaml', 'heli_sim_node')


def build_fdi(values: Mapping[str, Any] | None = None, shape: tuple[int, ...] = ()) -> FdiCore:
    """An :class:`FdiCore` from flattened ``fdi.*`` and ``model.*`` parameters (default:
    fdi.yaml)."""
    v = fdi_defaults() if values is None else values
    return FdiCore(FdiConfig.from_mapping(v), HeliParams.from_mapping(v, prefix='model.'), shape)


def build_imu(values: Mapping[str, Any] | None = None, **over: Any) -> ImuModel:
    """An :class:`ImuModel` from ``imu.*`` (default: sim.yaml's), with keyword overrides
    (``seed=3``)."""
    v = dict(imu_defaults() if values is None else values)
    for k, val in over.items():
        v['imu.' + k] = val
    return ImuModel(ImuParams.from_mapping(v))


class LoopResult(NamedTuple):
    """Time series, time first (``n`` samples).

    Attributes:
        t: (n,) s. x: (n, ..., 4) true state. y: (n, ..., 2) measured angles (after faults).
        u: (n, ..., 2) applied voltages. r: (n, 2) reference. alarm: (n, ...) bool.
        detected, isolated: (n, ...) bool. location, model: (n, ...) int. axes: (n, ..., 2) bool.
        bias, loss, damping_delta: (n, ..., 2) estimates. statistic: (n, ..., 6) |m_c|/σ_c.
        t_detect: (...) s (NaN: never).
        final: the last :class:`~heli_fdi.fdi.FdiOutput`.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    r: np.ndarray
    alarm: np.ndarray
    detected: np.ndarray
    isolated: np.ndarray
    location: np.ndarray
    model: np.ndarray
    axes: np.ndarray
    bias: np.ndarray
    loss: np.ndarray
    damping_delta: np.ndarray
    statistic: np.ndarray
    t_detect: np.ndarray
    final: Any


_FDI_SERIES = (
    'alarm',
    'detected',
    'isolated',
    'location',
    'model',
    'axes',
    'bias',
    'loss',
    'damping_delta',
    'statistic',
)


class _FdiObserver:
    """The FDI between the injector and the controller (an
    :class:`~heli_smc_controller.loop_step.Observer`):
    the IMU read at the true state, the detector updated with the command of the last sample, and
    in active mode the compensation of the measurement, the nominal damping and the command.

    Args:
        fdi, imu: the detector and the IMU (reset by the caller).
        core: the controller (its law's nominal damping is changed in active mode).
        v_max: ``[V_p, V_y]`` of the plant, V (the command compensation's limit).
        compensate: active mode.
        single: one run (the nominal damping is compensated for single runs only: the law
            holds one model).
    """

    def __init__(self, fdi: FdiCore, imu: ImuModel, core, v_max, compensate: bool, single: bool):
        self.fdi, self.imu, self.core, self.v_max = fdi, imu, core, v_max
        self.compensate, self.single = compensate, single
        self.nominal = core.nominal
        self.b_nom = np.array([float(self.nominal.b_p), float(self.nominal.b_y)])
        self.damping_now = self.b_nom
        self.u_prev = None
        self.out = None

    def measurement(self, t, x, y, plant, u_applied):
        acc = dynamics(plant, x, u_applied)[..., 2:] if self.imu.needs_acceleration else None
        sample = self.imu.measure(x, acc)
        self.out = self.fdi.update(t, y, sample.gyro, sample.accel, self.u_prev)
        if not self.compensate:
            return y
        b_new = compensated_damping(self.out, self.b_nom)
        if self.single and not np.array_equal(b_new, self.damping_now):
            self.damping_now = b_new
            self.core.law.nominal = self.nominal.replace(b_p=float(b_new[0]), b_y=float(b_new[1]))
        return compensate_measurement(self.out, y)

    def command(self, u):
        if self.compensate:
            u = saturate(self.nominal, compensate_command(self.out, u, self.v_max))
        self.u_prev = u
        return u


def run_loop(
    t_end: float,
    *,
    faults: Iterable[Mapping[str, Any] | FaultSpec] = (),
    compensate: bool = False,
    law: str | None = None,
    controller_values: Mapping[str, Any] | None = None,
    plant: HeliParams | None = None,
    fdi: FdiCore | None = None,
    imu: ImuModel | None = None,
    x0=None,
    dt: float = 0.005,
    substeps: int = 2,
    counts_per_rev=(4096, 8192),
    record_every: int = 1,
) -> LoopResult:
    """Run the closed loop with FDI for ``t_end`` seconds.

    Args:
        t_end: duration, s.
        faults: fault specs (mappings as in the scenario files, or FaultSpec).
        compensate: active mode (compensation on).
        law: controller law (default: controller.yaml's).
        controller_values: controller parameters (default: controller.yaml), e.g. with
            ``reference.profile: square``.
        plant: true plant (default: sim.yaml's model).
        fdi: the detector (default: :func:`build_fdi` with the batch shape of ``x0``).
        imu: the IMU (default: sim.yaml's imu.*).
        x0: initial state (..., 4); default rest at the origin.
        dt: sample period, s. substeps: RK4 steps per sample.
        counts_per_rev: encoder resolution (None: exact angles).
        record_every: keep every n-th sample of the series (long runs).
    """
    values = dict(controller_defaults() if controller_values is None else controller_values)
    core = build_core(values, law=law)
    if plant is None:
        plant = HeliParams.from_mapping(sim_defaults(), prefix='model.')
    x = np.zeros(4) if x0 is None else np.array(x0, dtype=float)
    shape = x.shape[:-1]
    fdi = build_fdi(shape=shape) if fdi is None else fdi
    imu = build_imu() if imu is None else imu
    v_max = np.array([float(plant.v_max_p), float(plant.v_max_y)])
    fs = FaultSet(v_max)
    specs = [f if isinstance(f, FaultSpec) else FaultSpec.create(**dict(f)) for f in faults]
    if specs and shape:
        msg = 'faulted runs are single loops (x0 of shape (4,))'
        raise ValueError(msg)
    plant_b = np.array([float(plant.b_p), float(plant.b_y)])
    for spec in specs:
        fs.add(spec, nominal_damping=plant_b)
    fdi.reset()
    imu.reset()
    observer = _FdiObserver(fdi, imu, core, v_max, compensate=compensate, single=shape == ())
    step = LoopStep(
        plant,
        core,
        dt=dt,
        substeps=substeps,
        counts_per_rev=counts_per_rev,
        faults=RunFaults(fs, plant_b) if specs else None,
        observer=observer,
    )
    n = int(round(t_end / dt))
    rec: dict[str, list] = {k: [] for k in LoopResult._fields if k not in ('t_detect', 'final')}
    for k in range(n):
        t = k * dt
        smp = step.sample(k, t, x)
        if k % record_every == 0:
            out = observer.out
            rec['t'].append(t)
            rec['x'].append(x)
            rec['y'].append(smp.y)
            rec['u'].append(smp.u)
            rec['r'].append(np.array(smp.control.r[(0,) * (smp.control.r.ndim - 1)]))
            for name in _FDI_SERIES:
                rec[name].append(getattr(out, name))
        x = step.advance(x, smp)
    out = observer.out
    arrays = {k: np.array(v) for k, v in rec.items()}
    return LoopResult(**arrays, t_detect=out.t_detect, final=out)
