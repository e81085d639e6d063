"""Every console script sits where `ros2 run` looks
(install/<pkg>/lib/<pkg>/) and answers --help."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXECUTABLES = {
    'heli_sim_node': ['heli_sim_node'],
    'heli_smc_controller': ['heli_smc_controller'],
    'heli_fault_injector': ['heli_fault_injector', 'heli_fault'],
    'heli_record': ['heli_record'],
    'heli_play': ['heli_play'],
    'heli_score': ['heli_score'],
    'heli_experiment': ['heli_experiment'],
    'heli_robustness': ['heli_montecarlo', 'heli_fdi_eval'],
    'heli_fdi': ['heli_fdi_node'],
    'heli_tune': ['heli_tune'],
    'heli_dashboard': ['heli_dashboard'],
}
CASES = [(pkg, exe) for pkg, exes in EXECUTABLES.items() for exe in exes]


def _prefix(pkg):
    from ament_index_python.packages import get_package_prefix

    return Path(get_package_prefix(pkg))


@pytest.mark.parametrize('pkg,exe', CASES, ids=[e for _, e in CASES])
def test_executable_where_ros2_run_looks(pkg, exe):
    path = _prefix(pkg) / 'lib' / pkg / exe
    assert path.is_file() and os.access(path, os.X_OK), path
    # ros2 run lists executables of lib/<pkg>; on PATH after env.sh as a plain command too
    assert Path(os.popen(f'command -v {exe}').read().strip()) == path


@pytest.mark.parametrize('pkg,exe', CASES, ids=[e for _, e in CASES])
def test_executable_help(pkg, exe):
    out = subprocess.run([exe, '--help'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'usage' in out.stdout.lower()


def test_package_xml_installed_for_every_package():
    for pkg in [*EXECUTABLES, 'heli_interfaces', 'heli_common']:
        assert (_prefix(pkg) / 'share' / pkg / 'package.xml').is_file(), pkg


def test_test_module_basenames_are_unique():
    """pytest (rootdir-relative imports) refuses two test modules with one basename."""
    names = [p.name for p in (ROOT / 'test').rglob('test_*.py')]
    dup = sorted({n for n in names if names.count(n) > 1})
    assert not dup, f'rename: {dup}'
