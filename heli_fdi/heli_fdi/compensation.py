"""Compensation of an isolated fault: what the controller applies in active mode (pure NumPy).

Off by default (``compensation.enable: false`` in ``config/fdi.yaml``): the paper's passive laws
run unchanged and its results stay reproducible. When on, and once the FDI has isolated a fault:

=============================  ===============================================================
isolated fault                 correction (the passive law itself is not changed)
=============================  ===============================================================
encoder sensor, axis i         corrected measurement ``y_i − b̂_i(t)`` (eq 17 inverted)
actuator multiplicative        rescaled command ``u_i / (1 − l̂_i)`` (eq 18 inverted)
actuator additive              ``u_i + l̂_i V_max,i``
component (damping)            nominal damping of the equivalent control ``B_nom + ΔB̂`` (eqs 49–50)
IMU sensor                     nothing (the encoders are right; the FDI only reports it)
=============================  ===============================================================

The corrected command is saturated by the caller as before. Two forms: array functions on an
:class:`~heli_fdi.fdi.FdiOutput` (batches, the pure closed loop) and :class:`Compensator` on the
``heli_interfaces/FdiState`` messages the FDI node publishes (for a controller fed by that node).

References
----------
The paper (``shared/paper``): eqs 17, 18, 49–50.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from heli_fdi.fdi import FdiOutput
from heli_model.model import HeliParams

__all__ = ['compensate_measurement', 'compensate_command', 'compensated_damping', 'Compensator']


def compensate_measurement(out: FdiOutput, y) -> np.ndarray:
    """Measured angles ``y`` (..., 2, rad) less the estimated encoder bias where isolated."""
    on = (out.applicable & (out.location == 1))[..., None] & out.axes
    return np.asarray(y, dtype=float) - np.where(on, out.bias, 0.0)


def compensate_command(out: FdiOutput, u, v_max) -> np.ndarray:
    """Command ``u`` (..., 2, V) rescaled for an isolated actuator fault (not saturated).

    Args:
        out: FDI output of this sample.
        u: controller's command, V.
        v_max: ``[V_p, V_y]``, V (additive model).
    """
    u = np.asarray(u, dtype=float)
    act = (out.applicable & (out.location == 3))[..., None] & out.axes
    mult = act & (out.model == 0)[..., None]
    add = act & (out.model == 1)[..., None]
    u = np.where(mult, u / (1.0 - out.loss), u)
    return np.where(add, u + out.loss * np.asarray(v_max, dtype=float), u)


def compensated_damping(out: FdiOutput, b_nom) -> np.ndarray:
    """Nominal damping ``[B_p, B_y]`` (N·m·s/rad) updated by an isolated component fault, ≥ 0."""
    comp = (out.applicable & (out.location == 4))[..., None] & out.axes
    return np.maximum(np.asarray(b_nom, dtype=float) + np.where(comp, out.damping_delta, 0.0), 0.0)


@dataclass
class Compensator:
    """The controller-side hook, fed with the FDI node's state (``/heli/fdi_state``, FdiState).

    Args:
        enable: active mode; False (default) makes every method the identity.
        v_max: ``[V_p, V_y]``, V.
        max_loss: l̂ is clipped to ``[0, max_loss]``.

    Example (in the controller, per measurement)::

        comp.update(fdi_state)               # on each /heli/fdi_state message
        y = comp.measurement(y)              # before core.update(t, y)
        u = saturate(nominal, comp.command(out.u))
        law.nominal = comp.nominal(nominal)  # when comp.changed
    """

    enable: bool = False
    v_max: tuple[float, float] = (24.0, 15.0)
    max_loss: float = 0.9
    bias: np.ndarray = field(default_factory=lambda: np.zeros(2))
    loss: np.ndarray = field(default_factory=lambda: np.zeros(2))
    loss_model: str = ''
    damping_delta: np.ndarray = field(default_factory=lambda: np.zeros(2))
    changed: bool = False

    def update(self, state: Any) -> None:
        """Take the estimates of one ``heli_interfaces/FdiState`` (the rclpy message or any
        object with its fields, e.g. one decoded from a bag); malformed -> ValueError."""
        try:
            loc, model, on = str(state.location), str(state.model), bool(state.compensating)
            mask = np.asarray(state.axes, dtype=bool)
            bias, loss, delta = (
                np.asarray(v, dtype=float) for v in (state.bias, state.loss, state.damping_delta)
            )
        except (AttributeError, TypeError, ValueError) as err:
            msg = f'not an FDI state: {err}'
            raise ValueError(msg) from err
        if not all(a.shape == (2,) for a in (mask, bias, loss, delta)):
            msg = 'not an FDI state: axes and estimates must have two values [pitch, yaw]'
            raise ValueError(msg)
        zero = np.zeros(2)
        old = (self.bias.copy(), self.loss.copy(), self.loss_model, self.damping_delta.copy())
        self.bias, self.loss, self.loss_model, self.damping_delta = (
            zero,
            zero.copy(),
            '',
            zero.copy(),
        )
        if on and loc == 'sensor':
            self.bias = np.where(mask, bias, 0.0)
        elif on and loc == 'actuator':
            self.loss = np.where(mask, np.clip(loss, 0.0, self.max_loss), 0.0)
            self.loss_model = model
        elif on and loc == 'component':
            self.damping_delta = np.where(mask, delta, 0.0)
        for arr in (self.bias, self.loss, self.damping_delta):
            if not np.all(np.isfinite(arr)):
                msg = 'non-finite FDI estimate'
                raise ValueError(msg)
        self.changed = not np.array_equal(old[3], self.damping_delta)

    def measurement(self, y) -> np.ndarray:
        """Corrected angles ``y − b̂`` (rad); identity when disabled."""
        y = np.asarray(y, dtype=float)
        return y - self.bias if self.enable else y

    def command(self, u) -> np.ndarray:
        """Rescaled command (V, unsaturated); identity when disabled."""
        u = np.asarray(u, dtype=float)
        if not self.enable:
            return u
        if self.loss_model == 'multiplicative':
            return u / (1.0 - self.loss)
        if self.loss_model == 'additive':
            return u + self.loss * np.asarray(self.v_max, dtype=float)
        return u

    def nominal(self, params: HeliParams) -> HeliParams:
        """Nominal model with the estimated damping ``B_nom + ΔB̂`` (the params when disabled)."""
        if not self.enable or not np.any(self.damping_delta):
            return params
        b = np.maximum(np.array([float(params.b_p), float(params.b_y)]) + self.damping_delta, 0.0)
        return params.replace(b_p=float(b[0]), b_y=float(b[1]))
