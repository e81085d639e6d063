"""The sim's serialized sample, :class:`heli_sim_node.outputs.SampleEncoder` (no DDS).

What the node publishes per sample: the bytes are decoded back with heli_common.wire.cdr and
compared with the loop's sample; the IMU draw of a stamp is kept for a re-published sample.
"""

from __future__ import annotations

from heli_common.contract import graph
from heli_common.wire.cdr import decode_imu, decode_joint_state
from heli_model.imu import ImuModel, ImuParams
from heli_sim_node.defaults import sim_defaults
from heli_sim_node.loop import LoopConfig, Sample, SimLoop
from heli_sim_node.outputs import SampleEncoder
from heli_sim_node.params import build_plant

P = 5_000_000


def lockstep_loop() -> SimLoop:
    return SimLoop(
        build_plant(sim_defaults()),
        LoopConfig(lockstep_timeout=0.3),
        lockstep=True,
        paused=False,
        now_ns=0,
    )


def imu_model(seed: int = 3) -> ImuModel:
    return ImuModel(ImuParams.from_mapping({**sim_defaults(), 'imu.seed': seed}))


def test_joint_states_and_ground_truth_carry_the_sample():
    loop = lockstep_loop()
    loop.open_loop(1)
    effects = loop.command(0, 2.0, -1.0, 0)
    s = [e for e in effects if isinstance(e, Sample)][-1]
    out = SampleEncoder(None, clock=True).encode(s, with_imu=True)
    assert out.clock is not None and out.imu is None
    js, gt = decode_joint_state(out.joint_states), decode_joint_state(out.ground_truth)
    assert js.stamp_ns == gt.stamp_ns == s.t_ns == P
    assert list(js.name) == list(graph.JOINT_NAMES) == list(gt.name)
    assert list(js.position) == [float(v) for v in s.reading] and not js.velocity
    assert list(gt.position) == [float(v) for v in s.x[:2]]
    assert list(gt.velocity) == [float(v) for v in s.x[2:]]
    assert list(gt.effort) == [float(v) for v in s.applied]


def test_realtime_has_no_clock_and_imu_only_when_read():
    s = lockstep_loop().sample()
    enc = SampleEncoder(imu_model(), clock=False)
    assert enc.encode(s, with_imu=False).imu is None
    out = enc.encode(s, with_imu=True)
    assert out.clock is None
    assert decode_imu(out.imu).stamp_ns == s.t_ns


def test_a_re_published_sample_has_the_same_imu_draw_a_new_stamp_a_new_one():
    loop = lockstep_loop()
    enc = SampleEncoder(imu_model(), clock=True)
    first = enc.encode(loop.sample(), with_imu=True).imu
    assert enc.encode(loop.sample(), with_imu=True).imu == first  # sample 0 again: same bytes
    loop.open_loop(1)
    s1 = [e for e in loop.command(0, 0.0, 0.0, 0) if isinstance(e, Sample)][-1]
    other = enc.encode(s1, with_imu=True).imu
    assert decode_imu(other).stamp_ns == P and other != first
