"""The pure core's nominal case agrees with the ROS graph's lockstep run of the same case.

The case is ``config/scenarios/smoke.yaml`` (4 s, super_twisting, sensor additive 0.2 rad at 2 s).
The graph: heli_sim_node (lockstep), heli_fault_injector (the fault as its schedule),
heli_smc_controller, all from their console scripts over DDS; the probe records
/heli/ground_truth. Agreement: the same true angles to well within one encoder count and the same
ISE/IAE/ITSE/ITAE (heli_score.metrics) to 1 %; in practice both are bit-for-bit the same loop.
"""

import json
import math
import subprocess

import numpy as np
import pytest

from heli_campaign.scenario import load_scenario
from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.inputs import load_setup
from heli_score import metrics
from heli_smc_controller.core import build_core

SMOKE = 'config/scenarios/smoke.yaml'


def _core_run(case, controller=None, plant=None):
    """The case on the pure core; ``controller``: values over controller.yaml's (an overlay);
    ``plant``: another true plant than sim.yaml's (HeliParams, scalars)."""
    setup = load_setup(SMOKE)
    core = build_core({**setup.controller, **(controller or {})}, law=case.law)
    groups = [FaultGroup(case.fault, slice(0, 1), make_fault_set(case.faults, 1, setup.v_max))]
    res = simulate_batch(
        setup.plant if plant is None else plant,
        core,
        t_end=case.duration,
        rate_hz=setup.rate_hz,
        substeps=setup.substeps,
        counts_per_rev=setup.counts,
        groups=groups,
        size=1,
    )
    return setup, res


def _integrals(t, r, theta):
    return [metrics.error_integrals(t, r[:, j] - theta[:, j]) for j in range(2)]


@pytest.fixture(scope='module')
def smoke_case():
    _, cases = load_scenario(SMOKE)
    assert len(cases) == 1
    return cases[0]


def lockstep_truth(graph, probe, case, controller_args=(), controller_params=None, sim_args=()):
    """Run ``case`` on the lockstep graph (sim started with ``sim_args``, injector with the
    case's faults as its schedule, controller started with ``controller_args`` and
    ``controller_params``); the true angles.

    Returns:
        ``(stamps, pos)``: shape (m,) int ns and (m, 2) rad, one row per sample, in order.
    """
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    sched = [
        f'{f["target"]} {f["model"]} {f["magnitude"][0]} {f["magnitude"][1]} '
        f'{f["start"]} {f["duration"]}'
        for f in case.faults
    ]
    truth = probe.collect(JointState, '/heli/ground_truth', 1000)
    sim = graph.start(
        'heli_sim_node',
        *sim_args,
        params={
            'mode': 'lockstep',
            'stop_time': case.duration,
            'exit_at_stop': True,
            'paused': True,
            # the loop, not the safety net, is under test: on a loaded machine an answer can take
            # over the default 1 s of wall time, and the sim then steps on the held command
            'lockstep.timeout': 10.0,
        },
    )
    graph.start(
        'heli_fault_injector',
        params={'use_sim_time': True, 'schedule': '[' + ','.join(f"'{s}'" for s in sched) + ']'},
    )
    graph.start(
        'heli_smc_controller',
        *controller_args,
        params={'use_sim_time': True, 'law': case.law, **(controller_params or {})},
    )
    node = probe.node

    def subscribed(topic, name):
        return any(
            i.node_name.startswith(name) for i in node.get_subscriptions_info_by_topic(topic)
        )

    loop = (
        ('/heli/joint_states', 'heli_fault_injector'),
        ('/heli/measured_joint_states', 'heli_smc_controller'),
        ('/heli/voltage_cmd', 'heli_fault_injector'),
        ('/heli/motor_voltages', 'heli_sim_node'),
    )
    setp = node.create_client(SetParameters, '/heli_sim_node/set_parameters')
    assert probe.spin_until(
        lambda: (
            setp.service_is_ready()
            and node.count_publishers('/heli/ground_truth') > 0
            and all(subscribed(t, n) for t, n in loop)
        ),
        timeout=60,
    ), 'graph not connected'
    fut = setp.call_async(
        SetParameters.Request(parameters=[Parameter('paused', value=False).to_parameter_msg()])
    )
    assert probe.spin_until(fut.done, timeout=20) and fut.result().results[0].successful
    n = int(round(case.duration / 0.005))
    assert probe.spin_until(lambda: len(truth) >= n or not sim.alive(), timeout=120), (
        'sim did not finish'
    )
    probe.spin_for(0.3)
    assert sim.proc.wait(20) == 0 and 'lockstep timeouts: 0' in sim.output(), sim.output()[-2000:]
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in truth])
    pos = np.array([list(m.position) for m in truth])
    _, idx = np.unique(stamps, return_index=True)  # sample 0 may be re-published while waiting
    return stamps[idx], pos[idx]


def assert_graph_matches_core(setup, res, stamps, pos):
    """The graph's true angles equal the core's to half an encoder count, and (when every sample
    arrived) their ISE/IAE/ITSE/ITAE to 1 %."""
    k = np.rint(stamps / (1e9 / setup.rate_hz)).astype(int)
    keep = k < res.t.size
    k, pos = k[keep], pos[keep]
    assert k.size >= 0.95 * res.t.size and k[0] == 0, f'{k.size} of {res.t.size} truth samples'
    diff = np.abs(pos - res.theta[k, 0])
    count = 2 * math.pi / np.asarray(setup.counts)
    assert np.all(diff.max(axis=0) < 0.5 * count), f'max |Δθ, Δψ| = {diff.max(axis=0)} rad'
    if k.size == res.t.size:
        t = res.t
        for got, want in zip(_integrals(t, res.r, pos), _integrals(t, res.r, res.theta[:, 0])):
            for m in ('ISE', 'IAE', 'ITSE', 'ITAE'):
                assert got[m] == pytest.approx(want[m], rel=1e-2, abs=1e-9), m


@pytest.mark.ros
def test_core_agrees_with_the_lockstep_graph(graph, probe, smoke_case):
    stamps, pos = lockstep_truth(graph, probe, smoke_case)
    setup, res = _core_run(smoke_case)
    assert_graph_matches_core(setup, res, stamps, pos)


@pytest.mark.ros
def test_core_agrees_with_heli_experiment_metrics(tmp_path, smoke_case):
    """Against ``heli_experiment config/scenarios/smoke.yaml --out DIR``
    (its metrics.json, SPEC 8)."""
    pytest.importorskip('heli_experiment.scoring', reason='heli_experiment scoring not built yet')
    out = tmp_path / 'smoke'
    proc = subprocess.run(
        ['heli_experiment', SMOKE, '--out', str(out), '--no-plots'],
        capture_output=True,
        text=True,
        timeout=280,
    )
    path = out / smoke_case.name / 'metrics.json'
    # the case's metrics.json is what is compared; a failure after it (the report) is not ours
    assert path.is_file(), f'exit {proc.returncode}: ' + proc.stdout[-3000:] + proc.stderr[-3000:]
    doc = json.loads(path.read_text())
    _, res = _core_run(smoke_case)
    ours = _integrals(res.t, res.r, res.theta[:, 0])
    for j, ax in enumerate(('pitch', 'yaw')):
        for m in ('ISE', 'IAE', 'ITSE', 'ITAE'):
            got = doc['axes'][ax]['truth'][m]
            assert got == pytest.approx(ours[j][m], rel=1e-2, abs=1e-9), (ax, m, got, ours[j][m])
