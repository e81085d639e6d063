"""``config/scenarios/paper_tuned.yaml``: the paper's suite with every law at its tuned gains.

The cases of the source scenario (``config/scenarios/paper.yaml``), expanded, each given the
gains of its law's overlay (``config/gains/<law>.yaml``) as ``heli_smc_controller`` parameters;
laws without an overlay keep controller.yaml's gains. Tags, names, faults and modes stay, so
``heli_experiment config/scenarios/paper_tuned.yaml`` makes the same Table 2 at equal tuning
effort.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import yaml

from heli_campaign.scenario import load_scenario
from heli_common.contract.params import load_params_file
from heli_common.system import atomic

__all__ = ['tuned_scenario', 'write_tuned_scenario', 'overlay_gains']


def overlay_gains(gains_dir: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """Law -> the parameters of its overlay ``<gains_dir>/<law>.yaml`` (without ``law``)."""
    out = {}
    for path in sorted(Path(gains_dir).glob('*.yaml')):
        values = load_params_file(path, 'heli_smc_controller')
        law = values.pop('law', path.stem)
        out[str(law)] = values
    return out


def tuned_scenario(
    source: str | os.PathLike, gains: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    """The scenario document: ``source``'s cases with their law's ``gains``."""
    doc = yaml.safe_load(Path(source).read_text())
    _, cases = load_scenario(source)
    specs = []
    for c in cases:
        params = {k: dict(v) for k, v in c.params.items()}
        params.setdefault('heli_smc_controller', {}).update(
            {
                k: list(v) if isinstance(v, (list, tuple)) else v
                for k, v in gains.get(c.law, {}).items()
            }
        )
        specs.append(
            {
                'name': c.name,
                'law': c.law,
                'fault': c.fault,
                'mode': c.mode,
                'duration': c.duration,
                'params': params,
                'tags': {**c.tags, 'gains': 'tuned' if c.law in gains else 'default'},
            }
        )
    return {
        'name': f'{doc.get("name", "scenario")}_tuned',
        'description': (
            f'{doc.get("description", "")} Every law at its heli_tune gains (config/gains/).'
        ).strip(),
        'faults': doc['faults'],
        'cases': specs,
    }


def write_tuned_scenario(
    source: str | os.PathLike, gains_dir: str | os.PathLike, dest: str | os.PathLike
) -> Path:
    """Write :func:`tuned_scenario` of the overlays in ``gains_dir`` to ``dest``."""
    doc = tuned_scenario(source, overlay_gains(gains_dir))
    dest = Path(dest)
    head = (
        '# Written by heli_tune (make tune): the cases of '
        f'{source}'
        ' with every law at its tuned gains\n'
        '# (config/gains/<law>.yaml). Run: heli_experiment config/scenarios/paper_tuned.yaml '
        '--out runs/paper_tuned\n'
    )
    return atomic.write_text(
        dest, head + yaml.safe_dump(doc, default_flow_style=None, sort_keys=False, width=110)
    )
