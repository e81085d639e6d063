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
from heli_fault_injector import core, relay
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


# -- the damping sync on floats -----------------------------------------------------------------
class OldCore(core.InjectorCore):
    """``InjectorCore`` with ``_sync_damping`` as it was (commit 95ba07c): ``FaultSet.damping``
    and ``np.array_equal`` on arrays."""

    def _sync_damping(self, t, now, out):
        if self._pending is not None:
            self._resync = True
            if self.hold_from is None and self.faults.has_target('component'):
                self.hold_from = t
            return
        if self.nominal is None:
            if self._ready(core.GET_SERVICE):
                self._request_nominal(now, out)
                self.hold_from = t if self.hold_from is None else min(self.hold_from, t)
                self._resync = True
            elif not self._throttled('get unreachable', 2.0, now):
                out.append(
                    core.Log(
                        'warning',
                        f'component fault pending but {self.sim_node}/get_parameters '
                        'is not reachable',
                    )
                )
            return
        desired = self.faults.damping(t, self.nominal)
        current = self.nominal if self.applied is None else self.applied
        if np.array_equal(desired, current):
            self.failed = None
            return
        if self.failed is not None and np.array_equal(desired, self.failed):
            return
        if not self._ready(core.SET_SERVICE):
            if not self._throttled('set unreachable', 2.0, now):
                out.append(
                    core.Log(
                        'warning',
                        f'cannot set damping: {self.sim_node}/set_parameters is not reachable',
                    )
                )
            return
        self._seq += 1
        self._pending = core._Request(self._seq, now, desired)
        out.append(core.SetDamping(self._seq, (float(desired[0]), float(desired[1]))))
        self.hold_from = t if self.hold_from is None else min(self.hold_from, t)


def test_damping_on_floats_is_the_array_damping():
    rng = np.random.default_rng(31)
    for _ in range(300):
        fs = FaultSet((24.0, 15.0))
        for _ in range(int(rng.integers(0, 4))):
            additive = rng.random() < 0.5
            mag = rng.uniform(-1.0, 1.0, 2) if additive else rng.uniform(0, 1, 2)
            fs.add(
                FaultSpec(
                    'component',
                    'additive' if additive else 'multiplicative',
                    tuple(mag.tolist()),
                    float(rng.uniform(0, 1)),
                ),
                require_nominal=False,
            )
        nominal = rng.choice([0.0, -0.0, 0.3, 0.8, 5.0], 2)
        t = float(rng.uniform(0, 1.5))
        got = fs.damping_floats(t, float(nominal[0]), float(nominal[1]))
        assert np.asarray(got).tobytes() == fs.damping(t, nominal).tobytes()


def test_the_damping_sync_asks_what_it_asked():
    """The new core and the old one, driven alike (component faults come and go, the sim
    answers at once, later, or refuses), emit the same actions."""
    rng = np.random.default_rng(37)
    cores = [
        cls([24.0, 15.0], ready=lambda _s: True, hold_timeout=10.0, input_timeout=0.0)
        for cls in (core.InjectorCore, OldCore)
    ]
    pending: list = [[], []]
    sets = 0
    for i in range(4000):
        t, now = i * 0.005, i * 0.005
        outs = [[], []]
        if rng.random() < 0.01:
            target = 'component' if rng.random() < 0.8 else 'sensor'
            mag = [float(rng.uniform(0, 0.9)), float(rng.uniform(0, 0.9))]
            if rng.random() < 0.5:  # one axis only: the other keeps its nominal damping
                mag[int(rng.integers(0, 2))] = 0.0
            model = str(rng.choice(['additive', 'multiplicative']))
            start, dur = t + float(rng.choice([0.0, 0.1])), float(rng.choice([0.0, 0.3]))
            for k, c in enumerate(cores):
                r = c.inject(target, model, mag, start, dur, 0, now=now, clock=t)
                outs[k] += [r.success, r.message, *r.actions]
        if rng.random() < 0.003:
            for k, c in enumerate(cores):
                outs[k] += list(c.clear([], now=now, clock=t).actions)
        for k, c in enumerate(cores):
            outs[k] += list(c.on_sample(t, now))
            pending[k] += [a for a in outs[k] if isinstance(a, (core.GetNominal, core.SetDamping))]
        if pending[0] and rng.random() < 0.3:  # the sim answers the oldest request
            refuse = rng.random() < 0.2
            for k, c in enumerate(cores):
                a = pending[k].pop(0)
                if isinstance(a, core.GetNominal):
                    outs[k] += c.on_nominal(a.seq, [0.8, 0.318], now, t)
                else:
                    res = [(True, ''), (not refuse, 'no' if refuse else '')]
                    outs[k] += c.on_set_result(a.seq, res, now, t)
                pending[k] += [
                    b for b in outs[k][-3:] if isinstance(b, (core.GetNominal, core.SetDamping))
                ]
        assert outs[0] == outs[1], i
        sets += sum(isinstance(a, core.SetDamping) for a in outs[0])
    assert sets > 10  # the damping was set (and refused) many times over
