"""heli_sim_node (lockstep) + heli_smc_controller across processes, no injector: the controller's
input remapped to /heli/joint_states, the sim's command input to /heli/voltage_cmd."""

from __future__ import annotations

import numpy as np
import pytest

from heli_common.wire.conversions import stamp_to_ns

pytestmark = pytest.mark.ros


def test_lockstep_step_response_settles(graph, probe):
    from sensor_msgs.msg import JointState

    from heli_interfaces.msg import MotorVoltages

    truth = probe.collect(JointState, '/heli/ground_truth', qos=2000)
    cmds: list = []
    cmd_sub = probe.node.create_subscription(MotorVoltages, '/heli/voltage_cmd', cmds.append, 2000)
    # the controller first, and the sim only once the probe is matched with the controller's
    # command publisher; the sim's first sample waits for a reader of its ground truth (the
    # probe) and of its joint states (the controller): the loop cannot run ahead of discovery
    ctrl = graph.start(
        'heli_smc_controller',
        '--ros-args',
        '-r',
        '/heli/measured_joint_states:=/heli/joint_states',
        params={'use_sim_time': True},
    )
    assert probe.spin_until(lambda: cmd_sub.get_publisher_count() >= 1, 60), ctrl.output()
    sim = graph.start(
        'heli_sim_node',
        '--ros-args',
        '-r',
        '/heli/motor_voltages:=/heli/voltage_cmd',
        params={
            'mode': 'lockstep',
            'stop_time': 4.5,
            'lockstep.min_subscribers': 1,
            'lockstep.timeout': 3.0,
        },
    )  # generous: 2 cores shared by the team
    assert probe.spin_until(lambda: len(truth) > 0, 60), sim.output()
    done = lambda: truth and stamp_to_ns(truth[-1].header.stamp) >= 4_400_000_000  # noqa: E731
    assert probe.spin_until(done, 120), sim.output()[-2000:] + ctrl.output()[-2000:]
    t = np.array([stamp_to_ns(m.header.stamp) for m in truth]) * 1e-9
    x = np.array([list(m.position) for m in truth])
    late = t >= 4.0
    assert late.any()
    err = np.abs(x[late] - [1.0, 2.0]) / [1.0, 2.0]
    assert np.all(err < 0.02), f'not settled by 4 s: max relative error {err.max(axis=0)}'
    # every sample was answered in time: the sim never stepped on a held command
    assert 'lockstep: no command' not in sim.output()
    cmd_stamps = {stamp_to_ns(c.header.stamp) for c in cmds}
    assert min(cmd_stamps) == 0  # matched before the loop ran: every answer was seen
    assert {stamp_to_ns(m.header.stamp) for m in truth[:-5]} <= cmd_stamps
    assert sim.stop() == 0 and ctrl.stop() == 0
