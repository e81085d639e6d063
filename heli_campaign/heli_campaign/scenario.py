"""Scenario files: which cases an experiment runs (pure Python, no rclpy).

``heli_experiment`` runs the cases as node graphs; ``heli_montecarlo`` and ``heli_tune`` take
their faults (and ``heli_tune`` the cases, for ``paper_tuned.yaml``) onto the pure core.

A scenario YAML has four parts; ``cases`` and ``matrix`` may both be given::

    name: paper
    defaults:                 # every case starts from these
      mode: lockstep          # lockstep | realtime
      duration: 50.0          # s of plant time
      params:                 # ROS parameters per node, as in a params file
        heli_smc_controller: {reference.profile: step}
    faults:                   # named fault lists; each fault as heli_fault inject takes it
      none: []
      sensor_additive: [{target: sensor, model: additive, magnitude: [0.2, 0.2], start: 25.0}]
    matrix:                   # the cross product of law x fault (x any other listed key)
      law: [reaching_law, super_twisting]
      fault: [none, sensor_additive]
    cases:                    # explicit cases (a name, then any key of defaults, law, fault)
      - {name: square_component, law: super_twisting, fault: component_multiplicative,
         params: {heli_smc_controller: {reference.profile: square}}}

A case's name defaults to ``<fault>__<law>`` (plus the other matrix values).
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ['Case', 'ScenarioError', 'load_scenario', 'expand']

MODES = ('lockstep', 'realtime')
#: nodes a case may give parameters to;
#: heli_fdi_node (standalone FDI) runs only if its key is given
NODES = ('heli_sim_node', 'heli_smc_controller', 'heli_fault_injector', 'heli_fdi_node')
_NAME = re.compile(r'^[A-Za-z0-9_.-]+$')


class ScenarioError(ValueError):
    """A scenario file that cannot be run; the message says where and why."""


@dataclass
class Case:
    """One run of the node graph.

    Attributes:
        name: folder name of the case under the output directory.
        law: the controller's ``law`` parameter.
        fault: name of the fault list (``none`` for fault-free).
        faults: the faults, each a mapping with target, model, magnitude, start, duration, seed.
        mode: ``lockstep`` or ``realtime``.
        duration: plant time to run, s.
        params: ROS parameters per node name.
        tags: the matrix values that made this case (for tables).
    """

    name: str
    law: str
    fault: str
    faults: list[dict[str, Any]]
    mode: str = 'lockstep'
    duration: float = 50.0
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    tags: dict[str, Any] = field(default_factory=dict)


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _check_fault(where: str, f: Any) -> dict[str, Any]:
    if not isinstance(f, dict):
        raise ScenarioError(f'{where}: a fault must be a mapping, got {f!r}')
    unknown = set(f) - {'target', 'model', 'magnitude', 'start', 'duration', 'seed'}
    if unknown:
        raise ScenarioError(f'{where}: unknown fault keys {sorted(unknown)}')
    for key in ('target', 'model', 'magnitude'):
        if key not in f:
            raise ScenarioError(f'{where}: fault needs {key!r}')
    mag = f['magnitude']
    if not isinstance(mag, list) or len(mag) != 2:
        raise ScenarioError(f'{where}: magnitude must be [pitch, yaw], got {mag!r}')
    out = {
        'target': str(f['target']),
        'model': str(f['model']),
        'magnitude': [float(m) for m in mag],
        'start': float(f.get('start', 0.0)),
        'duration': float(f.get('duration', 0.0)),
        'seed': int(f.get('seed', 0)),
    }
    if not all(math.isfinite(v) for v in [*out['magnitude'], out['start'], out['duration']]):
        raise ScenarioError(f'{where}: fault values must be finite')
    return out


def _make_case(where: str, spec: dict, faults: dict[str, list]) -> Case:
    for key in ('law', 'fault'):
        if key not in spec:
            raise ScenarioError(f'{where}: case needs {key!r}')
    fault = str(spec['fault'])
    if fault not in faults:
        raise ScenarioError(
            f'{where}: fault {fault!r} is not defined under faults: ({", ".join(sorted(faults))})'
        )
    mode = spec.get('mode', 'lockstep')
    if mode not in MODES:
        raise ScenarioError(f'{where}: mode must be one of {MODES}, got {mode!r}')
    duration = float(spec.get('duration', 50.0))
    if not (math.isfinite(duration) and duration > 0):
        raise ScenarioError(f'{where}: duration must be > 0 s, got {duration}')
    params = spec.get('params') or {}
    if not isinstance(params, dict) or set(params) - set(NODES):
        raise ScenarioError(f'{where}: params must map node names {NODES} to parameters')
    name = str(spec['name'])
    if not _NAME.match(name):
        raise ScenarioError(f'{where}: case name {name!r} may hold only letters, digits, _ . -')
    return Case(
        name=name,
        law=str(spec['law']),
        fault=fault,
        faults=[_check_fault(f'{where} fault {fault}', f) for f in faults[fault]],
        mode=mode,
        duration=duration,
        params={k: dict(v or {}) for k, v in params.items()},
        tags=dict(spec.get('tags', {})),
    )


def expand(doc: dict, source: str = 'scenario') -> list[Case]:
    """All cases of a parsed scenario document, in file order (matrix first).

    Raises:
        ScenarioError: unknown keys, undefined faults, duplicate case names, bad values.
    """
    if not isinstance(doc, dict):
        raise ScenarioError(f'{source}: top level must be a mapping')
    unknown = set(doc) - {'name', 'description', 'defaults', 'faults', 'matrix', 'cases'}
    if unknown:
        raise ScenarioError(f'{source}: unknown top-level keys {sorted(unknown)}')
    defaults = doc.get('defaults') or {}
    faults = {'none': []}
    faults.update(doc.get('faults') or {})
    for name, lst in faults.items():
        if not isinstance(lst, list):
            raise ScenarioError(f'{source}: faults.{name} must be a list of faults')
    cases: list[Case] = []
    matrix = doc.get('matrix') or {}
    if matrix:
        keys = list(matrix)
        for key in keys:
            if not isinstance(matrix[key], list) or not matrix[key]:
                raise ScenarioError(f'{source}: matrix.{key} must be a non-empty list')
        for values in itertools.product(*(matrix[k] for k in keys)):
            spec = _merge(defaults, {})
            tags = {}
            for k, v in zip(keys, values):
                if isinstance(v, dict):  # e.g. a named reference profile: {name: ..., params: ...}
                    tags[k] = v.get('name', str(v))
                    spec = _merge(spec, {kk: vv for kk, vv in v.items() if kk != 'name'})
                else:
                    tags[k] = v
                    spec[k] = v
            spec.setdefault(
                'name',
                '__'.join(
                    str(tags[k])
                    for k in (['fault', 'law'] + [k for k in keys if k not in ('fault', 'law')])
                    if k in tags
                ),
            )
            spec['tags'] = tags
            cases.append(_make_case(f'{source} matrix {tags}', spec, faults))
    for i, item in enumerate(doc.get('cases') or []):
        if not isinstance(item, dict) or 'name' not in item:
            raise ScenarioError(f'{source}: cases[{i}] needs a name')
        spec = _merge(defaults, item)
        spec.setdefault('tags', {'law': spec.get('law'), 'fault': spec.get('fault')})
        cases.append(_make_case(f'{source} cases[{i}] ({item["name"]})', spec, faults))
    seen = set()
    for c in cases:
        if c.name in seen:
            raise ScenarioError(f'{source}: case name {c.name!r} appears twice')
        seen.add(c.name)
    if not cases:
        raise ScenarioError(f'{source}: no cases (give matrix: or cases:)')
    return cases


def load_scenario(path: str | Path) -> tuple[dict, list[Case]]:
    """Read and expand a scenario file; returns (document, cases)."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ScenarioError(f'cannot read scenario {path}: {err}') from err
    return doc, expand(doc, str(path))
