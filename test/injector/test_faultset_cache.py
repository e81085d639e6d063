"""FaultSet's per-message queries after the issue-22 shortcuts (pure, no rclpy, no DDS).

``has_target`` answers from a set kept with every add, remove and expiry, ``expire`` scans only
from the earliest end on, and ``active`` sorts only when it has more than one fault; over a long
random sequence of adds, removals and expiries they must answer what the old scans answered
(copied here: :func:`old_has_target`, :func:`old_expire`, :func:`old_active`), and the relays
relay what they relayed: the relays now take the faults on floats (``measure_floats``,
``actuate_floats``), the old relays (copied here) through the array paths, message for message.
"""

from __future__ import annotations

import math

import numpy as np

from heli_common.contract.graph import JOINT_NAMES
from heli_common.wire.cdr import (
    decode_joint_state,
    decode_motor_voltages,
    encode_joint_state,
    encode_motor_voltages,
)
from heli_common.wire.conversions import joint_state_arrays
from heli_fault_injector import relay
from heli_fault_injector.faults import MODELS as MODELS_ALL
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


# -- the relays on floats ---------------------------------------------------------------------
def old_joint_states(data, msg, position, velocity, faults, last_command=None):
    """``relay.joint_states`` as it was (commit 95ba07c): the faults through ``measure``."""
    if not faults.has_target('sensor'):
        if msg.name == JOINT_NAMES and not msg.velocity and not msg.effort:
            return relay.Measured(data)
        y = position
    else:
        y = faults.measure(msg.stamp_ns / 1e9, position)
    if y is None:
        if last_command is None:
            return relay.Measured(None)
        return relay.Measured(
            None, last_command._replace(stamp_ns=msg.stamp_ns, frame_id=msg.frame_id)
        )
    vel = () if velocity is None else (float(velocity[0]), float(velocity[1]))
    effort = ()
    if len(msg.effort) == len(msg.name):
        effort = tuple(float(msg.effort[msg.name.index(j)]) for j in JOINT_NAMES)
    return relay.Measured(
        encode_joint_state(
            msg.stamp_ns, JOINT_NAMES, (float(y[0]), float(y[1])), vel, effort, msg.frame_id
        )
    )


def old_voltages(data, msg, faults):
    """``relay.voltages`` as it was (commit 95ba07c): the faults through ``actuate``."""
    if not faults.has_target('actuator'):
        return msg, data
    u = faults.actuate(msg.stamp_ns / 1e9, [msg.pitch, msg.yaw])
    out = msg._replace(pitch=float(u[0]), yaw=float(u[1]))
    return out, encode_motor_voltages(out.stamp_ns, out.pitch, out.yaw, out.frame_id)


ALL_MODELS = {'sensor': MODELS_ALL['sensor'], 'actuator': MODELS_ALL['actuator']}


def random_spec(rng, target: str, t: float) -> FaultSpec:
    model = str(rng.choice(ALL_MODELS[target]))
    mag = [float(rng.uniform(0, 0.6)), float(rng.uniform(0, 0.6))]
    if model in ('frozen', 'stuck'):
        mag = [float(rng.integers(0, 2)), float(rng.integers(0, 2))]
    if model == 'drift':
        mag = [float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.5, 0.5))]
    return FaultSpec.create(
        target=target,
        model=model,
        magnitude=mag,
        start=float(t + rng.choice([0.0, 0.003, 0.1])),
        duration=float(rng.choice([0.0, 0.05, 0.5])),
        seed=int(rng.integers(0, 2**32)),
    )


def test_the_relays_on_floats_relay_what_the_array_paths_relayed():
    """Two fault sets alike (the same specs, so the same seeds): the new relays on one, the old
    ones on the other, over random messages and faults of every sensor and actuator model
    (stateless on floats, stateful through the arrays), composed in twos and threes."""
    rng = np.random.default_rng(29)
    new, old = FaultSet((24.0, 15.0)), FaultSet((24.0, 15.0))
    last = None
    for i in range(6000):
        t = i * 0.005
        if rng.random() < 0.02:
            spec = random_spec(rng, str(rng.choice(['sensor', 'actuator'])), t)
            new.add(spec)
            old.add(spec)
        if rng.random() < 0.005:
            assert new.remove() == old.remove()
        assert new.expire(t) == old.expire(t)
        stamp = round(t * 1e9)
        pos = (float(rng.uniform(-2, 2)), float(rng.choice([-0.0, 0.0, rng.uniform(-4, 4)])))
        vel = () if i % 3 else (float(rng.uniform(-1, 1)), 0.5)
        names = ('pitch', 'yaw') if i % 5 else ('yaw', 'pitch')
        data = encode_joint_state(stamp, names, pos, vel, (), 'f')
        msg = decode_joint_state(data)
        p, v = joint_state_arrays(msg, need_velocity=len(msg.velocity) > 0)
        a = relay.joint_states(data, msg, p, v, new, last)
        b = old_joint_states(data, msg, p, v, old, last)
        assert a == b, i
        u = (float(rng.uniform(-30, 30)), float(rng.choice([-0.0, rng.uniform(-20, 20)])))
        vdata = encode_motor_voltages(stamp, u[0], u[1], 'f')
        vmsg = decode_motor_voltages(vdata)
        a, b = relay.voltages(vdata, vmsg, new), old_voltages(vdata, vmsg, old)
        assert a == b and a[1] == b[1], i
        assert math.copysign(1.0, a[0].yaw) == math.copysign(1.0, b[0].yaw)
        last = a[0]
    assert len(new) == len(old)
