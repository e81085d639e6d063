"""ROS 2 params-file YAML: loading defaults and declaring described parameters.

Every node takes its default values from a params file installed to ``share/<pkg>/config/``
(the same file users copy and edit), never from constants in code. The code holds only what a
parameter *is*: its description, unit and valid range (:class:`ParamSpec`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

__all__ = [
    'ParamSpec',
    'ParamsFileError',
    'flatten',
    'load_params_file',
    'package_config_path',
    'package_defaults',
    'check_value',
]


class ParamsFileError(ValueError):
    """A params file is missing, unreadable or not in ROS 2 params-file form."""


@dataclass(frozen=True)
class ParamSpec:
    """What one parameter is: name, description with unit, valid range.

    Attributes:
        name: dotted parameter name, e.g. ``damping.pitch``.
        description: meaning and SI unit, shown in ``--help`` and parameter descriptors.
        min, max: inclusive numeric bounds (None: unbounded).
        choices: allowed string values (None: any).
        read_only: cannot be changed after start.
    """

    name: str
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Flatten nested mappings into dotted keys (``{'a': {'b': 1}} -> {'a.b': 1}``)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def load_params_file(path: str | os.PathLike, node_name: str) -> dict[str, Any]:
    """Read the parameters of ``node_name`` from a ROS 2 params file.

    Both ``/**`` wildcard sections and ``node_name`` (with or without a leading slash or a
    namespace) sections are merged, the node's own section winning.

    Raises:
        ParamsFileError: if the file is missing or not a params file.
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        msg = f'cannot read params file {path}: {err}'
        raise ParamsFileError(msg) from err
    if not isinstance(doc, Mapping):
        msg = f'{path}: not a ROS 2 params file (top level must be a mapping of node names)'
        raise ParamsFileError(msg)
    merged: dict[str, Any] = {}
    wildcard, own = {}, {}
    for key, section in doc.items():
        if not isinstance(section, Mapping) or 'ros__parameters' not in section:
            msg = f'{path}: section {key!r} has no ros__parameters'
            raise ParamsFileError(msg)
        params = flatten(section['ros__parameters'] or {})
        if key in ('/**', '**'):
            wildcard.update(params)
        elif str(key).strip('/').split('/')[-1] == node_name:
            own.update(params)
    merged.update(wildcard)
    merged.update(own)
    return merged


def package_config_path(package: str, filename: str) -> Path:
    """Path of ``config/<filename>`` of an installed package, or of its source tree.

    The installed copy (``share/<package>/config``) is preferred; running from a source
    checkout (tests, ``python -m``) falls back to ``<package>/config`` next to the module.
    """
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            candidate = Path(get_package_share_directory(package)) / 'config' / filename
            if candidate.is_file():
                return candidate
        except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
            pass
    except ImportError:  # pure-core use without ROS
        pass
    import importlib.util

    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin is not None:
        candidate = Path(spec.origin).resolve().parent.parent / 'config' / filename
        if candidate.is_file():
            return candidate
    msg = (
        f'config file {filename!r} of package {package!r} not found '
        '(is the workspace built and sourced?)'
    )
    raise ParamsFileError(msg)


def package_defaults(package: str, filename: str, node_name: str) -> dict[str, Any]:
    """Default parameter values of ``node_name`` from its package's params file."""
    return load_params_file(package_config_path(package, filename), node_name)


def check_value(spec: ParamSpec, value: Any) -> str | None:
    """Return why ``value`` is invalid for ``spec``, or None if it is valid."""
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, (int, float)):
        if not math.isfinite(value):
            return f'{spec.name} must be finite, got {value}'
        if spec.min is not None and value < spec.min:
            return f'{spec.name} = {value} is below its minimum {spec.min}'
        if spec.max is not None and value > spec.max:
            return f'{spec.name} = {value} is above its maximum {spec.max}'
    if isinstance(value, str) and spec.choices is not None and value not in spec.choices:
        return f'{spec.name} = {value!r} is not one of {", ".join(spec.choices)}'
    if isinstance(value, (list, tuple)):
        for item in value:
            if isinstance(item, float) and not math.isfinite(item):
                return f'{spec.name} must be finite, got {list(value)}'
    return None


def specs_by_name(specs: Iterable[ParamSpec]) -> dict[str, ParamSpec]:
    """Index specs by name, refusing duplicates."""
    out: dict[str, ParamSpec] = {}
    for spec in specs:
        if spec.name in out:
            msg = f'parameter {spec.name} described twice'
            raise ValueError(msg)
        out[spec.name] = spec
    return out
