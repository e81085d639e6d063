"""Bad input: more than 1 000 malformed requests and messages into the running graph.

One realtime graph (sim, injector, controller) and one probe node that sends, from a seeded
generator (:mod:`fuzzgen`), bad fault requests to the injector's inject and clear services, bad
parameter changes to the sim's set_parameters service, and malformed messages to every input
topic. Checked: every request is refused with a reason, no node dies or prints a traceback, the
plant keeps its 200 Hz rate during the fuzzing, nothing non-finite comes out, and afterwards the
controller still answers the plant.

The property tests at the bottom run the same generator against the pure validators
(thousands of hypothesis examples in well under a second).
"""

from __future__ import annotations

import math
import random
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzgen import (
    bad_clear_ids,
    bad_fault,
    bad_joint_state,
    bad_sim_param,
    bad_torque,
    bad_voltages,
)

SEED = 20240508
N_INJECT, N_PARAM, N_CLEAR = 260, 240, 20
N_PER_TOPIC = 100  # x 6 topics
FUZZ_FRAME = 'fuzz'


def _joint_state(fields: dict):
    from sensor_msgs.msg import JointState

    from heli_common.wire.conversions import ns_to_stamp

    msg = JointState()
    ns_to_stamp(fields['stamp_ns'], msg.header.stamp)
    msg.header.frame_id = FUZZ_FRAME
    msg.name = list(fields['name'])
    msg.position = [float(v) for v in fields['position']]
    msg.velocity = [float(v) for v in fields['velocity']]
    msg.effort = [float(v) for v in fields['effort']]
    return msg


def _param_msg(name: str, value):
    from rclpy.parameter import Parameter

    return Parameter(name, value=value).to_parameter_msg()


@pytest.mark.ros
def test_fuzz_1000_bad_inputs_nothing_dies_rate_kept(graph, probe):
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState

    from heli_common.wire.conversions import stamp_to_ns
    from heli_interfaces.msg import FaultDescription, MotorVoltages
    from heli_interfaces.srv import ClearFaults, InjectFault

    sim = graph.start('heli_sim_node')
    inj = graph.start('heli_fault_injector')
    ctl = graph.start('heli_smc_controller')
    node = probe.node
    truth = probe.collect(JointState, '/heli/ground_truth')
    cmds = probe.collect(MotorVoltages, '/heli/voltage_cmd')
    # (receive time, plant time) of the sim's own joint_states
    plant_stamps: list[tuple[float, float]] = []

    def on_js(msg) -> None:
        if msg.header.frame_id != FUZZ_FRAME:
            plant_stamps.append((time.monotonic(), stamp_to_ns(msg.header.stamp) * 1e-9))

    node.create_subscription(JointState, '/heli/joint_states', on_js, 50)

    inject = node.create_client(InjectFault, '/heli/fault_injector/inject')
    clear = node.create_client(ClearFaults, '/heli/fault_injector/clear')
    set_sim = node.create_client(SetParameters, '/heli_sim_node/set_parameters')
    pubs = {
        t: node.create_publisher(typ, t, 10)
        for t, typ in (
            ('/heli/joint_states', JointState),
            ('/heli/measured_joint_states', JointState),
            ('/heli/reference', JointState),
            ('/heli/voltage_cmd', MotorVoltages),
            ('/heli/motor_voltages', MotorVoltages),
            ('/heli/disturbance', WrenchStamped),
        )
    }
    assert probe.spin_until(
        lambda: (
            inject.service_is_ready()
            and clear.service_is_ready()
            and set_sim.service_is_ready()
            and all(
                p.get_subscription_count() >= 1 for t, p in pubs.items() if t != '/heli/reference'
            )
        ),
        timeout=30,
    ), sim.output() + inj.output() + ctl.output()
    ours = lambda: [c for c in cmds if c.header.frame_id != FUZZ_FRAME]  # noqa: E731
    assert probe.spin_until(lambda: len(ours()) > 200, timeout=30), ctl.output()[-2000:]

    rng = random.Random(SEED)
    refused: dict[str, list[str]] = {'inject': [], 'param': [], 'clear': []}
    accepted: list[str] = []

    def call(client, request):
        fut = client.call_async(request)
        assert probe.spin_until(fut.done, timeout=10), f'{client.srv_name} did not answer'
        return fut.result()

    # the schedule of sends: services interleaved with topic messages
    jobs = (
        [('inject', None)] * N_INJECT
        + [('param', None)] * N_PARAM
        + [('clear', None)] * N_CLEAR
        + [(t, None) for t in pubs for _ in range(N_PER_TOPIC)]
    )
    rng.shuffle(jobs)
    n_js_before = len(plant_stamps)
    t_start = time.monotonic()
    for what, _ in jobs:
        if what == 'inject':
            kind, f = bad_fault(rng)
            desc = FaultDescription(
                target=f['target'],
                model=f['model'],
                magnitude=[float(v) for v in f['magnitude']],
                start=float(f['start']),
                duration=float(f['duration']),
                seed=int(f['seed']),
            )
            res = call(inject, InjectFault.Request(fault=desc))
            (
                accepted.append(f'inject {kind} {f}')
                if res.success or not res.message
                else refused['inject'].append(res.message)
            )
        elif what == 'param':
            kind, name, value = bad_sim_param(rng)
            res = call(set_sim, SetParameters.Request(parameters=[_param_msg(name, value)]))
            r = res.results[0]
            (
                accepted.append(f'param {kind} {name}={value}')
                if r.successful or not r.reason
                else refused['param'].append(r.reason)
            )
        elif what == 'clear':
            res = call(clear, ClearFaults.Request(ids=bad_clear_ids(rng)))
            (
                accepted.append('clear')
                if res.success or not res.message
                else refused['clear'].append(res.message)
            )
        elif what in ('/heli/joint_states', '/heli/measured_joint_states', '/heli/reference'):
            _kind, fields = bad_joint_state(rng)
            pubs[what].publish(_joint_state(fields))
            probe.spin_for(0.002)
        elif what in ('/heli/voltage_cmd', '/heli/motor_voltages'):
            _kind, (p, y) = bad_voltages(rng)
            msg = MotorVoltages(pitch=p, yaw=y)
            msg.header.frame_id = FUZZ_FRAME
            pubs[what].publish(msg)
            probe.spin_for(0.002)
        else:
            _kind, (ty, tz) = bad_torque(rng)
            msg = WrenchStamped()
            msg.header.frame_id = FUZZ_FRAME
            msg.wrench.torque.y, msg.wrench.torque.z = ty, tz
            pubs[what].publish(msg)
            probe.spin_for(0.002)
    elapsed = time.monotonic() - t_start
    probe.spin_for(0.2)
    # the sim's rate from its own stamps (t_k = k T): the plant periods stepped between the
    # first and the last sample of the window, per second of wall time. Not the count the probe
    # received: the probe is this busy process, its depth-50 reader drops what it cannot take
    # in time (a fresh-clone CI run counted 136 "Hz" so, with the sim on time).
    (recv0, plant0), (recv1, plant1) = plant_stamps[n_js_before], plant_stamps[-1]
    rate = (plant1 - plant0) / 0.005 / (recv1 - recv0)
    total = len(jobs)
    print(
        f'\nfuzz: {total} bad inputs in {elapsed:.1f} s ({N_INJECT} inject, {N_PARAM} sim '
        f'parameters, {N_CLEAR} clear, {len(pubs)}x{N_PER_TOPIC} messages); plant '
        f'joint_states {rate:.1f} Hz during the fuzzing'
    )
    assert total >= 1000
    assert not accepted, accepted[:10]
    assert len(refused['inject']) == N_INJECT and len(refused['param']) == N_PARAM
    assert len(refused['clear']) == N_CLEAR
    # the rate: the sim's 200 Hz timer kept ticking while its inputs and services were flooded
    assert rate > 150.0, f'joint_states at {rate:.1f} Hz during the fuzzing'
    for p in (sim, inj, ctl):
        assert p.alive(), f'{p.name} died:\n{p.output()[-3000:]}'
        assert 'Traceback' not in p.output(), p.output()[-3000:]
    # nothing non-finite came out, and the loop still closes
    assert all(math.isfinite(v) for m in truth[-400:] for v in (*m.position, *m.velocity))
    # the controller still answers the sim (not the probe's own messages, nor answers to them)
    n_cmd = len(ours())
    assert probe.spin_until(lambda: len(ours()) - n_cmd > 200, timeout=20), ctl.output()[-2000:]
    assert all(math.isfinite(c.pitch) and math.isfinite(c.yaw) for c in ours())


# -- the same generator against the pure validators ----------------------------------------------
@settings(max_examples=1000, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_every_generated_fault_is_refused_by_the_core(seed):
    from heli_fault_injector.faults import FaultError, FaultSpec

    kind, f = bad_fault(random.Random(seed))
    with pytest.raises(FaultError) as err:
        FaultSpec.create(
            f['target'], f['model'], f['magnitude'], f['start'], f['duration'], f['seed']
        )
    assert str(err.value), kind


@settings(max_examples=1000, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_every_generated_joint_state_is_refused_or_huge(seed):
    from heli_common.contract.errors import MalformedMessage
    from heli_common.wire.conversions import joint_state_arrays

    kind, fields = bad_joint_state(random.Random(seed))
    msg = _joint_state(fields)
    if kind == 'huge':  # well-formed: the controller must survive it (tested over DDS above)
        joint_state_arrays(msg)
        return
    with pytest.raises(MalformedMessage):
        joint_state_arrays(msg, need_velocity=len(msg.velocity) > 0)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.sampled_from([0.0, 1.0, -1.0, 1e300, -1e300, 1e150, 3e-300]), min_size=2, max_size=2
    ),
    st.sampled_from(
        ['super_twisting', 'reaching_law', 'paper_super_twisting', 'boundary_layer', 'pid']
    ),
)
def test_controller_core_after_absurd_reading_recovers_with_a_reset(y_bad, law):
    """What the node does with a finite absurd reading: if any output is non-finite it resets,
    and the next ordinary readings give finite commands again."""
    import numpy as np

    from heli_smc_controller.core import build_core, controller_defaults, overflowed

    core = build_core(controller_defaults(), law=law)

    def node_update(t, y):  # ControllerNode._publish's guard
        with np.errstate(all='ignore'):
            out = core.update(t, y)
        if overflowed(out):
            core.reset()
            return None
        return out

    node_update(0.0, [0.0, 0.0])
    node_update(0.005, y_bad)
    outs = [node_update(0.005 * k, [0.01 * k, 0.02 * k]) for k in range(2, 14)]
    assert outs[-1] is not None and np.all(np.isfinite(outs[-1].u)), (y_bad, law, outs[-1])
