"""A law's params file, read as the controller reads it, for the studies on the pure core.

``heli_montecarlo --gains FILE...`` and ``heli_fdi_eval --gains FILE...`` take the params files
``heli_smc_controller --ros-args --params-file FILE`` takes (the overlays of ``config/gains/``
written by ``heli_tune``, or one's own); ``--tuned`` takes the committed overlays. A file must
have a section the command reads (``heli_smc_controller`` or ``/**``) and only parameters the
controller has: anything else is an error (:class:`GainsError`, one line), never ignored. No
rclpy.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import yaml

from heli_common.contract.params import ParamsFileError, load_params_file

__all__ = [
    'GainsError',
    'CONTROLLER',
    'require_section',
    'load_gains_file',
    'tuned_dir',
    'tuned_files',
    'gains_by_law',
    'describe_gains',
]

#: The node whose section a gains file must have.
CONTROLLER = 'heli_smc_controller'


class GainsError(ValueError):
    """A params file that cannot be used as asked; the message says which and why."""


def _sections(path: Path) -> list[str]:
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise GainsError(f'cannot read params file {path}: {err}') from err
    if not isinstance(doc, Mapping):
        raise GainsError(f'{path}: not a ROS 2 params file (top level must map node names)')
    return [str(k) for k in doc]


def require_section(path: str | os.PathLike, node_name: str, hint: str = '') -> None:
    """Refuse a params file without a section for ``node_name`` (its own name, with or without
    a namespace, or ``/**``): read with :func:`heli_common.contract.params.load_params_file` it
    would give nothing and the command would silently run its defaults.

    Raises:
        GainsError: the file is unreadable or has no such section (``hint`` appended).
    """
    path = Path(path)
    names = _sections(path)
    if any(k.strip('/') == '**' or k.strip('/').split('/')[-1] == node_name for k in names):
        return
    msg = (
        f'{path} has no {node_name} section (it has {", ".join(names) or "none"}), so '
        f'{node_name} would read nothing from it'
    )
    raise GainsError(msg + (f': {hint}' if hint else ''))


def load_gains_file(
    path: str | os.PathLike, controller: Mapping[str, Any], *, hint: str = ''
) -> dict[str, Any]:
    """The controller's parameters of ``path`` (its ``heli_smc_controller`` and ``/**``
    sections), checked against the controller's parameter names ``controller``
    (controller.yaml's, flattened).

    Raises:
        GainsError: no section the controller reads, or a parameter it does not have.
    """
    require_section(path, CONTROLLER, hint)
    try:
        values = load_params_file(path, CONTROLLER)
    except ParamsFileError as err:
        raise GainsError(str(err)) from err
    unknown = sorted(k for k in values if k not in controller and k != 'law')
    if unknown:
        raise GainsError(
            f'{path}: {", ".join(unknown)} {"is not a" if len(unknown) == 1 else "are not"} '
            f'{CONTROLLER} parameter{"" if len(unknown) == 1 else "s"}'
        )
    return values


def tuned_dir() -> Path:
    """``config/gains`` of the workspace (``$HELI_FTC_ROOT``, else the current folder)."""
    root = os.environ.get('HELI_FTC_ROOT')
    for base in ([Path(root)] if root else []) + [Path.cwd()]:
        if (base / 'config' / 'gains').is_dir():
            return base / 'config' / 'gains'
    return Path('config/gains')


def tuned_files(laws: Iterable[str], folder: str | os.PathLike | None = None) -> list[Path]:
    """The committed overlays ``<folder>/<law>.yaml`` of ``laws`` that exist
    (``folder``: :func:`tuned_dir`).

    Raises:
        GainsError: none of them exists (``make tune`` writes them).
    """
    folder = tuned_dir() if folder is None else Path(folder)
    laws = list(laws)
    found = [folder / f'{law}.yaml' for law in laws if (folder / f'{law}.yaml').is_file()]
    if not found:
        raise GainsError(
            f'--tuned: no overlay for {", ".join(laws)} in {folder} (make tune writes them)'
        )
    return found


def gains_by_law(
    paths: Sequence[str | os.PathLike],
    laws: Sequence[str],
    controller: Mapping[str, Any],
    *,
    strict: bool = True,
) -> dict[str, dict[str, Any]]:
    """Law -> ``{'values': parameters over controller.yaml's, 'files': [paths]}``.

    A file that sets ``law`` applies to that law; one without ``law`` to every law of
    ``laws`` (as the controller, which would run its own law with them). Several files for a
    law are merged in their order, as repeated ``--params-file`` arguments are.

    Args:
        strict: a file whose ``law`` is not in ``laws`` is an error (its gains would go
            unused); False skips it (``--tuned``: the overlays of the laws not studied).

    Raises:
        GainsError: as :func:`load_gains_file`, or a law outside ``laws`` (``strict``).
    """
    out: dict[str, dict[str, Any]] = {}
    for p in paths:
        values = load_gains_file(p, controller)
        law = values.pop('law', None)
        targets = list(laws) if law is None else [str(law)]
        if law is not None and law not in laws:
            if strict:
                raise GainsError(
                    f'{p} sets law {law}, which this run does not run (laws: {", ".join(laws)})'
                )
            continue
        for t in targets:
            entry = out.setdefault(t, {'values': {}, 'files': []})
            entry['values'].update(values)
            entry['files'].append(str(p))
    return out


def describe_gains(gains: Mapping[str, Mapping[str, Any]], laws: Sequence[str]) -> list[str]:
    """One line per law: which gains it runs (the files and their values, or the defaults)."""
    lines = []
    for law in laws:
        g = gains.get(law)
        if not g:
            lines.append(f'{law}: controller.yaml defaults')
            continue
        vals = ', '.join(f'{k} {_short(v)}' for k, v in g['values'].items())
        lines.append(f'{law}: {" + ".join(g["files"])} ({vals or "no gains"})')
    return lines


def _short(v) -> str:
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_short(x) for x in v) + ']'
    if isinstance(v, float):
        return f'{v:.4g}'
    return str(v)
