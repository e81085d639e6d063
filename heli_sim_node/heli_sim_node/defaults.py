"""The simulated plant as heli_sim_node builds it from its params file (pure: no rclpy).

For the studies and tests that run the pure closed loop against the same plant as the sim node
(heli_robustness, test/controller): the defaults of ``heli_sim_node/config/sim.yaml`` and the
true-plant parameters and encoder resolution made from them
(:func:`heli_model.plant.plant_params`).
"""

from __future__ import annotations

from typing import Any, Mapping

from heli_common.contract.params import package_defaults
from heli_model.model import HeliParams
from heli_model.plant import plant_params

__all__ = ['sim_defaults', 'sim_plant']


def sim_defaults() -> dict[str, Any]:
    """The plant defaults of ``heli_sim_node/config/sim.yaml`` (flattened names)."""
    return package_defaults('heli_sim_node', 'sim.yaml', 'heli_sim_node')


def sim_plant(values: Mapping[str, Any] | None = None) -> tuple[HeliParams, tuple[int, int]]:
    """True plant parameters and encoder counts [pitch, yaw] the way heli_sim_node builds them.

    Args:
        values: the sim's flattened parameters (default: :func:`sim_defaults`).
    """
    values = sim_defaults() if values is None else dict(values)
    counts = (int(values['encoder.counts_pitch']), int(values['encoder.counts_yaw']))
    return plant_params(values), counts
