"""One closed-loop sample on the pure core, in the graph's lockstep order (SPEC §2). No rclpy.

Every pure loop of the suite steps this: :func:`heli_smc_controller.closed_loop.simulate`,
the FDI loop (:mod:`heli_robustness.fdi_loop`) and the Monte-Carlo batch
(:mod:`heli_robustness.batch`). Per sample ``k`` at ``t_k``:

1. the plant's parameters for the step that starts at ``t_k`` (component faults, eqs 49–50:
   the damping the injector sets on the sim);
2. the encoder reading ``y_k = quantize([θ, ψ])`` (the sim), then the sensor faults (the injector,
   eq 17); a dropped sample holds the last reading;
3. optionally an observer (the FDI and its compensation) turns ``y_k`` into what the controller
   reads;
4. the controller (:class:`~.core.ControllerCore`: differentiator, reference, law, saturation to
   the nominal limits), and the observer's correction of its command;
5. the actuator faults (the injector, eq 18), the transport delay of the command, the plant's own
   saturation (the sim);
6. ``substeps`` RK4 steps of eqs 7–15 to ``t_{k+1}`` with the voltage held
   (:meth:`LoopStep.advance`).

The state's layout is the integrator's: :class:`RK4` for ``x`` of shape (..., 4) (a new array per
step), :class:`RowsRK4` for the rows ``(4, B)`` of a large batch, advanced in place.
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple, Protocol

import numpy as np

from heli_model.model import BatchRK4, HeliParams, quantize, rk4_step, saturate

__all__ = [
    'Faults',
    'CallableFaults',
    'Observer',
    'TransportDelay',
    'RK4',
    'RowsRK4',
    'Sample',
    'LoopStep',
]


class Faults(Protocol):
    """What the injector does to one sample (the fault models of :mod:`heli_fault_injector`)."""

    def measure(self, t: float, y: np.ndarray) -> np.ndarray | None:
        """Measured angles after the sensor faults; None: the sample is dropped."""

    def actuate(self, t: float, u: np.ndarray) -> np.ndarray:
        """Voltages after the actuator faults."""

    def plant(self, t: float, plant: HeliParams) -> HeliParams:
        """The plant's parameters for the step that starts at ``t`` (component faults)."""


class CallableFaults:
    """:class:`Faults` from three optional functions (None: that fault class is absent).

    Args:
        sensor: ``f(t, y) -> y``. actuator: ``f(t, u) -> u``. plant: ``f(t, plant) -> HeliParams``.
    """

    def __init__(
        self,
        sensor: Callable | None = None,
        actuator: Callable | None = None,
        plant: Callable | None = None,
    ) -> None:
        self._sensor, self._actuator, self._plant = sensor, actuator, plant

    def measure(self, t, y):
        return y if self._sensor is None else self._sensor(t, y)

    def actuate(self, t, u):
        return u if self._actuator is None else self._actuator(t, u)

    def plant(self, t, plant):
        return plant if self._plant is None else self._plant(t, plant)


class Observer(Protocol):
    """Sits between the measurement and the controller (the FDI with its compensation)."""

    def measurement(self, t: float, x, y: np.ndarray, plant: HeliParams, u_applied) -> np.ndarray:
        """What the controller reads at ``t``; ``u_applied``: the voltage of the last step."""

    def command(self, u: np.ndarray) -> np.ndarray:
        """The command sent, from the controller's ``u``."""


class TransportDelay:
    """The command computed at sample ``k`` reaches the plant at ``k + d``; 0 V before the first.

    A ring of the last ``max(d) + 1`` commands.

    Args:
        d: samples, an integer >= 0, or one per run, shape (B,).
        shape: shape of a command, (..., 2) ((B, 2) when ``d`` has shape (B,)).
    """

    def __init__(self, d, shape: tuple[int, ...]) -> None:
        d = np.asarray(d, dtype=np.int64)
        if np.any(d < 0):
            msg = f'a transport delay is >= 0 samples, got {d.min()}'
            raise ValueError(msg)
        self.slots = int(d.max()) + 1
        self.ring = np.zeros((self.slots, *shape))
        self.d = d
        self.same = bool(np.all(d == d.flat[0]))
        self.rows = np.arange(d.size)

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        """Store the command of sample ``k``; return the one computed at ``k − d`` (0 before).

        The result is a view of the ring: use it before the next call.
        """
        self.ring[k % self.slots] = u
        if self.same:
            return self.ring[(k - int(self.d.flat[0])) % self.slots]
        return self.ring[(k - self.d) % self.slots, self.rows]


class RK4:
    """State ``x`` of shape (..., 4); :func:`heli_model.model.rk4_step` returns a new one."""

    @staticmethod
    def angles(x: np.ndarray) -> np.ndarray:
        return x[..., :2]

    @staticmethod
    def step(p: HeliParams, x, u, dt: float, substeps: int, w=None) -> np.ndarray:
        return rk4_step(p, x, u, dt, w=w, substeps=substeps)


class RowsRK4:
    """State as rows ``[θ; ψ; θ̇; ψ̇]``, shape (4, B), advanced in place by
    :class:`heli_model.model.BatchRK4` (same results as :class:`RK4` on ``x.T``).

    Args:
        size: B.
    """

    def __init__(self, size: int) -> None:
        self._rk = BatchRK4(size)

    @staticmethod
    def angles(x: np.ndarray) -> np.ndarray:
        return x[:2].T  # (B, 2), axis-major (Fortran order)

    def step(self, p: HeliParams, x, u, dt: float, substeps: int, w=None) -> np.ndarray:
        self._rk.step(p, x, u, dt, substeps=substeps, w=w)
        return x


class Sample(NamedTuple):
    """What one sample of :class:`LoopStep` computed.

    Attributes:
        y: the measured angles after the sensor faults (what the injector publishes), rad.
        control: the controller's :class:`~.core.ControlOutput` (``control.u``: its saturated
            command, V).
        u: the voltage applied to the plant in ``[t_k, t_{k+1})``, V.
        plant: the plant's parameters of that step.
        w: the external torques of that step, N·m, or None.
    """

    y: np.ndarray
    control: Any
    u: np.ndarray
    plant: HeliParams
    w: Any


class LoopStep:
    """One closed-loop sample (module docstring), then the plant step.

    Args:
        plant: true plant parameters (fields floats, or shape (B,) for a batch).
        controller: a :class:`~.core.ControllerCore` (or one of the same interface).
        dt: sample period, s. substeps: RK4 steps per sample.
        counts_per_rev: encoder counts [pitch, yaw], or None for exact angles.
        faults: a :class:`Faults`, or None.
        delay: transport delay of the command, samples (scalar or shape (B,)); 0: none.
        integrator: :class:`RK4` (default) or :class:`RowsRK4`.
        observer: an :class:`Observer`, or None.
        disturbance: ``f(t) -> w``, external torques [w_θ, w_ψ], N·m, or None.
        guard: a non-finite measurement is set to 0 and flagged in :attr:`diverged` (a batch
            keeps its other runs going); off, it reaches the controller as it is.
    """

    def __init__(
        self,
        plant: HeliParams,
        controller,
        *,
        dt: float,
        substeps: int,
        counts_per_rev=None,
        faults: Faults | None = None,
        delay=0,
        integrator=None,
        observer: Observer | None = None,
        disturbance: Callable | None = None,
        guard: bool = False,
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.counts = None if counts_per_rev is None else np.asarray(counts_per_rev, dtype=float)
        self.faults = faults
        self._d = delay
        self._delayed = bool(np.any(delay))
        self.delay: TransportDelay | None = None
        self.integrator = RK4() if integrator is None else integrator
        self.observer = observer
        self.disturbance = disturbance
        self.guard = guard
        self.reset()

    def reset(self) -> None:
        """Before a run: the controller, the delay line, the held reading and command."""
        self.controller.reset()
        self.delay = None
        self.diverged: np.ndarray | None = None
        self._y_last: np.ndarray | None = None
        self._u_applied: np.ndarray | None = None

    def sample(self, k: int, t: float, x) -> Sample:
        """Steps 1–5 of sample ``k`` at time ``t`` (s) from the true state ``x``."""
        p = self.plant if self.faults is None else self.faults.plant(t, self.plant)
        angles = self.integrator.angles(x)
        y = np.array(angles, order='K') if self.counts is None else quantize(angles, self.counts)
        if self.faults is not None:
            y = self.faults.measure(t, y)
            if y is None:  # dropout: the controller reads the last sample again
                y = angles if self._y_last is None else self._y_last
        if self.guard and not math.isfinite(np.add.reduce(y, axis=None)):
            bad = ~np.all(np.isfinite(y), axis=-1)  # one sum first: NaN and inf make it so
            if self.diverged is None:
                self.diverged = np.zeros(bad.shape, dtype=bool)
            self.diverged |= bad
            y[bad] = 0.0
        self._y_last = y
        y_ctrl = y
        if self.observer is not None:
            if self._u_applied is None:
                self._u_applied = np.zeros(np.shape(y))
            y_ctrl = self.observer.measurement(t, x, y, p, self._u_applied)
        out = self.controller.update(t, y_ctrl)
        u = out.u if self.observer is None else self.observer.command(out.u)
        if self.faults is not None:
            u = self.faults.actuate(t, u)
        if self._delayed:
            if self.delay is None:
                self.delay = TransportDelay(self._d, np.shape(u))
            u = self.delay(k, u)
        u = saturate(p, u)
        self._u_applied = u
        w = None if self.disturbance is None else self.disturbance(t)
        return Sample(y, out, u, p, w)

    def advance(self, x, s: Sample):
        """Step 6: the plant from ``t_k`` to ``t_{k+1}`` under ``s.u``; the new state."""
        return self.integrator.step(s.plant, x, s.u, self.dt, self.substeps, s.w)
