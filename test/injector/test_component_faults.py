"""Component faults against the real heli_sim_node: its damping parameters really change, are
restored, and in lockstep the change lands exactly on the step that starts at the fault's start."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytestmark = pytest.mark.ros

B_NOM = (0.8, 0.318)


def _damping(probe, cli):
    from rcl_interfaces.srv import GetParameters

    fut = cli.call_async(GetParameters.Request(names=['damping.pitch', 'damping.yaw']))
    assert probe.spin_until(fut.done, timeout=10)
    return [v.double_value for v in fut.result().values]


def _inject(probe, cli, target, model, magnitude, start=0.0, duration=0.0):
    from heli_interfaces.msg import FaultDescription
    from heli_interfaces.srv import InjectFault

    fut = cli.call_async(
        InjectFault.Request(
            fault=FaultDescription(
                target=target,
                model=model,
                magnitude=list(magnitude),
                start=start,
                duration=duration,
            )
        )
    )
    assert probe.spin_until(fut.done, timeout=10)
    return fut.result()


def test_component_fault_sets_and_restores_the_sims_damping(graph, probe):
    from rcl_interfaces.srv import GetParameters

    from heli_interfaces.srv import ClearFaults, InjectFault

    sim = graph.start('heli_sim_node')
    inj = graph.start('heli_fault_injector')
    get = probe.node.create_client(GetParameters, '/heli_sim_node/get_parameters')
    inject = probe.node.create_client(InjectFault, '/heli/fault_injector/inject')
    clear = probe.node.create_client(ClearFaults, '/heli/fault_injector/clear')
    assert probe.spin_until(
        lambda: get.service_is_ready() and inject.service_is_ready() and clear.service_is_ready(),
        30,
    ), sim.output() + inj.output()
    assert inj.wait_for_output('nominal damping from /heli_sim_node', 20), inj.output()
    assert _damping(probe, get) == list(B_NOM)

    res = _inject(probe, inject, 'component', 'multiplicative', [0.5, 0.5])
    assert res.success, res.message
    assert probe.spin_until(
        lambda: _damping(probe, get) == pytest.approx([0.4, 0.159], rel=1e-12), 10
    )

    # the bound Phi >= -B_nom is checked against the damping read from the sim
    res = _inject(probe, inject, 'component', 'additive', [-0.81, 0.0])
    assert not res.success and '-B_nom' in res.message, res.message

    fut = clear.call_async(ClearFaults.Request())
    assert probe.spin_until(fut.done, 10) and fut.result().success
    assert probe.spin_until(
        lambda: _damping(probe, get) == pytest.approx(list(B_NOM), rel=1e-12), 10
    )

    # a fault with a duration (plant time) ends by itself and restores the nominal damping
    res = _inject(probe, inject, 'component', 'additive', [0.2, -0.1], duration=0.3)
    assert res.success, res.message
    seen = []
    assert probe.spin_until(
        lambda: (
            seen.append(_damping(probe, get)) or seen[-1] == pytest.approx([1.0, 0.218], rel=1e-12)
        ),
        10,
    ), seen[-5:]
    assert probe.spin_until(
        lambda: _damping(probe, get) == pytest.approx(list(B_NOM), rel=1e-12), 10
    )
    assert inj.stop() == 0
    assert sim.stop() == 0


def test_lockstep_damping_change_lands_on_its_step(graph, probe, tmp_path):
    """Sim in lockstep, the probe as a constant-voltage controller: the ground truth equals an
    offline Plant whose damping is halved exactly for the steps starting in [0.2, 0.4) s."""
    from sensor_msgs.msg import JointState

    from heli_common.contract.params import package_defaults
    from heli_interfaces.msg import MotorVoltages
    from heli_model.plant import Plant, plant_params

    u = (12.0, 4.0)
    steps = 120
    sched = tmp_path / 'sched.yaml'
    sched.write_text(
        'heli_fault_injector:\n  ros__parameters:\n    use_sim_time: true\n    schedule:\n'
        '      - "component multiplicative 0.5 0.5 0.2 0.2"\n'
    )
    truth: dict[int, list[float]] = {}
    pub = probe.node.create_publisher(MotorVoltages, '/heli/voltage_cmd', 10)

    def answer(msg: JointState) -> None:
        # close the loop only once sample 0's ground truth reached us (the sim re-sends sample 0
        # until then): a matched publisher alone does not mean its first sample got here
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp > 0 or 0 in truth:
            pub.publish(MotorVoltages(header=msg.header, pitch=u[0], yaw=u[1]))

    def record(msg: JointState) -> None:
        truth[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = list(msg.position)

    # deep reader histories: under load a repaired sample can arrive after newer ones
    probe.node.create_subscription(JointState, '/heli/measured_joint_states', answer, 1000)
    probe.node.create_subscription(JointState, '/heli/ground_truth', record, 1000)
    inj = graph.start('heli_fault_injector', '--ros-args', '--params-file', str(sched))
    assert probe.spin_until(lambda: inj.wait_for_output('relaying', 0.01), 20), inj.output()
    sim = graph.start('heli_sim_node', params={'mode': 'lockstep', 'stop_time': steps * 0.005})
    done = probe.spin_until(lambda: steps * 5_000_000 in truth, 60)
    assert done, f'{len(truth)} samples\n{sim.output()[-2000:]}\n{inj.output()[-2000:]}'
    assert inj.stop() == 0 and sim.stop() == 0
    assert 'damping on /heli_sim_node: B = [0.4, 0.159]' in inj.output()
    assert 'did not answer' not in inj.output()

    values = package_defaults('heli_sim_node', 'sim.yaml', 'heli_sim_node')

    def offline(first: int, last: int) -> np.ndarray:
        nominal = plant_params(values)
        faulty = replace(nominal, b_p=0.5 * B_NOM[0], b_y=0.5 * B_NOM[1])
        plant = Plant(
            nominal,
            rate_hz=values['rate_hz'],
            substeps=values['substeps'],
            x0=values['initial_state'],
        )
        out = [plant.x[:2].copy()]
        for k in range(steps):
            plant.set_params(faulty if first <= k < last else nominal)
            plant.step(u)
            out.append(plant.x[:2].copy())
        return np.array(out)

    missing = [k for k in range(steps + 1) if k * 5_000_000 not in truth]
    assert not missing, f'ground truth of steps {missing} never arrived\n{sim.output()[-2000:]}'
    got = np.array([truth[k * 5_000_000] for k in range(steps + 1)])
    np.testing.assert_allclose(got, offline(40, 80), rtol=0, atol=1e-12)
    # the comparison can tell a one-step slip
    assert np.max(np.abs(got - offline(41, 80))) > 1e-9
    assert np.max(np.abs(got - offline(40, 81))) > 1e-9
