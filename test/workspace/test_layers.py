"""The packages' layers run one way: read every package's imports (ast) and its package.xml.

Fails on a ``heli_*`` import (at module level or inside a function) that the importing package's
package.xml does not declare (``depend`` or ``exec_depend``), on a cycle among the packages
(by their imports or by their declarations) or among the modules of one package, on an
``except ImportError`` around a ``heli_*`` import (a compatibility fallback) and on
``from heli_... import *`` (a re-export shim).
The checker itself is tested on a small made-up workspace, so it is known to find each of these.
"""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_IMPORT_ERRORS = {'ImportError', 'ModuleNotFoundError'}


def packages(root: Path) -> dict[str, Path]:
    """``{name: package folder}`` of every ``heli_*`` package (a folder with a package.xml)."""
    out = {}
    for xml in sorted(root.glob('heli_*/package.xml')):
        name = ET.parse(xml).getroot().findtext('name')
        out[name] = xml.parent
    return out


def declared(folder: Path) -> set[str]:
    """The ``heli_*`` packages a package.xml declares for run time."""
    root = ET.parse(folder / 'package.xml').getroot()
    return {
        e.text.strip()
        for tag in ('depend', 'exec_depend')
        for e in root.iter(tag)
        if e.text and e.text.strip().startswith('heli_')
    }


def _modules(node: ast.AST) -> list[str]:
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
        return [node.module]
    return []


def _heli(module: str) -> str | None:
    top = module.split('.')[0]
    return top if top.startswith('heli_') else None


def scan(name: str, folder: Path) -> tuple[dict[str, list[str]], list[str]]:
    """``({imported heli package: [where]}, [fallbacks and shims])`` of the package's Python."""
    uses: dict[str, list[str]] = {}
    bad: list[str] = []
    for path in sorted((folder / name).rglob('*.py')):
        rel = path.relative_to(folder.parent)
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            for module in _modules(node):
                dep = _heli(module)
                if dep and dep != name:
                    uses.setdefault(dep, []).append(f'{rel}:{node.lineno}')
                if (
                    dep
                    and isinstance(node, ast.ImportFrom)
                    and any(a.name == '*' for a in node.names)
                ):
                    bad.append(f'{rel}:{node.lineno}: `from {module} import *` (a re-export shim)')
            if isinstance(node, ast.Try):
                guarded = [
                    m
                    for stmt in node.body
                    for sub in ast.walk(stmt)
                    for m in _modules(sub)
                    if _heli(m)
                ]
                caught = {
                    n.id
                    for h in node.handlers
                    if h.type is not None
                    for n in ast.walk(h.type)
                    if isinstance(n, ast.Name)
                }
                if guarded and caught & _IMPORT_ERRORS:
                    bad.append(
                        f'{rel}:{node.lineno}: except ImportError around an import of '
                        f'{guarded[0]} (a compatibility fallback)'
                    )
    return uses, bad


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph as ``[a, b, ..., a]``, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return path[path.index(m) :] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        path.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def module_graph(name: str, folder: Path) -> dict[str, set[str]]:
    """``{module: modules of the same package it imports}`` (at module level or inside a
    function: a lazy import that dodges a loop is still a loop)."""
    graph: dict[str, set[str]] = {}
    for path in sorted((folder / name).rglob('*.py')):
        module = '.'.join(path.relative_to(folder).with_suffix('').parts)
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            deps.update(m for m in _modules(node) if m.startswith(name + '.'))
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == name:
                deps.update(f'{name}.{a.name}' for a in node.names)
        graph[module] = deps - {module}
    return graph


def check_workspace(root: Path) -> list[str]:
    """Every problem found, one line each (empty: the layers are fine)."""
    problems: list[str] = []
    pkgs = packages(root)
    imports: dict[str, set[str]] = {}
    declarations: dict[str, set[str]] = {}
    for name, folder in pkgs.items():
        uses, bad = scan(name, folder)
        problems += bad
        declarations[name] = declared(folder)
        imports[name] = set(uses)
        for dep, where in sorted(uses.items()):
            if dep not in declarations[name]:
                problems.append(
                    f'{name} imports {dep} ({", ".join(where)}) but its package.xml '
                    'does not declare it'
                )
    for what, graph in (('imports', imports), ('package.xml declarations', declarations)):
        cycle = find_cycle(graph)
        if cycle:
            problems.append(f'cycle in the {what}: {" -> ".join(cycle)}')
    return problems


def test_every_heli_import_is_declared_and_the_layers_have_no_cycle():
    problems = check_workspace(ROOT)
    assert not problems, '\n'.join(problems)


def test_no_package_has_a_cycle_among_its_own_modules():
    """E.g. heli_experiment's cli.py and remote.py once imported each other (one lazily)."""
    cycles = {
        name: find_cycle(module_graph(name, folder)) for name, folder in packages(ROOT).items()
    }
    assert not {k: v for k, v in cycles.items() if v}, cycles


def test_the_model_is_the_bottom_layer_and_the_controller_does_not_need_the_simulator():
    pkgs = packages(ROOT)
    uses, _ = scan('heli_model', pkgs['heli_model'])
    assert uses == {}
    assert declared(pkgs['heli_model']) == set()
    ctl, _ = scan('heli_smc_controller', pkgs['heli_smc_controller'])
    assert 'heli_model' in ctl and 'heli_fdi' in ctl and 'heli_sim_node' not in ctl
    assert 'heli_sim_node' not in declared(pkgs['heli_smc_controller'])
    fdi, _ = scan('heli_fdi', pkgs['heli_fdi'])
    assert not {'heli_smc_controller', 'heli_sim_node', 'heli_robustness'} & set(fdi)


def test_the_dashboard_is_a_viewer_that_nothing_depends_on():
    """heli_dashboard reads the graph through heli_common and calls the injector's parser
    (heli_fault_injector.request): it imports no node of the loop, and no package imports it."""
    pkgs = packages(ROOT)
    uses, _ = scan('heli_dashboard', pkgs['heli_dashboard'])
    assert set(uses) <= {'heli_common', 'heli_interfaces', 'heli_fault_injector'}, uses
    assert set(uses['heli_fault_injector']) and all(
        'heli_dashboard/heli_dashboard/' in w for w in uses['heli_fault_injector']
    )
    loop_modules = ('injector_node', 'sim_node', 'controller_node')
    for path in (pkgs['heli_dashboard'] / 'heli_dashboard').rglob('*.py'):
        text = path.read_text()
        assert not any(m in text for m in loop_modules), path
    for name, folder in pkgs.items():
        if name != 'heli_dashboard':
            assert 'heli_dashboard' not in scan(name, folder)[0], name
            assert 'heli_dashboard' not in declared(folder), name


def test_the_pure_studies_do_not_import_the_graph_runner():
    """heli_montecarlo and heli_tune read scenarios from heli_campaign, a pure package with no
    heli_* dependency and no rclpy, never from heli_experiment (which runs ROS graphs)."""
    pkgs = packages(ROOT)
    for name in ('heli_robustness', 'heli_tune'):
        uses, _ = scan(name, pkgs[name])
        assert 'heli_experiment' not in uses, (name, uses.get('heli_experiment'))
        assert 'heli_experiment' not in declared(pkgs[name]), name
        assert 'heli_campaign' in uses, name
    uses, _ = scan('heli_campaign', pkgs['heli_campaign'])
    assert uses == {} and declared(pkgs['heli_campaign']) == set()
    for path in (pkgs['heli_campaign'] / 'heli_campaign').rglob('*.py'):
        tree = ast.parse(path.read_text(), filename=str(path))
        mods = [m for node in ast.walk(tree) for m in _modules(node)]
        assert not [m for m in mods if m.split('.')[0] == 'rclpy'], path


def _imports(folder: Path, name: str) -> list[tuple[str, str]]:
    """``(module imported, where)`` of every import of a package's Python."""
    out = []
    for path in sorted((folder / name).rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            out += [(m, f'{path.name}:{node.lineno}') for m in _modules(node)]
    return out


#: rosbags' public modules (what its packages' ``__init__`` export); the rest are internals
_ROSBAGS_PUBLIC = {'rosbags.rosbag2', 'rosbags.interfaces', 'rosbags.typesys', 'rosbags.highlevel'}


def test_bags_are_heli_bag_a_pure_bottom_layer_on_rosbags_public_api():
    """heli_bag (issue 24 item 2): no heli_* import and no rclpy, only heli_interfaces' .msg
    files declared; heli_record, heli_score and heli_play read and write bags through it
    (heli_score no longer depends on the recorder's package; heli_score and heli_play import no
    rosbags at all); nothing imports rosbags' internals (``storage_mcap``, ``metadata``, ...)."""
    pkgs = packages(ROOT)
    uses, _ = scan('heli_bag', pkgs['heli_bag'])
    assert uses == {}, uses
    assert declared(pkgs['heli_bag']) == {'heli_interfaces'}
    mods = _imports(pkgs['heli_bag'], 'heli_bag')
    assert not [m for m, _ in mods if m.split('.')[0] == 'rclpy']
    for name in ('heli_record', 'heli_score', 'heli_play'):
        assert 'heli_bag' in scan(name, pkgs[name])[0], name
    assert 'heli_record' not in scan('heli_score', pkgs['heli_score'])[0]
    assert 'heli_record' not in declared(pkgs['heli_score'])
    for name in ('heli_score', 'heli_play'):
        got = [w for m, w in _imports(pkgs[name], name) if m.split('.')[0] == 'rosbags']
        assert not got, (name, got)
    for name, folder in pkgs.items():
        private = [
            (m, w)
            for m, w in _imports(folder, name)
            if m.startswith('rosbags.') and m not in _ROSBAGS_PUBLIC
        ]
        assert not private, (name, private)


def _package(root: Path, name: str, deps: list[str], files: dict[str, str]) -> None:
    folder = root / name
    (folder / name).mkdir(parents=True)
    depends = ''.join(f'<exec_depend>{d}</exec_depend>' for d in deps)
    (folder / 'package.xml').write_text(
        f'<package format="3"><name>{name}</name>{depends}</package>'
    )
    for fname, text in files.items():
        (folder / name / fname).write_text(text)


def test_the_check_finds_undeclared_imports_cycles_fallbacks_and_shims(tmp_path):
    _package(
        tmp_path,
        'heli_low',
        [],
        {
            '__init__.py': '',
            'core.py': 'def f():\n    from heli_high.api import g  # lazy and undeclared\n',
            'shim.py': 'from heli_high.api import *\n',
        },
    )
    _package(
        tmp_path,
        'heli_high',
        ['heli_low'],
        {
            'api.py': 'try:\n    from heli_low.core import f\nexcept ImportError:\n    f = None\n',
        },
    )
    problems = check_workspace(tmp_path)
    text = '\n'.join(problems)
    assert 'heli_low imports heli_high (heli_low/heli_low/core.py:2, ' in text
    assert 'cycle in the imports: heli_high -> heli_low -> heli_high' in text
    assert 'heli_high/heli_high/api.py:1: except ImportError around an import of heli_low' in text
    assert 'heli_low/heli_low/shim.py:1: `from heli_high.api import *`' in text
    assert 'cycle in the package.xml' not in text  # the declarations alone are one way
    assert len(problems) == 4, text
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': set()}) is None


def test_the_module_graph_sees_a_lazy_import_loop(tmp_path):
    _package(
        tmp_path,
        'heli_low',
        [],
        {
            'cli.py': 'from heli_low.remote import run\n',
            'remote.py': 'def run():\n    from heli_low import cli  # lazy\n',
        },
    )
    graph = module_graph('heli_low', tmp_path / 'heli_low')
    assert graph == {'heli_low.cli': {'heli_low.remote'}, 'heli_low.remote': {'heli_low.cli'}}
    assert find_cycle(graph) == ['heli_low.cli', 'heli_low.remote', 'heli_low.cli']
