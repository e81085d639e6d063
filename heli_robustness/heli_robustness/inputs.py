"""What a study on the pure core reads, from the files that own it.

Inputs come from their owners, never copied: the true plant, rate, substeps and encoders from
``heli_sim_node/config/sim.yaml``; gains, differentiator and reference from
``heli_smc_controller/config/controller.yaml`` (as the controller node loads them); the faults
from the scenario file's ``faults:`` section (``config/scenarios/paper.yaml``, read with
:mod:`heli_campaign.scenario`); the study's own settings from
``heli_robustness/config/robustness.yaml``. :class:`Setup` holds all but the last, which
:func:`load_config` returns as a flat mapping.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from heli_campaign.scenario import load_scenario
from heli_common.contract.params import package_defaults
from heli_model.model import HeliParams
from heli_model.plant import plant_params
from heli_sim_node.defaults import sim_defaults
from heli_smc_controller.core import controller_defaults

__all__ = ['NODE_NAME', 'Setup', 'find_scenario', 'load_config', 'load_setup']

NODE_NAME = 'heli_montecarlo'


def load_config(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The study settings (flattened): ``robustness.yaml`` defaults, or the file ``path``."""
    if path is None:
        return package_defaults('heli_robustness', 'robustness.yaml', NODE_NAME)
    from heli_common.contract.params import load_params_file

    cfg = package_defaults('heli_robustness', 'robustness.yaml', NODE_NAME)
    cfg.update(load_params_file(path, NODE_NAME))
    return cfg


def find_scenario(name: str) -> Path:
    """A scenario path: as given, else relative to ``$HELI_FTC_ROOT`` (set by ``env.sh``).

    Raises:
        FileNotFoundError: neither exists.
    """
    p = Path(name)
    if p.is_file():
        return p
    root = os.environ.get('HELI_FTC_ROOT')
    if root and not p.is_absolute() and (Path(root) / p).is_file():
        return Path(root) / p
    raise FileNotFoundError(
        f'scenario {name!r} not found (looked in the current folder'
        + (f' and {root}' if root else '; HELI_FTC_ROOT unset')
        + ')'
    )


@dataclass
class Setup:
    """Everything a batch needs, read from the owners' config files.

    Attributes:
        plant: nominal true plant (sim.yaml ``model.*`` and ``damping.*``).
        controller: the controller's flattened parameters (controller.yaml).
        rate_hz, substeps, counts: the sim's sample rate, RK4 substeps and encoder counts.
        faults: fault name -> list of fault mappings (the scenario's ``faults:``).
        scenario: path of the scenario file.
        gains: law -> controller parameters over ``controller`` for that law (a params file
            given with ``--gains``/``--tuned``, :mod:`heli_robustness.gains`); laws not in it
            run controller.yaml's values.
        gains_files: law -> the params files its ``gains`` came from (for the reports).
    """

    plant: HeliParams
    controller: dict[str, Any]
    rate_hz: float
    substeps: int
    counts: tuple[float, float]
    faults: dict[str, list[dict[str, Any]]]
    scenario: str
    gains: dict[str, dict[str, Any]] = field(default_factory=dict)
    gains_files: dict[str, list[str]] = field(default_factory=dict)

    @property
    def v_max(self) -> list[float]:
        return [float(self.plant.v_max_p), float(self.plant.v_max_y)]

    def values(self, law: str) -> dict[str, Any]:
        """The controller's parameters ``law`` runs with: controller.yaml's, then its gains."""
        return {**self.controller, **self.gains.get(law, {})}


def load_setup(scenario: str | os.PathLike) -> Setup:
    """Read the sim, controller and scenario files (see module doc)."""
    sim = sim_defaults()
    path = find_scenario(str(scenario))
    _, cases = load_scenario(path)
    tuned = [
        (c.name, sorted(k for k in c.params.get('heli_smc_controller', {}) if k != 'law'))
        for c in cases
        if any(
            not k.startswith('reference.') and k != 'law'
            for k in c.params.get('heli_smc_controller', {})
        )
    ]
    if tuned:  # the studies read the scenario's faults only: per-case gains would be ignored
        name, keys = tuned[0]
        raise ValueError(
            f'{path}: {len(tuned)} cases set controller gains (e.g. {name}: {", ".join(keys)}), '
            'which the studies on the pure core do not read (they take its faults:); '
            'give the gains with --tuned or --gains FILE...'
        )
    faults: dict[str, list[dict[str, Any]]] = {}
    for c in cases:
        faults.setdefault(c.fault, c.faults)
    faults.setdefault('none', [])
    return Setup(
        plant=plant_params(sim),
        controller=controller_defaults(),
        rate_hz=float(sim['rate_hz']),
        substeps=int(sim['substeps']),
        counts=(float(sim['encoder.counts_pitch']), float(sim['encoder.counts_yaw'])),
        faults=faults,
        scenario=str(path),
    )
