"""Active fault-tolerant mode: heli_fdi's detector and compensation inside the controller (pure).

``fdi.mode`` (controller parameter, default ``disabled``):

* ``disabled``: nothing of this module runs; the passive laws alone, bit-identical to before.
* ``monitor``: the FDI core (:class:`heli_fdi.fdi.FdiCore`) runs on every sample and its state
  is published, the control is unchanged (the passive law with detection, for comparisons).
* ``active``: as monitor, plus the compensation of :mod:`heli_fdi.compensation` once a fault is
  isolated: the corrected measurement ``y − b̂`` (eq 17 inverted), the rescaled command
  ``u / (1 − l̂)`` or ``u + l̂ V_max`` (eq 18 inverted), the nominal damping ``B_nom + ΔB̂`` of
  the equivalent control (eqs 49–50).

Per sample ``t_k`` (the measurement's stamp), in the order of the pure closed loop of the FDI
study (:func:`heli_robustness.fdi_loop.run_loop`): FDI update with the raw measurement, the IMU
sample stamped ``t_k`` and the command sent for ``t_{k−1}``; compensation of the measurement; the
controller core; compensation of the command, saturated to ±V_max. Running the FDI here (not in a
separate node) keeps lockstep runs deterministic: the estimate used at ``t_k`` is always the one
from ``t_k``.

The FDI tuning is heli_fdi's ``config/fdi.yaml`` (one definition) with the controller's own
nominal model (``model.*``).
"""

from __future__ import annotations

from typing import Any, Mapping, NamedTuple

import numpy as np

from heli_common.contract.params import package_defaults
from heli_fdi import compensation
from heli_fdi.fdi import FdiConfig, FdiCore
from heli_model.model import HeliParams, saturate
from heli_smc_controller.core import BadMeasurement, ControllerCore, ControlOutput

__all__ = ['FDI_MODES', 'FdiMode', 'FdiStep', 'fdi_tuning']

FDI_MODES = ('disabled', 'monitor', 'active')


def fdi_tuning() -> dict[str, Any]:
    """heli_fdi's defaults (``share/heli_fdi/config/fdi.yaml``, node ``heli_fdi_node``)."""
    return package_defaults('heli_fdi', 'fdi.yaml', 'heli_fdi_node')


class FdiStep(NamedTuple):
    """One sample of :meth:`FdiMode.control`: what the node logs and publishes.

    Warnings (``fdi_dropped``, ``dropped``) are the node's throttled ones, ``damping`` its info
    line; ``out`` None: nothing to publish (the measurement was dropped).
    """

    fdi_dropped: str | None  # the FDI update refused the sample (the control goes on)
    damping: str | None  # the nominal damping of the law changed (active)
    dropped: str | None  # the core refused the measurement: nothing published
    out: ControlOutput | None
    u_raw: np.ndarray | None  # the command after compensation, before saturation, V
    u: np.ndarray | None  # saturated, V: what is sent


class FdiMode:
    """FDI and compensation for one controller (``monitor`` or ``active``).

    Args:
        mode: ``monitor`` or ``active``.
        nominal: the controller's nominal model (``model.*``): the FDI's observer model and the
            equivalent control's damping before compensation.
        tuning: flattened ``fdi.*`` parameters (default :func:`fdi_tuning`).

    Raises:
        ValueError: bad mode or tuning.
    """

    def __init__(
        self, mode: str, nominal: HeliParams, tuning: Mapping[str, Any] | None = None
    ) -> None:
        if mode not in ('monitor', 'active'):
            msg = f'fdi mode must be monitor or active here, got {mode!r}'
            raise ValueError(msg)
        self._comp = compensation
        self.mode = mode
        self.active = mode == 'active'
        values = dict(fdi_tuning() if tuning is None else tuning)
        self.core = FdiCore(FdiConfig.from_mapping(values), nominal)
        self.set_nominal(nominal)
        self.out = None  # FdiOutput of the latest processed sample
        self.t_last: float | None = None
        self.u_prev: np.ndarray | None = None
        self.skipped = 0  # samples without an IMU reading (FDI held)

    def set_nominal(self, nominal: HeliParams) -> None:
        """The controller's nominal model changed (parameters): new damping base and limits."""
        self.nominal = nominal
        self.b_nom = np.array([float(nominal.b_p), float(nominal.b_y)])
        self.v_max = np.array([float(nominal.v_max_p), float(nominal.v_max_y)])
        self.damping = self.b_nom.copy()

    def reset(self) -> None:
        """Forget everything (time jumped back: a restarted simulation)."""
        self.core.reset()
        self.out = None
        self.t_last = None
        self.u_prev = None
        self.damping = self.b_nom.copy()

    def observe(self, t: float, y, imu) -> None:
        """FDI update at stamp ``t`` with the raw angles ``y`` (2,)
        and ``imu`` (ImuSample or None).

        A repeated or earlier stamp, or a missing IMU sample, leaves the FDI as it was.

        Raises:
            ValueError: non-finite input (nothing changes).
        """
        if imu is None:
            self.skipped += 1
            return
        if self.t_last is not None and t <= self.t_last:
            return
        self.out = self.core.update(t, y, imu.gyro, imu.accel, self.u_prev)
        self.t_last = t

    def measurement(self, y) -> np.ndarray:
        """The angles the law sees: ``y − b̂`` on isolated encoder axes (active), else ``y``."""
        if not self.active or self.out is None:
            return np.asarray(y, dtype=float)
        return self._comp.compensate_measurement(self.out, y)

    def damping_update(self) -> np.ndarray | None:
        """The new nominal damping ``[B_p, B_y]`` if an isolated component fault changed it."""
        if not self.active or self.out is None:
            return None
        b = self._comp.compensated_damping(self.out, self.b_nom)
        if np.array_equal(b, self.damping):
            return None
        self.damping = b
        return b

    def command(self, u_raw, u) -> tuple[np.ndarray, np.ndarray]:
        """(raw, saturated) command after the actuator compensation (active), V.

        Args:
            u_raw: the law's unsaturated command (2,), V.
            u: the core's saturated command (2,), V (returned as is when nothing compensates).
        """
        u = np.asarray(u, dtype=float)
        if self.active and self.out is not None:
            raw = self._comp.compensate_command(self.out, u_raw, self.v_max)
            if not np.array_equal(raw, u_raw):
                return raw, saturate(self.nominal, raw)
        return np.asarray(u_raw, dtype=float), u

    def sent(self, u) -> None:
        """The command published for the latest sample (the FDI's ``u_prev`` at the next one)."""
        self.u_prev = np.array(u, dtype=float)

    @property
    def compensating(self) -> bool:
        """The latest estimates are applied: active mode and the core says they apply."""
        return self.active and self.out is not None and bool(self.out.applicable)

    def control(self, core: ControllerCore, t: float, y, imu) -> FdiStep:
        """One measurement ``y`` (2,) stamped ``t`` (s) with its IMU sample (or None) through
        FDI, compensation and ``core``, in the module docstring's order: FDI update, the law's
        nominal damping (eqs 49-50, active), the core on the corrected measurement, the
        compensated command (eq 18 inverted), which becomes the FDI's ``u_prev``.
        """
        fdi_dropped = damping = None
        try:
            self.observe(t, y, imu)
        except ValueError as err:
            fdi_dropped = f'FDI sample dropped: {err}'
        b = self.damping_update()
        if b is not None:
            core.law.nominal = core.nominal.replace(b_p=float(b[0]), b_y=float(b[1]))
            damping = f'active FTC: nominal damping B = {b.tolist()} N*m*s/rad'
        try:
            out = core.update(t, self.measurement(y))
        except BadMeasurement as err:
            return FdiStep(fdi_dropped, damping, f'measurement dropped: {err}', None, None, None)
        u_raw, u = self.command(out.u_raw, out.u)
        self.sent(u)
        return FdiStep(fdi_dropped, damping, None, out, u_raw, u)
