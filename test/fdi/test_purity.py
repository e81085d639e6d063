"""The FDI cores (heli_fdi, the FDI study in heli_robustness, the controller's FDI mode) import
without rclpy (fresh interpreter)."""

import subprocess
import sys

import pytest

PURE = [
    'heli_fdi.fdi',
    'heli_fdi.compensation',
    'heli_fdi.metrics',
    'heli_fdi.fdi_msg',
    'heli_robustness.fdi_loop',
    'heli_robustness.fdi_eval',
    'heli_smc_controller.fdi_mode',
]


@pytest.mark.parametrize('module', PURE)
def test_core_does_not_import_rclpy(module):
    code = f"import sys, {module}; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
