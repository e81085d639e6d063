"""FaultSet's per-message queries after the issue-22 shortcuts (pure, no rclpy, no DDS).

``has_target`` answers from a set kept with every add, remove and expiry, ``expire`` scans only
from the earliest end on, and ``active`` sorts only when it has more than one fault; over a long
random sequence of adds, removals and expiries they must answer what the old scans answered
(copied here: :func:`old_has_target`, :func:`old_expire`, :func:`old_active`), and the relays
relay what they relayed.
"""

from __future__ import annotations

import numpy as np

from heli_common.wire.cdr import decode_joint_state, encode_joint_state
from heli_common.wire.conversions import joint_state_arrays
from heli_fault_injector import relay
from heli_fault_injector.faults import TARGETS, FaultSet, FaultSpec

MODELS = {
    'sensor': ('additive', 'multiplicative', 'drift'),
    'actuator': ('additive', 'multiplicative'),
    'component': ('multiplicative',),
    'imu': ('additive',),
}


def old_has_target(fs: FaultSet, target: str) -> bool:
    """``FaultSet.has_target`` as it was (commit 95ba07c)."""
    return any(f.spec.target == target for f in fs._faults.values())


def old_expire(fs: FaultSet, t: float) -> list[int]:
    """The ids ``FaultSet.expire`` drops, found as it found them (commit 95ba07c): a scan."""
    return sorted(i for i, f in fs._faults.items() if f.spec.ended_at(t))


def old_active(fs: FaultSet, t: float, target: str | None = None) -> list:
    """``FaultSet.active`` as it was (commit 95ba07c)."""
    out = [
        f
        for f in fs._faults.values()
        if f.active_at(t) and (target is None or f.spec.target == target)
    ]
    return sorted(out, key=lambda f: f.order_key)


def test_queries_answer_what_the_scans_answered():
    rng = np.random.default_rng(3)
    fs = FaultSet((24.0, 15.0))
    t = 0.0
    for i in range(3000):
        r = rng.random()
        if r < 0.3:
            target = str(rng.choice(TARGETS))
            spec = FaultSpec.create(
                target=target,
                model=str(rng.choice(MODELS[target])),
                magnitude=[float(rng.uniform(0, 0.5)), float(rng.uniform(0, 0.5))],
                start=float(t + rng.choice([0.0, 0.01, 0.5])),  # equal starts: order by id
                duration=float(rng.choice([0.0, 0.02, 1.0])),
            )
            fs.add(spec)
        elif r < 0.35:
            ids = [f.id for f in fs.faults]
            fs.remove([int(rng.choice(ids))] if ids and rng.random() < 0.8 else None)
        elif r < 0.6:
            t_end = t + float(rng.choice([0.0, 0.01, 1.0]))
            want = old_expire(fs, t_end)
            assert fs.expire(t_end) == want
            assert old_expire(fs, t_end) == []
        t += 0.005
        for target in (*TARGETS, 'nothing'):
            assert fs.has_target(target) == old_has_target(fs, target), i
            assert fs.active(t, target) == old_active(fs, t, target)
        assert fs.active(t) == old_active(fs, t)
        assert fs.active_ids(t) == frozenset(f.id for f in old_active(fs, t))


def test_relayed_measurements_follow_the_added_and_removed_faults():
    fs = FaultSet((24.0, 15.0))
    data = encode_joint_state(1_000_000_000, ('pitch', 'yaw'), (0.5, -0.25))
    msg = decode_joint_state(data)
    pos, vel = joint_state_arrays(msg, need_velocity=False)
    assert relay.joint_states(data, msg, pos, vel, fs).data is data
    fault = fs.add(FaultSpec.create(target='sensor', model='additive', magnitude=[0.25, 0.5]))
    out = decode_joint_state(relay.joint_states(data, msg, pos, vel, fs).data)
    assert list(out.position) == [0.75, 0.25]
    fs.remove([fault.id])
    assert relay.joint_states(data, msg, pos, vel, fs).data is data
    fs.add(
        FaultSpec.create(target='sensor', model='additive', magnitude=[0.25, 0.5], duration=0.5)
    )
    assert fs.expire(1.0) == [2] and relay.joint_states(data, msg, pos, vel, fs).data is data
