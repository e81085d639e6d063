"""Every import of a package is declared where its users install it from (pure: ast and XML).

For each ament_python ``heli_*`` package, every ``import``/``from ... import`` of its module
folder (module level, inside functions, and inside ``try/except ImportError``: the optional
ones, noted as such) is classified: the standard library (``sys.stdlib_module_names``), the
package itself, another ``heli_*`` package (a ``<depend>``/``<exec_depend>`` of package.xml), or
an entry of ``deps_table.IMPORTS``: a ROS package (its rosdep key in package.xml), or a PyPI
library (its rosdep key in package.xml, or a ``<!-- no rosdep key: DIST ... -->`` comment where
rosdistro has none, and its distribution in setup.py's ``install_requires``).

Fails, naming the package, the module and the import, on an import that is not declared in
package.xml or setup.py, on one that the table does not classify, and on a stale declaration:
a package.xml dependency, a no-rosdep-key comment or an ``install_requires`` entry that no
module imports (``deps_table.USED_WITHOUT_IMPORT`` names the few needed otherwise), a
``test_depend`` that the package's own tests (``<package>/test/``: none here, the suite is the
top-level test/) do not import. Also checks the format 3 order of the dependency tags and, for
the CMake interface package, that what its CMakeLists.txt and .msg/.srv files use is declared.
The checker is tested on a small made-up workspace, so it is known to find each of these.
"""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import deps_table

ROOT = Path(__file__).resolve().parents[2]
TABLE = 'test/workspace/deps_table.py'

#: Dependency tags of package.xml format 3, in the order they are written.
ORDER = (
    'buildtool_depend',
    'build_depend',
    'build_export_depend',
    'depend',
    'exec_depend',
    'test_depend',
)
RUN = ('depend', 'build_depend', 'build_export_depend', 'exec_depend')
_IMPORT_ERRORS = {'ImportError', 'ModuleNotFoundError'}
_NO_KEY = re.compile(r'no rosdep key:\s*([A-Za-z0-9][A-Za-z0-9._-]*)')


@dataclass(frozen=True)
class Use:
    """One imported module: dotted name as written, ``path:line``, optional (try/except)."""

    module: str
    where: str
    optional: bool

    def __str__(self) -> str:
        opt = ' (optional: inside try/except ImportError)' if self.optional else ''
        return f'{self.where}: import {self.module}{opt}'


@dataclass
class Manifest:
    """What a package.xml declares."""

    build_type: str
    tags: list[tuple[str, str]]  # (tag, key) of every dependency tag, in file order
    no_key: list[str]  # distributions named by <!-- no rosdep key: DIST --> comments
    groups: list[str] = field(default_factory=list)

    def keys(self, *tags: str) -> set[str]:
        return {k for t, k in self.tags if t in tags}


def read_manifest(folder: Path) -> Manifest:
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.parse(folder / 'package.xml', parser).getroot()
    tags, no_key = [], []
    for e in root:
        if e.tag is ET.Comment:
            no_key += _NO_KEY.findall(e.text or '')
        elif e.tag in ORDER:
            tags.append((e.tag, (e.text or '').strip()))
    return Manifest(
        build_type=(root.findtext('export/build_type') or '').strip(),
        tags=tags,
        no_key=no_key,
        groups=[(e.text or '').strip() for e in root.iter('member_of_group')],
    )


def packages(root: Path) -> dict[str, Path]:
    """``{name: package folder}`` of every ``heli_*`` package (a folder with a package.xml)."""
    return {
        ET.parse(xml).getroot().findtext('name'): xml.parent
        for xml in sorted(root.glob('heli_*/package.xml'))
    }


def _imports(stmts: list[ast.stmt], rel: Path, optional: bool, out: list[Use]) -> None:
    """The imports of a statement list and of the statements nested in it (no expression
    holds an import statement, so only the statement lists are walked)."""
    for s in stmts:
        if isinstance(s, ast.Import):
            out += [Use(a.name, f'{rel}:{s.lineno}', optional) for a in s.names]
        elif isinstance(s, ast.ImportFrom) and s.level == 0 and s.module:
            out.append(Use(s.module, f'{rel}:{s.lineno}', optional))
        guarded = optional
        if isinstance(s, (ast.Try, ast.TryStar)):
            caught = {
                n.id
                for h in s.handlers
                if h.type is not None
                for n in ast.walk(h.type)
                if isinstance(n, ast.Name)
            }
            guarded = optional or bool(caught & _IMPORT_ERRORS)
            for h in s.handlers:
                _imports(h.body, rel, optional, out)
        _imports(getattr(s, 'body', []), rel, guarded, out)
        for name in ('orelse', 'finalbody'):
            _imports(getattr(s, name, []), rel, optional, out)
        for case in getattr(s, 'cases', []):
            _imports(case.body, rel, optional, out)


def scan(folder: Path, rel_to: Path) -> list[Use]:
    """Every absolute import of the ``.py`` files under ``folder``."""
    uses: list[Use] = []
    for path in sorted(folder.rglob('*.py')):
        tree = ast.parse(path.read_text(), filename=str(path))
        _imports(tree.body, path.relative_to(rel_to), False, uses)
    return uses


def classify(module: str, table: dict) -> tuple[str, tuple[str | None, str | None] | None]:
    """``(kind, table entry)``: kind 'stdlib', 'heli' or 'table' (entry None: not in it)."""
    top = module.split('.')[0]
    if top in sys.stdlib_module_names:
        return 'stdlib', None
    if top.startswith('heli_'):
        return 'heli', None
    parts = module.split('.')
    for n in range(len(parts), 0, -1):
        entry = table.get('.'.join(parts[:n]))
        if entry is not None:
            return 'table', entry
    return 'table', None


def install_requires(setup_py: Path) -> list[str]:
    """The literal ``install_requires`` of a setup.py, without version specifiers."""
    tree = ast.parse(setup_py.read_text(), filename=str(setup_py))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'setup':
            for kw in node.keywords:
                if kw.arg == 'install_requires':
                    reqs = ast.literal_eval(kw.value)
                    return [re.match(r'[A-Za-z0-9._-]+', r).group(0) for r in reqs]
    return []


def dist_key(name: str) -> str:
    """A PyPI distribution name normalised (PEP 503)."""
    return re.sub(r'[-_.]+', '-', name).lower()


def _order(name: str, m: Manifest) -> list[str]:
    problems = []
    ranks = [ORDER.index(t) for t, _ in m.tags]
    for i in range(1, len(ranks)):
        if ranks[i] < ranks[i - 1]:
            t, k = m.tags[i]
            problems.append(
                f'{name}/package.xml: <{t}>{k}</{t}> after <{m.tags[i - 1][0]}>: '
                f'write the dependency tags in the order {", ".join(ORDER)}'
            )
    seen = set()
    for t, k in m.tags:
        if (t, k) in seen:
            problems.append(f'{name}/package.xml: <{t}>{k}</{t}> twice')
        seen.add((t, k))
    return problems


def check_python_package(
    name: str,
    folder: Path,
    uses: list[Use],
    table: dict,
    used_without_import: dict[str, str],
) -> list[str]:
    """Every problem of an ament_python package's declarations (``uses``: its module folder's
    imports), one line each."""
    problems = []
    m = read_manifest(folder)
    problems += _order(name, m)
    run = m.keys(*RUN)
    reqs = install_requires(folder / 'setup.py')
    xml_needs: dict[str, list[Use]] = {}
    pip_needs: dict[str, tuple[str, list[Use]]] = {}  # normalised dist -> (dist, uses)
    no_key_needs: dict[str, list[Use]] = {}
    for use in uses:
        kind, entry = classify(use.module, table)
        top = use.module.split('.')[0]
        if kind == 'stdlib' or top == name:
            continue
        if kind == 'heli':
            xml_needs.setdefault(top, []).append(use)
            continue
        if entry is None:
            problems.append(
                f'{name}: {use}: not in {TABLE} IMPORTS: classify it '
                '(rosdep key, PyPI distribution)'
            )
            continue
        key, dist = entry
        if key:
            xml_needs.setdefault(key, []).append(use)
        else:
            no_key_needs.setdefault(dist_key(dist), []).append(use)
        if dist:
            pip_needs.setdefault(dist_key(dist), (dist, []))[1].append(use)

    for key, found in sorted(xml_needs.items()):
        if key not in run:
            problems.append(
                f'{name}: {found[0]}: not declared in {name}/package.xml '
                f'(<exec_depend>{key}</exec_depend>; {len(found)} import(s))'
            )
    written = {dist_key(d) for d in m.no_key}
    for dist, found in sorted(no_key_needs.items()):
        if dist not in written:
            problems.append(
                f'{name}: {found[0]}: rosdistro has no rosdep key for {pip_needs[dist][0]}: '
                f'{name}/package.xml must say so (<!-- no rosdep key: {pip_needs[dist][0]} -->)'
            )
    have = {dist_key(r) for r in reqs}
    for dist, (spelled, found) in sorted(pip_needs.items()):
        if dist not in have:
            problems.append(
                f'{name}: {found[0]}: not declared in {name}/setup.py '
                f"(install_requires '{spelled}')"
            )

    for key in sorted(run):
        if key in used_without_import:
            if key in xml_needs:
                problems.append(
                    f'{name}: {key} is imported ({xml_needs[key][0].where}): drop it from '
                    f'USED_WITHOUT_IMPORT in {TABLE}'
                )
        elif key not in xml_needs:
            problems.append(
                f'{name}/package.xml declares {key}, which no module of {name} imports (stale; '
                f'or name it in USED_WITHOUT_IMPORT of {TABLE} with the reason it is needed)'
            )
    for key in sorted(set(used_without_import) - run):
        problems.append(
            f'{name}: {key} is needed ({used_without_import[key]}) but not declared in '
            f'{name}/package.xml'
        )
    for d in sorted(written - set(no_key_needs)):
        problems.append(
            f'{name}/package.xml: "no rosdep key: {d}" comment, but no module of {name} '
            f'imports {d} without a rosdep key (stale)'
        )
    for r in reqs:
        if dist_key(r) == 'setuptools' or dist_key(r) in pip_needs:
            continue
        why = (
            'a workspace package: package.xml only'
            if r.startswith('heli_')
            else f'no module of {name} imports it'
        )
        problems.append(f'{name}/setup.py install_requires {r!r}: {why} (stale)')

    test_keys = set()
    if (folder / 'test').is_dir():
        for use in scan(folder / 'test', folder.parent):
            kind, entry = classify(use.module, table)
            if kind == 'table' and entry and entry[0]:
                test_keys.add(entry[0])
    for key in sorted(m.keys('test_depend') - test_keys):
        problems.append(
            f'{name}/package.xml: <test_depend>{key}</test_depend>, which no test of '
            f'{name}/test/ imports (stale: the suite is the top-level test/)'
        )
    return problems


def _msg_packages(folder: Path) -> dict[str, str]:
    """``{package: first use}`` of the ``pkg/Type`` field types of the .msg/.srv/.action."""
    out: dict[str, str] = {}
    for path in sorted(folder.glob('*/*')):
        if path.suffix not in ('.msg', '.srv', '.action'):
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            m = re.match(r'\s*([A-Za-z_]\w*)/\w+', line.split('#')[0])
            if m:
                out.setdefault(m.group(1), f'{path.relative_to(folder.parent)}:{n}')
    return out


def check_interface_package(name: str, folder: Path) -> list[str]:
    """What a CMake interface package uses is declared (and nothing else)."""
    problems = []
    m = read_manifest(folder)
    problems += _order(name, m)
    build = m.keys('buildtool_depend', 'build_depend', 'depend')
    cmake = (folder / 'CMakeLists.txt').read_text()
    found = re.findall(r'find_package\(\s*(\w+)', cmake)
    for pkg in found:
        if pkg not in build:
            problems.append(
                f'{name}: CMakeLists.txt find_package({pkg}) but {name}/package.xml does not '
                f'declare {pkg} (<buildtool_depend> or <depend>)'
            )
    types = _msg_packages(folder)
    for pkg, where in sorted(types.items()):
        if pkg not in m.keys('depend') and not (
            pkg in m.keys('build_depend') and pkg in m.keys('exec_depend')
        ):
            problems.append(f'{name}: {where} uses {pkg} but <depend>{pkg}</depend> is missing')
    for t, k in m.tags:
        if t in ('buildtool_depend', 'build_depend', 'depend') and k not in found + list(types):
            problems.append(f'{name}/package.xml: <{t}>{k}</{t}>: CMakeLists.txt does not use it')
    if types or found:
        if 'rosidl_default_runtime' not in m.keys('exec_depend'):
            problems.append(f'{name}: <exec_depend>rosidl_default_runtime</exec_depend> missing')
        if 'rosidl_interface_packages' not in m.groups:
            problems.append(
                f'{name}: <member_of_group>rosidl_interface_packages</member_of_group> missing'
            )
    return problems


def check_workspace(
    root: Path,
    table: dict | None = None,
    used_without_import: dict | None = None,
) -> list[str]:
    """Every problem found, one line each (empty: every package declares what it imports)."""
    table = deps_table.IMPORTS if table is None else table
    uwi = deps_table.USED_WITHOUT_IMPORT if used_without_import is None else used_without_import
    problems = []
    pkgs = packages(root)
    used_entries = set()
    for name, folder in pkgs.items():
        build_type = read_manifest(folder).build_type
        if build_type == 'ament_cmake':
            problems += check_interface_package(name, folder)
            continue
        if build_type != 'ament_python':
            problems.append(f'{name}: build_type {build_type!r} is neither checked kind')
            continue
        uses = scan(folder / name, root)
        problems += check_python_package(name, folder, uses, table, uwi.get(name, {}))
        for use in uses:
            parts = use.module.split('.')
            used_entries.update('.'.join(parts[:n]) for n in range(1, len(parts) + 1))
    for imp, (key, dist) in sorted(table.items()):
        if imp not in used_entries:
            problems.append(f'{TABLE}: {imp} is imported by no package (stale entry)')
        if key is None and dist is None:
            problems.append(f'{TABLE}: {imp} has neither a rosdep key nor a PyPI distribution')
    for name in sorted(set(uwi) - set(pkgs)):
        problems.append(f'{TABLE}: USED_WITHOUT_IMPORT names {name}, which is no package')
    return problems


def test_every_import_is_declared_in_package_xml_and_setup_py_and_nothing_stale():
    problems = check_workspace(ROOT)
    assert not problems, '\n'.join(problems)


def test_the_table_classifies_only_third_party_names():
    for imp, (key, dist) in deps_table.IMPORTS.items():
        top = imp.split('.')[0]
        assert top not in sys.stdlib_module_names and not top.startswith('heli_'), imp
        if dist is None:  # a ROS package: its rosdep key is its name
            assert key == imp, imp
        else:
            assert key is None or key.startswith('python3-'), imp
    assert 'setuptools' not in deps_table.IMPORTS


# --- the checker on a made-up workspace -------------------------------------------------------


def _package(root: Path, name: str, xml: str, requires: list[str], files: dict[str, str]):
    folder = root / name
    (folder / name).mkdir(parents=True)
    (folder / 'package.xml').write_text(
        f'<package format="3"><name>{name}</name>{xml}'
        '<export><build_type>ament_python</build_type></export></package>'
    )
    (folder / 'setup.py').write_text(
        f'from setuptools import setup\nsetup(install_requires={requires!r})\n'
    )
    for fname, text in files.items():
        (folder / name / fname).write_text(text)


def test_the_check_finds_undeclared_unclassified_and_stale_dependencies(tmp_path):
    table = {
        'numpy': ('python3-numpy', 'numpy'),
        'rosbags': (None, 'rosbags'),
        'ruamel.yaml': ('python3-ruamel.yaml', 'ruamel.yaml'),
        'scipy': ('python3-scipy', 'scipy'),  # imported by nobody
    }
    _package(
        tmp_path,
        'heli_low',
        '<exec_depend>python3-numpy</exec_depend><exec_depend>rclpy</exec_depend>'
        '<!-- no rosdep key: rosbags (pip) -->',
        ['setuptools', 'numpy>=2', 'rosbags', 'heli_other'],
        {
            '__init__.py': 'import os\nimport numpy as np\nfrom heli_low import core\n',
            'core.py': 'def f():\n    try:\n        import rosbags.rosbag2\n'
            '    except ImportError:\n        pass\n',
        },
    )
    _package(
        tmp_path,
        'heli_high',
        '<exec_depend>heli_low</exec_depend><exec_depend>heli_gone</exec_depend>'
        '<buildtool_depend>ament_python</buildtool_depend>'
        '<exec_depend>python3-yaml</exec_depend><test_depend>python3-pytest</test_depend>'
        '<!-- no rosdep key: optuna -->',
        ['setuptools'],
        {
            'api.py': 'import yaml\nimport numpy\nfrom ruamel.yaml import YAML\n'
            'import heli_low\nimport heli_mid.x\nimport mystery.sub\n',
        },
    )
    excused = {'heli_high': {'heli_gone': 'runs it'}, 'heli_low': {'rclpy': 'a reason'}}
    problems = check_workspace(tmp_path, table, excused)
    text = '\n'.join(problems)
    expected = [
        # heli_low declares numpy, rosbags (no key: the comment) both ways, rclpy is excused
        "heli_low/setup.py install_requires 'heli_other': a workspace package: package.xml only",
        'heli_high/package.xml: <buildtool_depend>ament_python</buildtool_depend> after '
        '<exec_depend>',
        'heli_high: heli_high/heli_high/api.py:1: import yaml: not in test/workspace/deps_table',
        'heli_high: heli_high/heli_high/api.py:6: import mystery.sub: not in test/workspace/',
        'heli_high: heli_high/heli_high/api.py:5: import heli_mid.x: not declared in '
        'heli_high/package.xml (<exec_depend>heli_mid</exec_depend>',
        'heli_high: heli_high/heli_high/api.py:2: import numpy: not declared in '
        'heli_high/package.xml (<exec_depend>python3-numpy</exec_depend>',
        'heli_high: heli_high/heli_high/api.py:3: import ruamel.yaml: not declared in '
        'heli_high/package.xml (<exec_depend>python3-ruamel.yaml</exec_depend>',
        'heli_high: heli_high/heli_high/api.py:2: import numpy: not declared in '
        "heli_high/setup.py (install_requires 'numpy')",
        'heli_high: heli_high/heli_high/api.py:3: import ruamel.yaml: not declared in '
        "heli_high/setup.py (install_requires 'ruamel.yaml')",
        'heli_high/package.xml declares python3-yaml, which no module of heli_high imports',
        'heli_high/package.xml: "no rosdep key: optuna" comment, but no module',
        'heli_high/package.xml: <test_depend>python3-pytest</test_depend>, which no test',
        'test/workspace/deps_table.py: scipy is imported by no package (stale entry)',
    ]
    for line in expected:
        assert line in text, f'{line!r} not in\n{text}'
    assert 'heli_gone' not in text and 'rclpy' not in text  # excused: used without an import
    assert len(problems) == len(expected), text

    # an optional import is one to declare too; a missing no-key comment is found
    (tmp_path / 'heli_low' / 'package.xml').write_text(
        '<package format="3"><name>heli_low</name><exec_depend>python3-numpy</exec_depend>'
        '<export><build_type>ament_python</build_type></export></package>'
    )
    text = '\n'.join(check_workspace(tmp_path, table, {}))
    assert (
        'heli_low: heli_low/heli_low/core.py:3: import rosbags.rosbag2 (optional: inside '
        'try/except ImportError): rosdistro has no rosdep key for rosbags' in text
    ), text


def test_the_check_of_the_interface_package(tmp_path):
    folder = tmp_path / 'heli_msgs'
    (folder / 'msg').mkdir(parents=True)
    (folder / 'msg' / 'A.msg').write_text('# a comment naming x/Y\nstd_msgs/Header header\nB b\n')
    (folder / 'CMakeLists.txt').write_text(
        'find_package(ament_cmake REQUIRED)\nfind_package(rosidl_default_generators REQUIRED)\n'
    )
    (folder / 'package.xml').write_text(
        '<package format="3"><name>heli_msgs</name>'
        '<buildtool_depend>ament_cmake</buildtool_depend><depend>geometry_msgs</depend>'
        '<export><build_type>ament_cmake</build_type></export></package>'
    )
    text = '\n'.join(check_workspace(tmp_path, {}, {}))
    for line in (
        'heli_msgs: CMakeLists.txt find_package(rosidl_default_generators) but',
        'heli_msgs: heli_msgs/msg/A.msg:2 uses std_msgs but <depend>std_msgs</depend> is missing',
        'heli_msgs/package.xml: <depend>geometry_msgs</depend>: CMakeLists.txt does not use it',
        '<exec_depend>rosidl_default_runtime</exec_depend> missing',
        '<member_of_group>rosidl_interface_packages</member_of_group> missing',
    ):
        assert line in text, f'{line!r} not in\n{text}'
    assert 'x/Y' not in text and 'uses x' not in text
