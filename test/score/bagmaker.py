"""Synthetic heli-ftc bags for the scorer tests (rosbags Writer, heli_interfaces from .msg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from heli_bag.typestore import heli_typestore
from heli_common.contract import graph

STORE = heli_typestore()
TYPES = STORE.types


def header(ns: int, frame: str = ''):
    return TYPES['std_msgs/msg/Header'](
        stamp=TYPES['builtin_interfaces/msg/Time'](
            sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)
        ),
        frame_id=frame,
    )


def joint_state(ns, pos, vel=None, frame='', names=('pitch', 'yaw')):
    pos = [float(p) for p in pos]
    if list(names) == ['yaw', 'pitch']:
        pos = pos[::-1]
    vel = [0.0, 0.0] if vel is None else [float(v) for v in vel]
    return TYPES[graph.JOINT_STATE](
        header=header(ns, frame),
        name=list(names),
        position=np.array(pos),
        velocity=np.array(vel),
        effort=np.array([0.0, 0.0]),
    )


def voltages(ns, u, frame=''):
    return TYPES[graph.MOTOR_VOLTAGES](
        header=header(ns, frame), pitch=float(u[0]), yaw=float(u[1])
    )


def controller_state(
    ns, ref, sliding=(0.0, 0.0), cmd=(0.0, 0.0), raw=None, law='reaching_law', setpoint=None
):
    z = np.zeros(2)
    raw = cmd if raw is None else raw
    setpoint = ref if setpoint is None else setpoint
    return TYPES[graph.CONTROLLER_STATE](
        header=header(ns),
        law=law,
        reference=np.array(ref, float),
        reference_rate=z,
        reference_accel=z,
        measured=z,
        rate_estimate=z,
        error=z,
        error_rate=z,
        sliding=np.array(sliding, float),
        command_raw=np.array(raw, float),
        command=np.array(cmd, float),
        setpoint=np.array(setpoint, float),
        saturated=bool(np.any(np.array(raw) != np.array(cmd))),
        measurement_age=0.0,
    )


def fault_state(ns, faults):
    """faults: list of (id, target, model, magnitude, start, duration, active)."""
    fl = [
        TYPES['heli_interfaces/msg/Fault'](
            id=i,
            active=a,
            description=TYPES['heli_interfaces/msg/FaultDescription'](
                target=tg,
                model=m,
                magnitude=np.array(mag, float),
                start=float(s),
                duration=float(d),
                seed=0,
            ),
        )
        for i, tg, m, mag, s, d, a in faults
    ]
    return TYPES[graph.FAULT_STATE](header=header(ns), faults=fl)


def write_bag(path: Path, messages, storage: str = 'mcap') -> Path:
    """messages: iterable of (topic, msgtype, bag timestamp ns, message)."""
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    conns = {}
    with Writer(path, version=9, storage_plugin=plugin) as w:
        for topic, msgtype, ts, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=STORE)
            w.write(conns[topic], int(ts), STORE.serialize_cdr(msg, msgtype))
    return path
