"""The injector's fault models as the :class:`~heli_smc_controller.loop_step.Faults` of a pure
loop.

:class:`RunFaults` is one :class:`~heli_fault_injector.faults.FaultSet` acting on one run (the FDI
loop); :class:`GroupFaults` the fault sets of a batch's row groups (the Monte-Carlo batch).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from heli_fault_injector.faults import FaultSet
from heli_model.model import HeliParams

__all__ = ['RunFaults', 'GroupFaults']


class RunFaults:
    """One fault set on one run.

    Args:
        faults: the fault set (validated by its ``add``).
        nominal_damping: ``[B_p, B_y]`` of the true plant, N·m·s/rad: what component faults
            change (eqs 49–50).
    """

    def __init__(self, faults: FaultSet, nominal_damping) -> None:
        self.faults = faults
        self.b = np.asarray(nominal_damping, dtype=float)
        self._component = faults.has_target('component')

    def measure(self, t, y):
        return self.faults.measure(t, y)

    def actuate(self, t, u):
        return self.faults.actuate(t, u)

    def plant(self, t, plant: HeliParams) -> HeliParams:
        if not self._component:
            return plant
        bb = self.faults.damping(t, self.b)
        return plant.replace(b_p=float(bb[0]), b_y=float(bb[1]))


class GroupFaults:
    """The fault sets of a batch's row groups (``heli_robustness.batch.FaultGroup``).

    Rows in no group run fault-free. The plant's damping per run is rebuilt only when the set of
    active component faults changes.

    Args:
        groups: groups with disjoint ``rows`` slices and a ``faults`` set each.
        nominal_damping: shape (B, 2), the damping of every run, N·m·s/rad.
        on_dropout: raised (an exception instance) if a sensor fault drops a batched sample.
    """

    def __init__(self, groups: Sequence, nominal_damping: np.ndarray, on_dropout) -> None:
        self.sensor = [g for g in groups if g.faults.has_target('sensor')]
        self.actuator = [g for g in groups if g.faults.has_target('actuator')]
        self.component = [g for g in groups if g.faults.has_target('component')]
        self.b = nominal_damping
        self.on_dropout = on_dropout
        self._active = None
        self._plant: HeliParams | None = None

    def measure(self, t, y):
        for g in self.sensor:
            ym = g.faults.measure(t, y[g.rows])
            if ym is None:
                raise self.on_dropout
            y[g.rows] = ym
        return y

    def actuate(self, t, u):
        if not self.actuator:
            return u
        out = np.array(u)
        for g in self.actuator:
            out[g.rows] = g.faults.actuate(t, u[g.rows])
        return out

    def plant(self, t, plant: HeliParams) -> HeliParams:
        if not self.component:
            return plant
        key = tuple(g.faults.active_ids(t) for g in self.component)
        if key != self._active:
            damp = self.b.copy()
            for g in self.component:
                damp[g.rows] = g.faults.damping(t, self.b[g.rows])
            self._plant = plant.replace(b_p=damp[:, 0], b_y=damp[:, 1])
            self._active = key
        return self._plant
