#!/usr/bin/env python3
"""heli_score on a synthetic long 200 Hz bag, beside plain rosbags deserialisation (issue 7.3).

1. Synthesises (once, cached in ``$TMPDIR/heli-bench-score/``) a bag of ``--minutes`` minutes at
   200 Hz of every topic a heli_experiment lockstep run records (same names, types, QoS
   metadata, CDR layouts, publish/receive stamps as a real bag of ``config/scenarios/smoke.yaml``):
   ``/clock``, ``/heli/ground_truth``, ``/heli/joint_states``, ``/heli/imu_raw``
   (bag time = stamp), ``/heli/measured_joint_states``, ``/heli/imu``, ``/heli/controller_state``,
   ``/heli/voltage_cmd``, ``/heli/motor_voltages`` (stamp of step k, received at k + 1), and
   ``/heli/fault_state`` (empty at 0, the fault listed at 0, active at half time: a sensor bias
   of 0.2 rad). Written with heli_bag's ``BagWriter`` (MCAP, uncompressed),
   a chunk closed every 200 steps as heli_record's 1 s ``flush_period`` does.
   Message bytes come from a typestore-serialised template per topic (padded to 4 bytes, as
   rmw_fastrtps hands them to heli_record) with the stamps and float fields patched in with
   NumPy; the first and last rows of every block are checked against ``serialize_cdr``.
2. Runs each measurement in a fresh child process; peak RSS is that child's ``VmHWM`` (not
   ``ru_maxrss``, which Linux inherits from the parent across fork + exec), cpu seconds come
   from ``os.wait4``, wall time is measured around the child (interpreter start included) and,
   inside it, around the calls themselves:

   * ``cli``: the ``heli_score --json BAG`` command: ``heli_score.cli.main``, which its console
     script calls, run in the child with stdout to a file;
   * ``score``: the CLI's call path in-process (``load_config``, ``read_run``, ``score_run``,
     ``json.dumps``) with the phases timed, the size of the arrays ``read_run`` returned, and a
     digest of the metrics (identical across code changes = same results);
   * ``rosbags``: the baseline, ``rosbags.highlevel.AnyReader`` over every message plus
     ``reader.deserialize`` of each (nothing kept);
   * ``plots`` (``--plots``): ``score`` plus ``heli_score.plots.plot_run``.

   The modes run interleaved, ``--repeats`` rounds; the table gives medians and the median of
   the per-round ratio rosbags / score, and the load average before each child.
3. Memory scaling (``--scaling 10,30,60``): ``read`` (``read_run`` only) and ``score`` children on
   bags of those lengths: peak RSS, RSS after imports, and the bytes of the returned arrays.

Writes ``benchmarks/out/score-hour.txt`` (``--out``). ``--minutes 5`` for a short pass. The cached
bags (1.2 GB for the hour) stay in ``--cache`` for the next run; delete the folder to free them.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RATE = 200
DT_NS = 5_000_000
SYNTH_VERSION = 'v1'  # bump when the synthetic bag changes (cache key)
BLOCK = 6000  # steps generated per NumPy block (a multiple of CHUNK)
CHUNK = 200  # steps per MCAP chunk (heli_record flush_period 1 s at 200 Hz)

JOINT_STATE = 'sensor_msgs/msg/JointState'
MOTOR_VOLTAGES = 'heli_interfaces/msg/MotorVoltages'
CONTROLLER_STATE = 'heli_interfaces/msg/ControllerState'
FAULT_STATE = 'heli_interfaces/msg/FaultState'
IMU = 'sensor_msgs/msg/Imu'
CLOCK = 'rosgraph_msgs/msg/Clock'

# (topic, type, received one step after its stamp, durability)
TOPICS = [
    ('/clock', CLOCK, False, 'volatile'),
    ('/heli/controller_state', CONTROLLER_STATE, True, 'volatile'),
    ('/heli/fault_state', FAULT_STATE, False, 'transient_local'),
    ('/heli/ground_truth', JOINT_STATE, False, 'volatile'),
    ('/heli/imu', IMU, True, 'volatile'),
    ('/heli/imu_raw', IMU, False, 'volatile'),
    ('/heli/joint_states', JOINT_STATE, False, 'volatile'),
    ('/heli/measured_joint_states', JOINT_STATE, True, 'volatile'),
    ('/heli/motor_voltages', MOTOR_VOLTAGES, True, 'volatile'),
    ('/heli/voltage_cmd', MOTOR_VOLTAGES, True, 'volatile'),
]
# write order within one step (a lockstep step: clock, sim outputs, then the answers to k - 1)
ORDER_NOW = ['/clock', '/heli/ground_truth', '/heli/joint_states', '/heli/imu_raw']
ORDER_PREV = [
    '/heli/measured_joint_states',
    '/heli/imu',
    '/heli/controller_state',
    '/heli/voltage_cmd',
    '/heli/motor_voltages',
]


def loadavg() -> str:
    return ' '.join(Path('/proc/loadavg').read_text().split()[:3])


# ----------------------------------------------------------------------------- synthesis


def _qos(durability: str):
    """The offered profile rclpy reports for the heli publishers (as in a real bag)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    inf = QosTime(2147483647, 4294967295)
    return Qos(
        history=QosHistory.UNKNOWN,
        depth=0,
        reliability=QosReliability.RELIABLE,
        durability=(
            QosDurability.TRANSIENT_LOCAL
            if durability == 'transient_local'
            else QosDurability.VOLATILE
        ),
        deadline=inf,
        lifespan=inf,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=inf,
        avoid_ros_namespace_conventions=False,
    )


def _pad4(raw) -> bytes:
    """CDR bytes padded with zeros to a multiple of 4, as rmw_fastrtps hands them to a recorder."""
    raw = bytes(raw)
    return raw + bytes(-len(raw) % 4)


class _Template:
    """A CDR row of one topic with the byte offsets of its stamp and float64 fields."""

    def __init__(self, store, msgtype: str, build) -> None:
        self.store, self.msgtype, self.build = store, msgtype, build
        # sentinel values (exact in binary, unique) locate every float field
        self.fields: dict[str, int] = {}
        sentinel = {}
        names = build.field_names
        for i, name in enumerate(names):
            sentinel[name] = 1000.0 + 0.125 * (i + 1)
        raw = _pad4(store.serialize_cdr(build(store, 7, 11, sentinel), msgtype))
        self.row = np.frombuffer(raw, dtype=np.uint8).copy()
        for name in names:
            pat = np.float64(sentinel[name]).astype('<f8').tobytes()
            at = raw.find(pat)
            if at < 0 or raw.find(pat, at + 1) >= 0:
                raise RuntimeError(f'{msgtype}.{name}: sentinel not unique in the template')
            self.fields[name] = at
        sec = np.int32(7).astype('<i4').tobytes() + np.uint32(11).astype('<u4').tobytes()
        if raw[4:12] != sec:
            raise RuntimeError(f'{msgtype}: stamp not at bytes 4..12')

    def rows(
        self,
        stamps_ns: np.ndarray,
        values: dict[str, np.ndarray],
        flags: dict[int, np.ndarray] | None = None,
    ) -> np.ndarray:
        n = stamps_ns.size
        out = np.tile(self.row, (n, 1))
        out[:, 4:8] = (stamps_ns // 1_000_000_000).astype('<i4').view(np.uint8).reshape(n, 4)
        out[:, 8:12] = (stamps_ns % 1_000_000_000).astype('<u4').view(np.uint8).reshape(n, 4)
        for name, at in self.fields.items():
            out[:, at : at + 8] = (
                np.ascontiguousarray(values[name], dtype='<f8').view(np.uint8).reshape(n, 8)
            )
        for at, col in (flags or {}).items():
            out[:, at] = col.astype(np.uint8)
        return out

    def check(
        self, rows: np.ndarray, stamps_ns: np.ndarray, values: dict[str, np.ndarray], idx
    ) -> None:
        """Row ``i`` equals ``serialize_cdr`` of the message built from the same values."""
        for i in idx:
            sec, nsec = divmod(int(stamps_ns[i]), 1_000_000_000)
            msg = self.build(
                self.store, sec, nsec, {k: float(v[i]) for k, v in values.items()}, row=i
            )
            want = _pad4(self.store.serialize_cdr(msg, self.msgtype))
            if rows[i].tobytes() != want:
                raise RuntimeError(f'{self.msgtype}: templated row {i} differs from serialize_cdr')


def _builders():
    """Message builders per template kind: build(store, sec, nsec, values) -> message."""

    def hdr(types, sec, nsec, frame=''):
        stamp = types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec)
        return types['std_msgs/msg/Header'](stamp=stamp, frame_id=frame)

    def b_clock(store, sec, nsec, v, row=None):
        types = store.types
        return types[CLOCK](clock=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec))

    b_clock.field_names = []

    def b_truth(store, sec, nsec, v, row=None):
        types = store.types
        return types[JOINT_STATE](
            header=hdr(types, sec, nsec),
            name=['pitch', 'yaw'],
            position=np.array([v['p0'], v['p1']]),
            velocity=np.array([v['v0'], v['v1']]),
            effort=np.array([0.0, 0.0]),
        )

    b_truth.field_names = ['p0', 'p1', 'v0', 'v1']

    def b_enc(store, sec, nsec, v, row=None):
        types = store.types
        return types[JOINT_STATE](
            header=hdr(types, sec, nsec),
            name=['pitch', 'yaw'],
            position=np.array([v['p0'], v['p1']]),
            velocity=np.zeros(0),
            effort=np.zeros(0),
        )

    b_enc.field_names = ['p0', 'p1']

    def b_mv(store, sec, nsec, v, row=None):
        types = store.types
        return types[MOTOR_VOLTAGES](header=hdr(types, sec, nsec), pitch=v['pitch'], yaw=v['yaw'])

    b_mv.field_names = ['pitch', 'yaw']

    from heli_common.contract.graph import CONTROLLER_STATE_PAIRS

    cs_arrays = list(CONTROLLER_STATE_PAIRS)

    def b_cs(store, sec, nsec, v, row=None):
        types = store.types
        arr = {k: np.array([v[f'{k}0'], v[f'{k}1']]) for k in cs_arrays}
        sat = bool(np.any(arr['command_raw'] != arr['command'])) if row is not None else False
        return types[CONTROLLER_STATE](
            header=hdr(types, sec, nsec),
            law='super_twisting',
            saturated=sat,
            measurement_age=0.0,  # lockstep: 0 (ControllerState.msg)
            **arr,
        )

    b_cs.field_names = [f'{k}{j}' for k in cs_arrays for j in (0, 1)]

    def b_imu(store, sec, nsec, v, row=None):
        types = store.types
        v3 = types['geometry_msgs/msg/Vector3']
        return types[IMU](
            header=hdr(types, sec, nsec, 'heli_body_frd'),
            orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=np.array([-1.0] + [0.0] * 8),
            angular_velocity=v3(x=v['wx'], y=v['wy'], z=v['wz']),
            angular_velocity_covariance=np.diag([4e-6] * 3).ravel(),
            linear_acceleration=v3(x=v['ax'], y=v['ay'], z=v['az']),
            linear_acceleration_covariance=np.diag([0.0025] * 3).ravel(),
        )

    b_imu.field_names = ['wx', 'wy', 'wz', 'ax', 'ay', 'az']
    return {'clock': b_clock, 'truth': b_truth, 'enc': b_enc, 'mv': b_mv, 'cs': b_cs, 'imu': b_imu}


def _signals(k: np.ndarray, tf: float, rng) -> dict[str, np.ndarray]:
    """Plausible closed-loop signals at steps ``k`` (a step to [1, 2] rad, sensor bias at tf)."""
    t = k / RATE
    sp = np.array([1.0, 2.0])
    tau = np.array([0.6, 0.9])
    x = t[:, None] / tau
    ex = np.exp(-x)
    ref = sp * (1 - (1 + x) * ex)  # critically damped prefilter
    ref_rate = sp * x * ex / tau
    ref_acc = sp * (1 - x) * ex / tau**2
    bias = np.where(t[:, None] >= tf, 0.2, 0.0)
    settle = 0.2 * (1 - np.exp(-np.clip(t[:, None] - tf, 0, None) / 0.4)) * (t[:, None] >= tf)
    wobble = 2e-3 * np.sin(2 * np.pi * 0.37 * t[:, None] + np.array([0.0, 1.0]))
    e_true = 0.05 * sp * x * np.exp(-x / 1.5) + wobble + settle
    y = ref - e_true + rng.normal(0, 2e-4, (k.size, 2))
    vel = ref_rate + rng.normal(0, 5e-3, (k.size, 2))
    q = 2 * np.pi / np.array([4096, 8192])
    enc = np.round(y / q) * q
    meas = enc + bias
    rate_est = vel + rng.normal(0, 1e-2, (k.size, 2))
    err = ref - meas
    err_rate = ref_rate - rate_est
    sliding = np.array([4.0, 3.0]) * err + err_rate
    u_eq = np.array([6.7, 1.5]) + 9.0 * ex
    raw = u_eq + np.array([0.8, 0.5]) * np.sign(sliding) + rng.normal(0, 0.3, (k.size, 2))
    cmd = np.clip(raw, [-24.0, -15.0], [24.0, 15.0])
    return {
        'ref': ref,
        'ref_rate': ref_rate,
        'ref_acc': ref_acc,
        'y': y,
        'vel': vel,
        'enc': enc,
        'meas': meas,
        'rate_est': rate_est,
        'err': err,
        'err_rate': err_rate,
        'sliding': sliding,
        'raw': raw,
        'cmd': cmd,
        'sp': np.broadcast_to(sp, ref.shape),
    }


def synthesise(path: Path, minutes: float, check: bool = True) -> dict:
    """Write the bag folder ``path`` (must not exist). Returns {topic: count}."""
    from heli_bag.typestore import heli_typestore
    from heli_bag.writer import BagWriter

    store = heli_typestore()
    builders = _builders()
    tpl = {
        kind: _Template(store, mt, builders[kind])
        for kind, mt in (
            ('clock', CLOCK),
            ('truth', JOINT_STATE),
            ('enc', JOINT_STATE),
            ('mv', MOTOR_VOLTAGES),
            ('cs', CONTROLLER_STATE),
            ('imu', IMU),
        )
    }
    cs_sat_at = _saturated_offset(store, builders['cs'])
    n = int(round(minutes * 60 * RATE))
    tf = n / RATE / 2
    sink = BagWriter(path, 'mcap', typestore=store)
    for topic, msgtype, _, dur in TOPICS:
        sink.add_topic(topic, msgtype, [_qos(dur)])
    types = store.types

    def fault_msg(sec, active):
        fd = types['heli_interfaces/msg/FaultDescription'](
            target='sensor',
            model='additive',
            magnitude=np.array([0.2, 0.2]),
            start=tf,
            duration=0.0,
            seed=0,
        )
        return types[FAULT_STATE](
            header=types['std_msgs/msg/Header'](
                stamp=types['builtin_interfaces/msg/Time'](sec=int(sec), nanosec=0), frame_id=''
            ),
            faults=[]
            if active is None
            else [types['heli_interfaces/msg/Fault'](id=1, description=fd, active=active)],
        )

    fs = {
        0: [fault_msg(0, None), fault_msg(0, False)],
        int(round(tf * RATE)): [fault_msg(tf, True)],
    }
    rng_seed = 20240607
    prev: dict[str, memoryview] = {}
    prev_len: dict[str, int] = {}
    for b0 in range(0, n, BLOCK):
        k = np.arange(b0, min(n, b0 + BLOCK))
        s = _signals(k, tf, np.random.default_rng(rng_seed + b0))
        stamps = k * DT_NS
        rng = np.random.default_rng(rng_seed + b0 + 1)
        th = s['y'][:, 0]
        acc = np.stack(
            [-9.81 * np.sin(th), np.zeros_like(th), -9.81 * np.cos(th)], 1
        ) + rng.normal(0, 0.05, (k.size, 3))
        w = np.stack([np.zeros_like(th), s['vel'][:, 0], s['vel'][:, 1]], 1) + rng.normal(
            0, 2e-3, (k.size, 3)
        )
        vals = {
            'clock': {},
            'truth': {
                'p0': s['y'][:, 0],
                'p1': s['y'][:, 1],
                'v0': s['vel'][:, 0],
                'v1': s['vel'][:, 1],
            },
            'enc': {'p0': s['enc'][:, 0], 'p1': s['enc'][:, 1]},
            'meas': {'p0': s['meas'][:, 0], 'p1': s['meas'][:, 1]},
            'mv': {'pitch': s['cmd'][:, 0], 'yaw': s['cmd'][:, 1]},
            'imu': {
                'wx': w[:, 0],
                'wy': w[:, 1],
                'wz': w[:, 2],
                'ax': acc[:, 0],
                'ay': acc[:, 1],
                'az': acc[:, 2],
            },
            'imu_raw': None,
        }
        cs_map = {
            'reference': 'ref',
            'reference_rate': 'ref_rate',
            'reference_accel': 'ref_acc',
            'measured': 'meas',
            'rate_estimate': 'rate_est',
            'error': 'err',
            'error_rate': 'err_rate',
            'sliding': 'sliding',
            'command_raw': 'raw',
            'command': 'cmd',
            'setpoint': 'sp',
        }
        vals['cs'] = {f'{f}{j}': s[src][:, j] for f, src in cs_map.items() for j in (0, 1)}
        sat = np.any(s['raw'] != s['cmd'], axis=1)
        rows = {
            '/clock': (tpl['clock'], vals['clock'], None),
            '/heli/ground_truth': (tpl['truth'], vals['truth'], None),
            '/heli/joint_states': (tpl['enc'], vals['enc'], None),
            '/heli/imu_raw': (tpl['imu'], vals['imu'], None),
            '/heli/measured_joint_states': (tpl['enc'], vals['meas'], None),
            '/heli/imu': (tpl['imu'], vals['imu'], None),
            '/heli/controller_state': (tpl['cs'], vals['cs'], {cs_sat_at: sat}),
            '/heli/voltage_cmd': (tpl['mv'], vals['mv'], None),
            '/heli/motor_voltages': (tpl['mv'], vals['mv'], None),
        }
        data: dict[str, memoryview] = {}
        length: dict[str, int] = {}
        for topic, (tp, v, flags) in rows.items():
            r = tp.rows(stamps, v, flags)
            if check:
                tp.check(r, stamps, v, [0, k.size - 1])
                if topic == '/heli/controller_state':
                    i = int(np.flatnonzero(sat)[0]) if sat.any() else 0
                    _check_cs(store, builders['cs'], r, stamps, v, sat, i)
            data[topic], length[topic] = memoryview(r.tobytes()), r.shape[1]
        for i, kk in enumerate(k):
            ts = int(kk) * DT_NS
            for topic in ORDER_NOW:
                L = length[topic]
                sink.write(topic, ts, data[topic][i * L : (i + 1) * L])
            for msg in fs.get(int(kk), ()):
                sink.write('/heli/fault_state', ts, _pad4(store.serialize_cdr(msg, FAULT_STATE)))
            if prev:
                for topic in ORDER_PREV:
                    L = prev_len[topic]
                    sink.write(topic, ts, prev[topic][:L])
            prev = {t: data[t][i * length[t] : (i + 1) * length[t]] for t in ORDER_PREV}
            prev_len = {t: length[t] for t in ORDER_PREV}
            if (kk + 1) % CHUNK == 0:
                sink.flush()
    ts = n * DT_NS
    for topic in ORDER_PREV:
        sink.write(topic, ts, prev[topic][: prev_len[topic]])
    return sink.close()


def _saturated_offset(store, build) -> int:
    """Byte offset of ControllerState.saturated (the last byte of the row)."""
    v = dict.fromkeys(build.field_names, 0.0)
    v['command_raw0'] = 1.0
    a = bytes(store.serialize_cdr(build(store, 0, 0, v), CONTROLLER_STATE))
    b = bytes(store.serialize_cdr(build(store, 0, 0, v, row=0), CONTROLLER_STATE))
    diff = [i for i in range(len(a)) if a[i] != b[i]]
    if len(diff) != 1:
        raise RuntimeError('ControllerState.saturated offset not found')
    return diff[0]


def _check_cs(store, build, rows, stamps, v, sat, i) -> None:
    sec, nsec = divmod(int(stamps[i]), 1_000_000_000)
    msg = build(store, sec, nsec, {k: float(x[i]) for k, x in v.items()}, row=i)
    if _pad4(store.serialize_cdr(msg, CONTROLLER_STATE)) != rows[
        i
    ].tobytes() or msg.saturated != bool(sat[i]):
        raise RuntimeError(f'controller_state row {i} differs from serialize_cdr')


def cached_bag(minutes: float, cache: Path) -> Path:
    """The synthetic bag of ``minutes``, synthesised on first use."""
    name = f'{minutes:g}min-{SYNTH_VERSION}'
    final = cache / name / 'bag'
    if (final / 'metadata.yaml').is_file():
        return final
    tmp = cache / f'{name}.partial'
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    t0 = time.perf_counter()
    counts = synthesise(tmp / 'bag', minutes)
    shutil.rmtree(cache / name, ignore_errors=True)
    tmp.rename(cache / name)
    size = sum(f.stat().st_size for f in final.iterdir())
    print(
        f'# synthesised {final}: {sum(counts.values())} messages, {size / 1e6:.0f} MB, '
        f'{time.perf_counter() - t0:.0f} s',
        flush=True,
    )
    return final


# ----------------------------------------------------------------------------- children


def _rss_now_kb() -> int:
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * os.sysconf('SC_PAGE_SIZE') // 1024


def _hwm_kb() -> int:
    """Peak RSS of this process image (VmHWM).

    Not ``ru_maxrss``: Linux carries that over ``fork`` + ``exec`` from the parent, so a child
    of a parent with 500 MB resident reports at least 500 MB whatever it does.
    """
    with open('/proc/self/status') as f:
        for line in f:
            if line.startswith('VmHWM:'):
                return int(line.split()[1])
    return 0


def _arrays_nbytes(run) -> int:
    total = 0
    for s in run.series.values():
        total += s.t.nbytes + sum(v.nbytes for v in s.fields.values())
    return total


def child(mode: str, bag: str) -> dict:
    out: dict = {}
    t0 = time.perf_counter()
    if mode == 'cli':  # the heli_score command (its console script calls exactly this main)
        from heli_score.cli import main as cli_main

        out['rss_imports_kb'] = _rss_now_kb()
        t1 = time.perf_counter()
        with tempfile.TemporaryFile('w+') as f:
            real, sys.stdout = sys.stdout, f
            try:
                rc = cli_main(['--json', bag])
            finally:
                sys.stdout = real
            f.seek(0)
            m = json.loads(f.read().splitlines()[-1])
        out['t_call'] = time.perf_counter() - t1
        if rc:
            raise SystemExit(f'heli_score exited {rc}')
        m.pop('bag', None)
        m['case'] = 'bench'
        out['digest'] = hashlib.sha256(json.dumps(m, sort_keys=True).encode()).hexdigest()[:16]
    elif mode == 'rosbags':
        from rosbags.highlevel import AnyReader

        out['rss_imports_kb'] = _rss_now_kb()
        n = 0
        t1 = time.perf_counter()
        with AnyReader([Path(bag)]) as reader:
            for conn, _ts, raw in reader.messages():
                reader.deserialize(raw, conn.msgtype)
                n += 1
        out['messages'] = n
        out['t_call'] = time.perf_counter() - t1
    elif mode in ('score', 'read', 'plots'):
        import heli_score.bagio
        from heli_score.bagio import read_run
        from heli_score.score import load_config, score_run

        out['heli_score'] = str(Path(heli_score.bagio.__file__).parent)
        if mode == 'plots':
            from heli_score.plots import plot_run
        cfg = load_config()
        out['rss_imports_kb'] = _rss_now_kb()
        t1 = time.perf_counter()
        run = read_run(bag)
        t2 = time.perf_counter()
        out['t_read'] = t2 - t1
        out['rss_after_read_kb'] = _rss_now_kb()
        out['hwm_read_kb'] = _hwm_kb()
        out['arrays_bytes'] = _arrays_nbytes(run)
        out['messages'] = sum(run.counts.values())
        if mode != 'read':
            res = score_run(run, 'bench', 'seconds', cfg)
            text = json.dumps(res)
            t3 = time.perf_counter()
            out['t_score'] = t3 - t2
            res.pop('bag', None)
            out['digest'] = hashlib.sha256(json.dumps(res, sort_keys=True).encode()).hexdigest()[
                :16
            ]
            if mode == 'plots':
                d = tempfile.mkdtemp(prefix='heli-bench-plots-')
                try:
                    plot_run(run, d, 'bench', int(cfg['plot_max_points']))
                finally:
                    shutil.rmtree(d, ignore_errors=True)
                out['t_plots'] = time.perf_counter() - t3
            del text
        out['t_call'] = time.perf_counter() - t1
    else:
        raise SystemExit(f'unknown mode {mode}')
    out['t_child'] = time.perf_counter() - t0
    out['hwm_kb'] = _hwm_kb()
    return out


#: mode name -> folder put first on PYTHONPATH (heli_score of another git ref, ``--compare-ref``)
REF_PATHS: dict[str, Path] = {}


def extract_ref(ref: str, dest: Path) -> Path:
    """heli_score/heli_score/*.py of git ``ref`` under ``dest`` (a folder for PYTHONPATH)."""
    repo = HERE.parent
    dest.mkdir(parents=True, exist_ok=True)
    tar = subprocess.run(
        ['git', '-C', str(repo), 'archive', ref, 'heli_score/heli_score'],
        check=True,
        capture_output=True,
    ).stdout
    subprocess.run(['tar', '-x', '-C', str(dest)], input=tar, check=True)
    return dest / 'heli_score'


def run_child(mode: str, bag: Path) -> dict:
    """One fresh process: wall (interpreter start included), cpu (``os.wait4``), peak RSS
    (VmHWM)."""
    load = loadavg()
    env = dict(os.environ)
    child_mode = mode
    if mode in REF_PATHS:
        env['PYTHONPATH'] = os.pathsep.join([str(REF_PATHS[mode]), env.get('PYTHONPATH', '')])
        child_mode = mode.split('@')[0]
    with tempfile.TemporaryFile('w+') as fout:
        argv = [sys.executable, str(Path(__file__).resolve()), '--child', child_mode, str(bag)]
        t0 = time.perf_counter()
        p = subprocess.Popen(argv, stdout=fout, env=env)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        fout.seek(0)
        text = fout.read()
    if p.returncode != 0:
        raise RuntimeError(f'{mode} child failed ({p.returncode}): {text[-500:]}')
    res = {'mode': mode, 'wall': wall, 'cpu': ru.ru_utime + ru.ru_stime, 'load': load}
    res.update(json.loads(text.splitlines()[-1]))
    return res


# ----------------------------------------------------------------------------- main


def _med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else float('nan')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--minutes', type=float, default=60.0, help='bag length (default 60)')
    ap.add_argument('--repeats', type=int, default=3, help='rounds of the timed modes')
    ap.add_argument(
        '--modes',
        default='cli,score,rosbags',
        help='comma list of cli, score, rosbags, plots (default cli,score,rosbags)',
    )
    ap.add_argument('--plots', action='store_true', help='also time score + plots (one round)')
    ap.add_argument(
        '--scaling', default='10,30,60', help='bag minutes for the memory scaling ("" to skip)'
    )
    ap.add_argument(
        '--cache',
        type=Path,
        default=Path(tempfile.gettempdir()) / 'heli-bench-score',
        help='where synthetic bags are kept',
    )
    ap.add_argument('--out', type=Path, default=HERE / 'out' / 'score-hour.txt')
    ap.add_argument(
        '--compare-ref',
        metavar='REF',
        action='append',
        default=[],
        help='also time the score mode with heli_score/heli_score of git REF '
        '(e.g. main: before/after in the same run)',
    )
    ap.add_argument('--child', nargs=2, metavar=('MODE', 'BAG'), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(*args.child)))
        return 0

    lines: list[str] = []

    def say(s=''):
        print(s, flush=True)
        lines.append(s)

    say('# bench_score_hour.py ' + ' '.join(sys.argv[1:] if argv is None else argv))
    say(
        f'date: {time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}; nproc: {os.cpu_count()}; '
        f'python {sys.version.split()[0]}; numpy {np.__version__}; '
        f'rosbags {_version("rosbags")}; loadavg at start {loadavg()}'
    )
    bag = cached_bag(args.minutes, args.cache)
    size = sum(f.stat().st_size for f in bag.iterdir())
    say(f'bag: {bag} ({size / 1e6:.0f} MB)')

    modes = [m for m in args.modes.split(',') if m]
    refdir = Path(tempfile.mkdtemp(prefix='heli-bench-ref-'))
    for ref in args.compare_ref:
        name = f'score@{ref}'
        REF_PATHS[name] = extract_ref(ref, refdir / ref.replace('/', '_'))
        REF_PATHS[f'read@{ref}'] = REF_PATHS[name]
        modes.insert(modes.index('score') if 'score' in modes else 0, name)
    rounds = []
    for r in range(args.repeats):
        row = {}
        for m in modes:
            row[m] = run_child(m, bag)
            x = row[m]
            say(
                f'round {r + 1} {m:12s} wall {x["wall"]:7.2f} s  '
                f'call {x.get("t_call", float("nan")):7.2f} s'
                f'  read {x.get("t_read", float("nan")):6.2f}  '
                f'score {x.get("t_score", float("nan")):5.2f}'
                f'  cpu {x["cpu"]:7.2f} s  peak {x["hwm_kb"] / 1024:7.0f} MB'
                f'  msgs {x.get("messages", "-")}  digest {x.get("digest", "-")}  load {x["load"]}'
            )
        rounds.append(row)
    if args.plots:
        x = run_child('plots', bag)
        say(
            f'plots    wall {x["wall"]:7.2f} s  read {x["t_read"]:6.2f}  score {x["t_score"]:5.2f}'
            f'  plots {x["t_plots"]:5.2f} s  peak {x["hwm_kb"] / 1024:7.0f} MB  load {x["load"]}'
        )

    say()
    say(f'## medians of {args.repeats} rounds, {args.minutes:g} min bag')
    say(
        '| mode | wall s (process) | cpu s (process) | call s | read_run s | score_run s | '
        'peak RSS MB | load avg |'
    )
    say('|---|---:|---:|---:|---:|---:|---:|---|')
    for m in modes:
        xs = [row[m] for row in rounds]
        say(
            f'| {m} | {_med([x["wall"] for x in xs]):.2f} | {_med([x["cpu"] for x in xs]):.2f} | '
            f'{_med([x.get("t_call") for x in xs]):.2f} | '
            f'{_med([x.get("t_read") for x in xs]):.2f} | '
            f'{_med([x.get("t_score") for x in xs]):.2f} | '
            f'{_med([x["hwm_kb"] for x in xs]) / 1024:.0f} | '
            f'{", ".join(x["load"].split()[0] for x in xs)} |'
        )
    if 'rosbags' in modes:
        for m in [x for x in modes if x.startswith('score')] + ['cli']:
            if m in modes:
                key = 'wall' if m == 'cli' else 't_call'
                ratios = [row['rosbags']['t_call'] / row[m][key] for row in rounds]
                cpu = [row['rosbags']['cpu'] / row[m]['cpu'] for row in rounds]
                say(
                    f'ratio rosbags deserialise / {m} ({key}), per round: '
                    + ', '.join(f'{q:.1f}' for q in ratios)
                    + f'; median {_med(ratios):.1f}x'
                    + f' (process cpu s: median {_med(cpu):.1f}x)'
                )
    for m in [x for x in modes if '@' in x]:
        r = [row[m]['t_call'] / row['score']['t_call'] for row in rounds]
        say(
            f'ratio {m} / score (t_call), per round: '
            + ', '.join(f'{q:.1f}' for q in r)
            + f'; median {_med(r):.1f}x'
        )
        r = [row[m]['t_read'] / row['score']['t_read'] for row in rounds]
        say(
            f'ratio {m} / score (read_run), per round: '
            + ', '.join(f'{q:.1f}' for q in r)
            + f'; median {_med(r):.1f}x'
        )
    digests = {
        m: sorted({row[m].get('digest') for row in rounds})
        for m in modes
        if rounds[0][m].get('digest')
    }
    same = len({d for v in digests.values() for d in v}) == 1
    say(
        'metrics digests: '
        + '; '.join(f'{m} {",".join(v)}' for m, v in digests.items())
        + (' (identical)' if same else ' (DIFFER)')
    )

    if args.scaling:
        say()
        say('## memory scaling (one child each)')
        say(
            'MB = MiB; arrays: bytes of every array read_run returned; beyond = peak - RSS after '
            'imports - arrays'
        )
        say(
            '| bag min | messages read | mode | arrays MB | RSS after imports MB | peak RSS MB | '
            'beyond arrays MB | (peak - imports) / arrays | read_run s | load avg |'
        )
        say('|---:|---:|---|---:|---:|---:|---:|---:|---:|---|')
        for mins in [float(x) for x in args.scaling.split(',') if x]:
            b = cached_bag(mins, args.cache)
            for m in ['read', 'score'] + [
                f'{k}@{ref}' for ref in args.compare_ref for k in ('read', 'score')
            ]:
                x = run_child(m, b)
                base = x['rss_imports_kb'] / 1024
                peak = x['hwm_kb'] / 1024
                arr = x['arrays_bytes'] / 2**20
                say(
                    f'| {mins:g} | {x["messages"]} | {m} | {arr:.0f} | {base:.0f} | {peak:.0f} | '
                    f'{peak - base - arr:.0f} | {(peak - base) / arr:.2f} | {x["t_read"]:.2f} | '
                    f'{x["load"]} |'
                )
    shutil.rmtree(refdir, ignore_errors=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text('\n'.join(lines) + '\n')
    print(f'# written {args.out}')
    return 0


def _version(name: str) -> str:
    from importlib.metadata import version

    try:
        return version(name)
    except Exception:  # noqa: BLE001
        return '?'


if __name__ == '__main__':
    sys.exit(main())
