"""Closed loop on the pure plant model: the node's logic (:class:`~.core.ControllerCore`) against
:func:`heli_model.model.rk4_step`, sampled at ``dt`` with a zero-order hold. No rclpy.

Per sample ``k`` (``t_k = k·dt``), :class:`~.loop_step.LoopStep`: the plant-fault hook
(parameters at ``t_k``), the encoder reading ``y_k = quantize(θ, ψ)`` (optional), the sensor-fault
hook, the controller's saturated command, the actuator-fault hook, the transport delay, the
plant's own saturation (what the sim applies), then ``substeps`` RK4 steps to ``t_{k+1}``. With
``delay = d`` the command computed from sample ``k`` reaches the plant at ``t_{k+d}`` (0 V before
the first one arrives).
Batches: ``x0`` of shape (..., 4) runs many loops at once if the law and
plant parameters broadcast against it.

Example::

    from heli_sim_node.defaults import sim_defaults
    from heli_smc_controller.core import build_core, controller_defaults
    from heli_model.model import HeliParams
    plant = HeliParams.from_mapping(sim_defaults(), prefix='model.')
    core = build_core(controller_defaults())
    res = simulate(plant, core, t_end=5.0, counts_per_rev=(4096, 8192))
    res.x[-1]      # final state
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from heli_model.model import HeliParams
from heli_smc_controller.core import ControllerCore
from heli_smc_controller.loop_step import CallableFaults, LoopStep

__all__ = ['SimResult', 'simulate']


class SimResult(NamedTuple):
    """Time series, time on the first axis (``n`` samples at ``t_k = k dt``).

    Attributes:
        t: shape (n,), s.
        x: shape (n, ..., 4), true state at ``t_k`` (before the step).
        y: shape (n, ..., 2), measured angles the controller saw, rad.
        u: shape (n, ..., 2), voltages applied to the plant in ``[t_k, t_{k+1})``, V.
        u_cmd: shape (n, ..., 2), the controller's (saturated) command, V.
        u_raw: shape (n, ..., 2), the law's raw voltages, V.
        r: shape (n, 2), reference, rad.
        y_dot: shape (n, ..., 2), rate estimates, rad/s.
        s: shape (n, ..., 2), sliding variable, rad/s.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_cmd: np.ndarray
    u_raw: np.ndarray
    r: np.ndarray
    y_dot: np.ndarray
    s: np.ndarray


def simulate(
    plant: HeliParams,
    controller: ControllerCore,
    t_end: float,
    dt: float = 0.005,
    substeps: int = 4,
    *,
    x0=None,
    counts_per_rev=None,
    sensor_fault: Callable | None = None,
    actuator_fault: Callable | None = None,
    plant_fault: Callable | None = None,
    disturbance: Callable | None = None,
    delay: int = 0,
) -> SimResult:
    """Run the closed loop from ``x0`` (default: rest at the origin) for ``t_end`` seconds.

    Args:
        plant: true plant parameters (e.g. sim.yaml's ``model.*``).
        controller: the controller (reset here before the run).
        t_end: duration, s; ``round(t_end/dt)`` samples.
        dt: sample period, s (the paper's 0.005).
        substeps: RK4 steps per sample.
        x0: initial state, shape (..., 4).
        counts_per_rev: encoder resolution [pitch, yaw] (quantisation), None for exact angles.
        sensor_fault: ``f(t, y) -> y`` on the encoder reading.
        actuator_fault: ``f(t, u) -> u`` on the command.
        plant_fault: ``f(t, plant) -> HeliParams`` (e.g. halved damping after 25 s).
        disturbance: ``f(t) -> w``, external torques [w_θ, w_ψ], N·m.
        delay: transport delay of the command, whole sample periods (>= 0).
    """
    if int(delay) != delay or delay < 0:
        msg = f'delay must be a whole number of periods >= 0, got {delay}'
        raise ValueError(msg)
    n = int(round(t_end / dt))
    x = np.zeros(4) if x0 is None else np.array(x0, dtype=float)
    step = LoopStep(
        plant,
        controller,
        dt=dt,
        substeps=substeps,
        counts_per_rev=counts_per_rev,
        faults=CallableFaults(sensor_fault, actuator_fault, plant_fault),
        delay=int(delay),
        disturbance=disturbance,
    )
    ts = np.arange(n) * dt
    xs, ys, us, ucs, urs, rs, yds, ss = ([] for _ in range(8))
    for k in range(n):
        smp = step.sample(k, float(ts[k]), x)
        out = smp.control
        xs.append(x)
        ys.append(smp.y)
        us.append(smp.u)
        ucs.append(out.u)
        urs.append(out.u_raw)
        rs.append(np.array(out.r[(0,) * (out.r.ndim - 1)]))
        yds.append(out.y_dot)
        ss.append(out.s)
        x = step.advance(x, smp)
    return SimResult(
        ts,
        np.array(xs),
        np.array(ys),
        np.array(us),
        np.array(ucs),
        np.array(urs),
        np.array(rs),
        np.array(yds),
        np.array(ss),
    )
