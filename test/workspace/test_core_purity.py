"""The pure cores import without rclpy (checked in a fresh interpreter)."""

import subprocess
import sys

import pytest

PURE = [
    'heli_model.model',
    'heli_model.plant',
    'heli_model.imu',
    'heli_sim_node.defaults',
    'heli_sim_node.loop',
    'heli_sim_node.params',
    'heli_bag.source',
    'heli_bag.writer',
    'heli_bag.reindex',
    'heli_bag.read',
    'heli_bag.typestore',
    'heli_smc_controller.laws',
    'heli_smc_controller.reference',
    'heli_smc_controller.differentiator',
    'heli_smc_controller.core',
    'heli_smc_controller.remarks',
    'heli_fault_injector.faults',
    'heli_fault_injector.request',
    'heli_fault_injector.core',
    'heli_fault_injector.relay',
    'heli_fault_injector.params',
    'heli_dashboard.rig',
    'heli_dashboard.server',
    'heli_score.metrics',
    'heli_score.score',
    'heli_campaign.scenario',
    'heli_campaign.equal_effort',
    'heli_common.contract.params',
    'heli_common.system.rosenv',
    'heli_common.system.procs',
]


@pytest.mark.parametrize('module', PURE)
def test_pure_core_does_not_import_rclpy(module):
    code = f"import sys, {module}; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
