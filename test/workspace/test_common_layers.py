"""heli_common's layers (its ``__init__`` docstring): contract <- wire <- system <- runtime.

Each module of a layer imports heli_common only from its own layer or those before it; rclpy
only in ``runtime``; ROS message packages only in ``wire`` and ``runtime``; every module sits in
a layer. Imports inside functions count too. The checker is tested on a made-up package.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LAYERS = ('contract', 'wire', 'system', 'runtime')
RCLPY = ('rclpy', 'rcl_interfaces', 'rosidl_runtime_py')
MESSAGES = (
    'builtin_interfaces',
    'geometry_msgs',
    'heli_interfaces',
    'rosgraph_msgs',
    'sensor_msgs',
    'std_msgs',
)


def _imports(tree: ast.AST) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
            if node.module == 'heli_common':  # from heli_common import <layer>
                out += [(node.lineno, f'heli_common.{a.name}') for a in node.names]
    return out


def violations(package: Path) -> list[str]:
    """Breaches of the layer rule in ``package`` (the ``heli_common`` module folder)."""
    bad = []
    for path in sorted(package.rglob('*.py')):
        rel = path.relative_to(package)
        if len(rel.parts) == 1:
            if rel.name != '__init__.py':
                bad.append(f'{rel}: a module outside the layers {LAYERS}')
            continue
        layer = rel.parts[0]
        if layer not in LAYERS:
            bad.append(f'{rel}: {layer!r} is not a layer of {LAYERS}')
            continue
        rank = LAYERS.index(layer)
        for line, module in _imports(ast.parse(path.read_text(), filename=str(path))):
            parts = module.split('.')
            top = parts[0]
            if top == 'heli_common' and len(parts) > 1 and parts[1] in LAYERS:
                if LAYERS.index(parts[1]) > rank:
                    bad.append(f'{rel}:{line}: {layer} imports {module} (a later layer)')
            elif top in RCLPY and layer != 'runtime':
                bad.append(f'{rel}:{line}: {layer} imports {module} (rclpy: runtime only)')
            elif top in MESSAGES and layer not in ('wire', 'runtime'):
                bad.append(f'{rel}:{line}: {layer} imports {module} (messages: wire, runtime)')
    return bad


def test_heli_common_keeps_its_layers():
    package = ROOT / 'heli_common' / 'heli_common'
    assert {p.name for p in package.iterdir() if p.is_dir() and p.name != '__pycache__'} == set(
        LAYERS
    )
    assert violations(package) == []


def test_the_checker_finds_each_breach(tmp_path):
    pkg = tmp_path / 'heli_common'
    for layer in LAYERS:
        (pkg / layer).mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'loose.py').write_text('')
    (pkg / 'contract' / 'a.py').write_text('def f():\n    import rclpy\n')
    (pkg / 'contract' / 'b.py').write_text('from sensor_msgs.msg import Imu\n')
    (pkg / 'wire' / 'c.py').write_text('from heli_common.system.procs import x\n')
    (pkg / 'system' / 'd.py').write_text('from heli_common import runtime\n')
    (pkg / 'runtime' / 'ok.py').write_text('import rclpy\nfrom heli_common.wire import cdr\n')
    (pkg / 'wire' / 'ok.py').write_text('from sensor_msgs.msg import Imu\n')
    found = violations(pkg)
    assert len(found) == 5, found
    for what in ('loose.py', 'contract/a.py:2', 'contract/b.py:1', 'wire/c.py:1', 'system/d.py:1'):
        assert any(f.startswith(what) for f in found), (what, found)
