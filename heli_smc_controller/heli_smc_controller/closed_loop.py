"""Closed loop on the pure plant model: the node's logic (:class:`~.core.ControllerCore`) against
:func:`heli_model.model.rk4_step`, sampled at ``dt`` with a zero-order hold. No rclpy.

Per sample ``k`` (``t_k = k·dt``): the encoder reading ``y_k = quantize(θ, ψ)`` (optional),
the sensor-fault hook, the controller's saturated command, the actuator-fault hook, the plant's own
saturation (what the sim applies), the plant-fault hook (parameters at ``t_k``), then ``substeps``
RK4 steps to ``t_{k+1}``. With ``delay = d`` the command computed from sample ``k`` reaches the
plant at ``t_{k+d}`` (a transport delay of ``d`` periods; 0 V before the first one arrives).
Batches: ``x0`` of shape (..., 4) runs many loops at once if the law and
plant parameters broadcast against it.

Example::

    from heli_sim_node.defaults import sim_defaults
    from heli_smc_controller.core import build_core, controller_defaults
    from heli_model.model import HeliParams
    plant = HeliParams.from_mapping(sim_defaults(), prefix='model.')
    res = simulate(plant, build_core(controller_defaults()), t_end=5.0, counts_per_rev=(4096, 8192))
    res.x[-1]      # final state
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from heli_model.model import HeliParams, quantize, rk4_step, saturate
from heli_smc_controller.core import ControllerCore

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
    controller.reset()
    ts = np.arange(n) * dt
    xs, ys, us, ucs, urs, rs, yds, ss = ([] for _ in range(8))
    in_flight: list[np.ndarray] = []
    for k in range(n):
        t = float(ts[k])
        y = x[..., :2]
        if counts_per_rev is not None:
            y = quantize(y, counts_per_rev)
        if sensor_fault is not None:
            y = sensor_fault(t, y)
        out = controller.update(t, y)
        u = out.u if actuator_fault is None else actuator_fault(t, out.u)
        if delay:
            in_flight.append(u)
            u = in_flight.pop(0) if len(in_flight) > delay else np.zeros_like(u)
        p = plant if plant_fault is None else plant_fault(t, plant)
        u = saturate(p, u)
        w = None if disturbance is None else disturbance(t)
        xs.append(x)
        ys.append(y)
        us.append(u)
        ucs.append(out.u)
        urs.append(out.u_raw)
        rs.append(np.array(out.r[(0,) * (out.r.ndim - 1)]))
        yds.append(out.y_dot)
        ss.append(out.s)
        x = rk4_step(p, x, u, dt, w=w, substeps=substeps)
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
