"""heli_fdi's cores import without rclpy (fresh interpreter)."""
import subprocess
import sys

import pytest

PURE = ['heli_fdi.imu', 'heli_fdi.fdi', 'heli_fdi.compensation', 'heli_fdi.metrics',
        'heli_fdi.loop', 'heli_fdi.evaluate', 'heli_sim_node.imu',
        'heli_smc_controller.fdi_mode']


@pytest.mark.parametrize('module', PURE)
def test_core_does_not_import_rclpy(module):
    code = f"import sys, {module}; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
