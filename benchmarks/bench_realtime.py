"""Realtime mode at 200 Hz: missed periods, period jitter, answer latency, beside bare baselines.

Phases (one after the other, each on a leased ROS domain of its own, same run):

  bare-1hop       benchmarks/bare_realtime.py timer + echo (the issue's "bare one-hop timer");
                  the timer anchors its grid at its first tick, as heli_sim_node does
  bare-1hop-half  the same with half a period of tolerance in the anchor (the proposed sim fix)
  bare-4hop       bare_realtime.py timer + relay + ctrl: the heli graph's four hops, no work
  graph           heli_sim_node (mode realtime) + heli_fault_injector + heli_smc_controller
                  (super_twisting, step [1, 2] rad); nodes and bare scripts use --executor
                  (HELI_EXECUTOR for the nodes)
  graph-noimu     the same with the sim's imu.enable:=false (no /heli/imu_raw, /heli/imu)
  graph-rec       graph + heli_record (the main use: the three nodes recorded as a user does)
  graph-rec-hog   graph-rec while a busy loop (``python -c 'while True: pass'``) hogs a core

Each phase runs a **probe in a process of its own** that does not spin an executor: every 20 ms
it takes whatever its deep-history (1000) raw subscriptions hold, with the DDS sample info.
All times are Fast DDS's own: ``source_timestamp`` (set by the writer when it publishes) and
``received_timestamp`` (set by the probe's DDS receive thread), both CLOCK_REALTIME on this one
machine, so the probe's own scheduling delays do not enter any figure. Every node copies the
measurement's header stamp into its answer (controller ``_publish``: ``cmd.header.stamp =
msg.header.stamp``; injector: ``header=msg.header``), so a sample and its answers pair by stamp.

Figures over the measurement window (``--seconds`` after ``--warmup`` s of the first sample):

* samples published / expected, missed periods (graph: the sim's ``~/missed_periods`` counter over
  the window; all: samples published within T/2 of the previous one = caught up in a burst);
* period jitter: |inter-publication interval - T| (writer timestamps of /heli/joint_states) and
  |inter-arrival - T| at the probe; tick lateness: publication time minus the ideal grid t0 + k T
  (realtime clock mapped to the monotonic clock with pairs read every second; t0 = the earliest);
* latency: arrival of the answer at the probe (``/heli/motor_voltages`` stamped t_k, received
  timestamp) minus publication of the sample (``/heli/joint_states`` t_k, source timestamp): all
  four hops and both nodes' callbacks, up to the plant's DDS reader (a proxy: the probe is a second
  reader of the same write, served one unicast send before or after the sim; the sim's own
  executor dispatch of the answer is not in it); share of answers later than T; answers missing;
* per hop (writer timestamps): sim -> injector publishes measured, -> controller publishes cmd,
  -> injector publishes motor voltages, -> arrival at the probe;
* applied on time (graph, exact, from the plant itself): ``/heli/ground_truth`` t_{k+1} carries
  in ``effort`` the voltages the plant applied over [t_k, t_{k+1}]; the answer to sample k was in
  time iff they equal the answer stamped t_k (samples whose answer equals the previous one are
  ambiguous and left out).

Usage:  source ./env.sh && python benchmarks/bench_realtime.py [--seconds 600]
        [--baseline-seconds 60] [--executor single|events]
        [--variants bare-1hop,bare-1hop-half,bare-4hop,graph,bare-1hop:after,bare-4hop:after]
        [--chrt PRIO] [--profile DIR]
        [--out benchmarks/out/realtime.txt] [--json FILE] [--keep DIR]
        (a variant KIND:TAG is KIND run again, e.g. after the graph)
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from heli_common.system.procs import NodeProcess, find_executable
from heli_common.system.rosenv import lease_domain, ros_environment

HERE = Path(__file__).resolve().parent
T_NS = 5_000_000  # 200 Hz
CLK_TCK = os.sysconf('SC_CLK_TCK')

GRAPH_TOPICS = {
    'js': ('/heli/joint_states', 'JointState'),
    'meas': ('/heli/measured_joint_states', 'JointState'),
    'cmd': ('/heli/voltage_cmd', 'MotorVoltages'),
    'mv': ('/heli/motor_voltages', 'MotorVoltages'),
    'gt': ('/heli/ground_truth', 'JointState'),
    'missed': ('/heli_sim_node/missed_periods', 'UInt64'),
    'late': ('/heli_sim_node/late_answers', 'UInt64'),
}
BARE4_TOPICS = {
    'js': ('/bare/js', 'Header'),
    'meas': ('/bare/meas', 'Header'),
    'cmd': ('/bare/cmd', 'Header'),
    'mv': ('/bare/volt', 'Header'),
}
BARE1_TOPICS = {'js': ('/bare/js', 'Header'), 'mv': ('/bare/volt', 'Header')}
KEEP_RAW = ('mv', 'gt', 'missed', 'late')  # roles whose payload the analysis needs


# ---------------------------------------------------------------------------------------------
# probe (its own process)
def probe_main(out: str, topics: dict, seconds: float, deadline: float) -> int:
    """Take every sample of ``topics`` with its DDS timestamps until ``seconds`` after the first
    /js sample (or ``deadline`` wall s without one); pickle them to ``out``."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header, UInt64

    from heli_interfaces.msg import MotorVoltages

    types = {
        'JointState': JointState,
        'MotorVoltages': MotorVoltages,
        'Header': Header,
        'UInt64': UInt64,
    }
    rclpy.init()
    node = rclpy.create_node('rt_probe')
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    subs = {}
    rec = {}
    for role, (name, tname) in topics.items():
        subs[role] = node.create_subscription(
            types[tname], name, lambda _m: None, latched if tname == 'UInt64' else deep, raw=True
        )
        rec[role] = {'topic': name, 'stamp': [], 'src': [], 'rcv': [], 'raw': []}
    pairs = []

    def clock_pair() -> None:
        m1 = time.monotonic_ns()
        r = time.time_ns()
        m2 = time.monotonic_ns()
        pairs.append((r, (m1 + m2) // 2, m2 - m1))

    start = time.monotonic()
    first = None
    next_pair = 0.0
    clock_pair()
    try:
        while True:
            now = time.monotonic()
            if first is None and now - start > deadline:
                print('probe: no sample within the deadline', flush=True)
                break
            if first is not None and now - first > seconds:
                break
            if now >= next_pair:
                clock_pair()
                next_pair = now + 1.0
            for role, sub in subs.items():
                r = rec[role]
                keep = role in KEEP_RAW
                with sub.handle:
                    while True:
                        got = sub.handle.take_message(sub.msg_type, True)
                        if got is None:
                            break
                        data, info = got
                        if role in ('missed', 'late'):  # std_msgs/UInt64 counters
                            r['stamp'].append(struct.unpack_from('<Q', data, 4)[0])
                        else:
                            sec, nsec = struct.unpack_from('<iI', data, 4)
                            r['stamp'].append(sec * 1_000_000_000 + nsec)
                        r['src'].append(info['source_timestamp'])
                        r['rcv'].append(info['received_timestamp'])
                        if keep:
                            r['raw'].append(data)
                        if first is None and role == 'js':
                            first = time.monotonic()
                            print('probe: first sample', flush=True)
            time.sleep(0.02)
    finally:
        clock_pair()
        with open(out, 'wb') as f:
            pickle.dump({'topics': rec, 'clock_pairs': pairs}, f)
        print('probe: done', flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# ---------------------------------------------------------------------------------------------
# statistics
def _pct(a) -> dict:
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return {'n': 0, 'p50': float('nan'), 'p99': float('nan'), 'max': float('nan')}
    return {
        'n': int(a.size),
        'p50': float(np.percentile(a, 50)),
        'p99': float(np.percentile(a, 99)),
        'max': float(a.max()),
    }


def _by_stamp(r: dict) -> dict[int, int]:
    """Stamp -> index of its first sample."""
    idx: dict[int, int] = {}
    for i, s in enumerate(r['stamp']):
        idx.setdefault(s, i)
    return idx


def _positions(raw: list[bytes]) -> np.ndarray:
    """JointState positions [pitch, yaw], shape (n, 2)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    return np.array(
        [list(deserialize_message(b, JointState).position[:2]) for b in raw], dtype=float
    ).reshape(-1, 2)


def _values(raw: list[bytes], tname: str) -> np.ndarray:
    from rclpy.serialization import deserialize_message

    if tname == 'MotorVoltages':
        from heli_interfaces.msg import MotorVoltages

        return np.array(
            [[m.pitch, m.yaw] for m in (deserialize_message(b, MotorVoltages) for b in raw)],
            dtype=float,
        )
    from sensor_msgs.msg import JointState

    out = []
    for b in raw:
        m = deserialize_message(b, JointState)
        out.append(list(m.effort[:2]) if len(m.effort) >= 2 else [np.nan, np.nan])
    return np.array(out, dtype=float)


def analyse(data: dict, topics: dict, warmup: float, seconds: float) -> dict:
    rec = data['topics']
    js = rec['js']
    if not js['stamp']:
        raise RuntimeError('no sample received')
    k_all = np.array(js['stamp'], dtype=np.int64) // T_NS
    src_all = np.array(js['src'], dtype=np.int64)
    rcv_all = np.array(js['rcv'], dtype=np.int64)
    order = np.argsort(k_all, kind='stable')
    k_all, src_all, rcv_all = k_all[order], src_all[order], rcv_all[order]
    keep = np.concatenate([[True], np.diff(k_all) != 0])  # first copy of each stamp
    k_all, src_all, rcv_all = k_all[keep], src_all[keep], rcv_all[keep]
    t_first = src_all[0]
    w0 = t_first + int(warmup * 1e9)
    w1 = w0 + int(seconds * 1e9)
    win = (src_all >= w0) & (src_all < w1)
    k, src, rcv = k_all[win], src_all[win], rcv_all[win]
    res: dict = {
        'window_s': seconds,
        'samples': int(k.size),
        'expected': int(seconds * 1e9 // T_NS),
    }
    res['stamp_gaps'] = int(np.sum(np.diff(k) - 1))  # stamps never published (should be 0)

    # period jitter and bursts
    contiguous = np.diff(k) == 1
    ipi = np.diff(src)[contiguous]
    iai = np.diff(rcv)[contiguous]
    res['burst_samples'] = int(np.sum(ipi < T_NS // 2))
    # ticks: samples published within T/2 of the previous one belong to the same tick. A tick of
    # two samples after a normal gap (< 1.5 T) and followed by a skipped tick (> 1.5 T) is the
    # sim's anchor artefact: t0 is set from the first tick's wall time, so a tick only slightly
    # later than the first one (< T/2) finds two samples due and the next one none
    gaps = np.diff(src)
    starts = np.concatenate([[0], np.nonzero(gaps >= T_NS // 2)[0] + 1])
    sizes = np.diff(np.concatenate([starts, [src.size]]))
    before = np.concatenate([[T_NS], gaps[starts[1:] - 1]])
    after = np.concatenate([gaps[starts[1:] - 1], [T_NS]])
    res['ticks'] = int(starts.size)
    res['burst_ticks'] = int(np.sum(sizes > 1))
    res['spurious_double_ticks'] = int(
        np.sum((sizes == 2) & (before < 1.5 * T_NS) & (after > 1.5 * T_NS))
    )
    res['jitter_pub_ms'] = _pct(np.abs(ipi - T_NS) / 1e6)
    res['jitter_arr_ms'] = _pct(np.abs(iai - T_NS) / 1e6)
    # tick lateness against the ideal grid: realtime -> monotonic with the probe's clock pairs
    pairs = np.array(data['clock_pairs'], dtype=np.int64)
    off = pairs[:, 1] - pairs[:, 0]  # monotonic - realtime
    mono = src + np.interp(src.astype(float), pairs[:, 0].astype(float), off.astype(float)).astype(
        np.int64
    )
    late = mono - k * T_NS
    late = late - late.min()
    res['tick_late_ms'] = _pct(late / 1e6)
    res['clock_offset_drift_us'] = float((off.max() - off.min()) / 1e3)
    res['ticks_late_gt_T'] = int(np.sum(late > T_NS))

    # latency to the answer
    mv = rec['mv']
    mv_idx = _by_stamp(mv)
    # answers stamped off the 5 ms grid within the window: the controller's watchdog (0 V)
    res['answers_off_grid'] = int(
        sum(1 for s in mv_idx if k[0] * T_NS <= s <= k[-1] * T_NS and s % T_NS)
    )
    lat, lat_pub, dead = [], [], []
    missing = 0
    next_src = dict(zip((k_all * T_NS).tolist(), np.roll(src_all, -1).tolist()))
    for kk, s_js in zip(k.tolist(), src.tolist()):
        i = mv_idx.get(kk * T_NS)
        if i is None:
            missing += 1
            continue
        lat.append(mv['rcv'][i] - s_js)
        lat_pub.append(mv['src'][i] - s_js)
        dead.append(mv['rcv'][i] > next_src[kk * T_NS])
    lat = np.array(lat, dtype=float)
    res['answers_missing'] = missing
    res['latency_ms'] = _pct(lat / 1e6)
    res['latency_gt_T'] = int(np.sum(lat > T_NS))
    res['latency_gt_T_share'] = float(np.mean(lat > T_NS)) if lat.size else float('nan')
    res['latency_answer_pub_ms'] = _pct(np.array(lat_pub) / 1e6)
    res['after_next_sample'] = int(np.sum(dead))
    res['after_next_sample_share'] = float(np.mean(dead)) if dead else float('nan')

    # per hop, writer timestamps
    if 'meas' in rec and 'cmd' in rec:
        chain = [('js', src_all, dict(zip((k_all * T_NS).tolist(), src_all.tolist())))]
        for role in ('meas', 'cmd', 'mv'):
            r = rec[role]
            d = {}
            for s, t in zip(r['stamp'], r['src']):
                d.setdefault(s, t)
            chain.append((role, None, d))
        hops = {}
        names = ['sim->inj pub measured', 'inj->ctrl pub cmd', 'ctrl->inj pub voltages']
        for (a, _, da), (b, _, db), name in zip(chain[:-1], chain[1:], names):
            v = [db[s] - da[s] for s in (k * T_NS).tolist() if s in da and s in db]
            hops[name] = _pct(np.array(v) / 1e6)
        v = [
            mv['rcv'][i] - mv['src'][i]
            for s, i in mv_idx.items()
            if w0 <= mv['src'][i] < w1 + T_NS
        ]
        hops['inj->plant reader (probe)'] = _pct(np.array(v) / 1e6)
        res['hops_ms'] = hops

    # the sim's counters over the window (latched, published once a second when changed: the
    # value before w0 against the last one before w1)
    for role, key in (('missed', 'sim_missed_periods'), ('late', 'sim_late_answers')):
        if role in rec and rec[role]['stamp']:
            vals, src_m = rec[role]['stamp'], rec[role]['src']
            before = [v for v, t in zip(vals, src_m) if t < w0]
            upto = [v for v, t in zip(vals, src_m) if t < w1]
            res[key] = int((upto[-1] if upto else 0) - (before[-1] if before else 0))
            res[key + '_total'] = int(vals[-1])

    # the setpoint held: worst true |e| against [1, 2] rad over the window (ground truth)
    if 'gt' in rec and rec['gt']['stamp']:
        g_src = np.array(rec['gt']['src'], dtype=np.int64)
        inside = (g_src >= w0) & (g_src < w1)
        if inside.any():
            pos = _positions([b for b, i in zip(rec['gt']['raw'], inside) if i])
            err = np.abs(pos - [1.0, 2.0]).max(axis=0)
            res['worst_error'] = err.tolist()
            res['band_held'] = {
                f'{b:.0%}': bool(err[0] <= b and err[1] <= 2 * b) for b in (0.02, 0.05)
            }

    # applied on time: ground truth t_{k+1}.effort is the command the plant held over
    # [t_k, t_{k+1}]; find which answer it was (values are float64, exact): lag 1 = on time
    if 'gt' in rec and rec['gt']['stamp']:
        gt = rec['gt']
        gt_idx = _by_stamp(gt)
        eff = _values(gt['raw'], 'JointState')
        u = _values(mv['raw'], 'MotorVoltages') if mv['raw'] else np.zeros((0, 2))
        newest: dict[tuple, int] = {}
        for x, s in zip(u.tolist(), mv['stamp']):
            newest[tuple(x)] = max(s, newest.get(tuple(x), s))
        lags, unknown, ambiguous = [], 0, 0
        for kk in k.tolist():
            j = gt_idx.get((kk + 1) * T_NS)
            if j is None:
                continue
            i_now, i_prev = mv_idx.get(kk * T_NS), mv_idx.get((kk - 1) * T_NS)
            if i_now is not None and i_prev is not None and np.array_equal(u[i_now], u[i_prev]):
                ambiguous += 1  # the same voltages twice: cannot tell which one was applied
                continue
            s = newest.get(tuple(eff[j].tolist()))
            if s is None or s > kk * T_NS:
                unknown += 1  # safe voltages, or an answer the probe never saw
                continue
            lags.append((kk + 1) - s // T_NS)  # periods from the sample to the step using it
        lags = np.array(lags, dtype=int)
        n = lags.size + unknown
        res['applied'] = {
            'n': int(n),
            'on_time': int(np.sum(lags == 1)),
            'late': int(np.sum(lags > 1) + unknown),
            'unknown': int(unknown),
            'ambiguous': int(ambiguous),
            'late_share': float((np.sum(lags > 1) + unknown) / n) if n else float('nan'),
            'lag_periods': _pct(lags),
        }
    return res


# ---------------------------------------------------------------------------------------------
# phases
def _cpu_s(pid: int) -> float:
    try:
        f = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(f[11]) + int(f[12])) / CLK_TCK
    except (OSError, IndexError, ValueError):
        return float('nan')


def _machine_busy_s() -> float:
    """CPU seconds all cores spent busy since boot (/proc/stat: all but idle and iowait)."""
    f = [int(x) for x in Path('/proc/stat').read_text().splitlines()[0].split()[1:]]
    return (sum(f[:8]) - f[3] - f[4]) / CLK_TCK


def _start_profiles(procs: list, labels: dict, seconds: float, outdir: Path) -> list:
    """py-spy (raw collapsed stacks, --nonblocking) on every node process for ``seconds``."""
    spy = os.environ.get('PY_SPY', 'py-spy')
    outdir.mkdir(parents=True, exist_ok=True)
    return [
        subprocess.Popen(
            [
                spy,
                'record',
                '--nonblocking',
                '--format',
                'raw',
                '-r',
                '200',
                '-d',
                str(int(seconds)),
                '-p',
                str(p.pid),
                '-o',
                str(outdir / f'{labels[id(p)]}.txt'),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for p in procs
    ]


def run_phase(
    kind: str,
    seconds: float,
    warmup: float,
    executor: str,
    tmp: Path,
    keep_data: bool = False,
    profile: Path | None = None,
    rt_prio: int = 0,
) -> dict:
    topics = {
        'graph': GRAPH_TOPICS,
        'graph-noimu': GRAPH_TOPICS,
        'graph-rec': GRAPH_TOPICS,
        'graph-rec-hog': GRAPH_TOPICS,
        'bare-4hop': BARE4_TOPICS,
        'bare-1hop': BARE1_TOPICS,
        'bare-1hop-half': BARE1_TOPICS,
    }[kind]
    load0 = os.getloadavg()
    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp / 'ros')
        env['HELI_EXECUTOR'] = executor
        tag = f'{kind}_{executor}_{time.time_ns()}'
        out = tmp / f'probe_{tag}.pkl'
        labels: dict[int, str] = {}

        def start(label: str, exe: str, args: list[str]) -> NodeProcess:
            if rt_prio:  # SCHED_FIFO: chrt execs the program, so the pid is the program's
                args, exe = (
                    ['-f', str(rt_prio), exe if os.sep in exe else find_executable(exe), *args],
                    'chrt',
                )
            p = NodeProcess(exe, args, env=env, log_path=tmp / f'{label}_{tag}.log')
            labels[id(p)] = label
            return p

        probe = start(
            'probe',
            sys.executable,
            [
                __file__,
                '--probe',
                str(out),
                '--probe-topics',
                json.dumps(topics),
                '--probe-seconds',
                str(warmup + seconds + 1.5),
            ],
        )
        procs: list[NodeProcess] = []
        py, bare = sys.executable, str(HERE / 'bare_realtime.py')
        # (the hog, if any, is in procs so that it is stopped; its CPU is reported apart)
        ex = ['--executor', executor]
        try:
            time.sleep(1.0)  # the probe subscribes first
            if kind.endswith('-hog'):
                procs.append(start('hog', py, ['-c', 'while True: pass']))
            if kind.startswith('graph'):
                procs.append(start('fault_injector', 'heli_fault_injector', []))
                procs.append(
                    start(
                        'smc_controller',
                        'heli_smc_controller',
                        ['--ros-args', '-p', 'law:=super_twisting'],
                    )
                )
                if kind.startswith('graph-rec'):
                    procs.append(
                        start('heli_record', 'heli_record', ['-o', str(tmp / f'bag_{tag}')])
                    )
                time.sleep(2.0)
                imu = ['-p', 'imu.enable:=false'] if kind == 'graph-noimu' else []
                procs.append(
                    start(
                        'sim_node', 'heli_sim_node', ['--ros-args', '-p', 'mode:=realtime', *imu]
                    )
                )
            else:
                roles = ('echo',) if kind.startswith('bare-1hop') else ('relay', 'ctrl')
                for role in roles:
                    procs.append(start(role, py, [bare, role, *ex]))
                time.sleep(2.0)
                anchor = ['--anchor', 'half'] if kind.endswith('-half') else []
                procs.append(start('timer', py, [bare, 'timer', *ex, *anchor]))
            if not probe.wait_for_output('probe: first sample', timeout=60.0):
                raise RuntimeError(
                    f'no sample: {probe.output()[-800:]} {procs[-1].output()[-1500:]}'
                )
            time.sleep(warmup)
            cpu0 = {labels[id(p)]: _cpu_s(p.pid) for p in [*procs, probe]}
            c0 = time.monotonic()
            busy0 = _machine_busy_s()
            loads = [os.getloadavg()[0]]
            spies = (
                _start_profiles(procs, labels, min(seconds, 30.0), profile / kind)
                if profile
                else []
            )
            cpu_probe = [_cpu_s(probe.pid)]
            while probe.alive() and time.monotonic() - c0 < seconds + 120.0:
                cpu_probe[0] = _cpu_s(probe.pid)  # the last reading before it exits
                if time.monotonic() - c0 > 10.0 * len(loads):
                    loads.append(os.getloadavg()[0])
                time.sleep(0.5)
            c1 = time.monotonic()
            busy1 = _machine_busy_s()
            for sp in spies:
                sp.wait(timeout=60.0)
            cpu1 = {labels[id(p)]: _cpu_s(p.pid) for p in procs}
            cpu1['probe'] = cpu_probe[0]
            dead = [p.name for p in procs if not p.alive()]
        finally:
            for p in procs:
                p.stop(timeout=10.0)
            probe.stop(timeout=10.0)
        if dead:
            raise RuntimeError(f'died during the run: {dead}')
        with open(out, 'rb') as f:
            data = pickle.load(f)
    res = analyse(data, topics, warmup, seconds)
    span = c1 - c0
    res['cpu_pct'] = {n: 100.0 * (cpu1[n] - cpu0[n]) / span for n in cpu1}
    res['load'] = [load0[0], os.getloadavg()[0]]
    res['load_samples'] = loads  # 1-min load average every 10 s of the window
    machine = 100.0 * (busy1 - busy0) / span  # % of one core, all cores
    ours = sum(res['cpu_pct'].values())
    res['machine_cpu_pct'] = machine
    res['others_cpu_pct'] = machine - ours  # everything not of this phase (other engineers)
    logs = ' '.join(p.output() for p in procs)
    for line in logs.splitlines():
        if 'missed periods:' in line:
            res['log_missed_line'] = line.strip()
    if keep_data:
        res['probe_data'] = str(out)
    else:
        out.unlink()
    return res


# ---------------------------------------------------------------------------------------------
# report
def _fmt_pct(d: dict) -> str:
    return f'{d["p50"]:.3f} / {d["p99"]:.3f} / {d["max"]:.2f}'


def report(results: dict, executor: str, meta: dict) -> str:
    L = []
    cpu = next(
        (
            ln.split(':', 1)[1].strip()
            for ln in Path('/proc/cpuinfo').read_text().splitlines()
            if ln.startswith('model name')
        ),
        '?',
    )
    L.append(f'date: {meta.get("date", "?")}; cpu: {cpu}')
    L.append(f'uptime start: {meta["uptime0"]}')
    L.append(f'uptime end:   {meta["uptime1"]}')
    L.append(
        f'nproc {os.cpu_count()}; executor of the nodes and bare scripts: {executor}; '
        f'probe: polling (no executor), DDS timestamps; T = 5 ms; scheduling: '
        f'{"SCHED_FIFO " + str(meta["chrt"]) if meta.get("chrt") else "normal (CFS)"}'
    )
    kinds = list(results)
    L.append('')
    L.append('| figure (ms: p50 / p99 / max) | ' + ' | '.join(kinds) + ' |')
    L.append('|---|' + '---:|' * len(kinds))

    def row(name, f):
        cells = []
        for kd in kinds:
            try:
                cells.append(f(results[kd]))
            except (KeyError, TypeError):
                cells.append('–')
        L.append(f'| {name} | ' + ' | '.join(cells) + ' |')

    row(
        'window s, load avg start-end',
        lambda r: f'{r["window_s"]:g} s, {r["load"][0]:.2f}-{r["load"][1]:.2f}',
    )
    row(
        'load avg over the window min / mean / max',
        lambda r: (
            f'{min(r["load_samples"]):.2f} / '
            f'{sum(r["load_samples"]) / len(r["load_samples"]):.2f} / {max(r["load_samples"]):.2f}'
        ),
    )
    row(
        'CPU of others on the machine, % of one core (of 200)',
        lambda r: f'{r["others_cpu_pct"]:.0f}',
    )
    row('samples / expected', lambda r: f'{r["samples"]} / {r["expected"]}')
    row('missed periods (node counter)', lambda r: f'{r["sim_missed_periods"]}')
    row(
        'late answers (node counter: answer after the next tick)',
        lambda r: f'{r["sim_late_answers"]} ({100 * r["sim_late_answers"] / r["samples"]:.3f} %)',
    )
    row(
        'worst true |e| pitch / yaw, rad; 2 % band held',
        lambda r: (
            f'{r["worst_error"][0]:.4f} / {r["worst_error"][1]:.4f}; '
            f'{"yes" if r["band_held"]["2%"] else "NO"}'
        ),
    )
    row(
        'samples caught up in a burst',
        lambda r: f'{r["burst_samples"]} ({100 * r["burst_samples"] / r["samples"]:.3f} %)',
    )
    row('of which double ticks of the anchor artefact', lambda r: f'{r["spurious_double_ticks"]}')
    row('period jitter |publication interval - T|', lambda r: _fmt_pct(r['jitter_pub_ms']))
    row('period jitter |arrival interval - T| (probe)', lambda r: _fmt_pct(r['jitter_arr_ms']))
    row('tick lateness vs ideal grid', lambda r: _fmt_pct(r['tick_late_ms']))
    row(
        '**latency** sample published -> answer at plant reader',
        lambda r: _fmt_pct(r['latency_ms']),
    )
    row(
        'answers later than T (5 ms)',
        lambda r: f'{r["latency_gt_T"]} ({100 * r["latency_gt_T_share"]:.3f} %)',
    )
    row(
        'answers after the next sample was published',
        lambda r: f'{r["after_next_sample"]} ({100 * r["after_next_sample_share"]:.3f} %)',
    )
    row('answers missing', lambda r: f'{r["answers_missing"]}')
    row(
        'answer published (last node) - sample published',
        lambda r: _fmt_pct(r['latency_answer_pub_ms']),
    )
    for h in (
        'sim->inj pub measured',
        'inj->ctrl pub cmd',
        'ctrl->inj pub voltages',
        'inj->plant reader (probe)',
    ):
        row(f'hop: {h}', lambda r, h=h: _fmt_pct(r['hops_ms'][h]))
    row(
        'steps not using the answer to the sample before (exact, ground truth)',
        lambda r: (
            f'{r["applied"]["late"]} / {r["applied"]["n"]} '
            f'({100 * r["applied"]["late_share"]:.3f} %; {r["applied"]["ambiguous"]} ambiguous)'
        ),
    )
    row(
        'age of the command applied, periods (1 = on time)',
        lambda r: (
            f'{r["applied"]["lag_periods"]["p50"]:.0f} / '
            f'{r["applied"]["lag_periods"]["p99"]:.0f} / '
            f'{r["applied"]["lag_periods"]["max"]:.0f}'
        ),
    )
    row(
        'CPU % of one core per process',
        lambda r: ', '.join(f'{n} {v:.0f}' for n, v in r['cpu_pct'].items() if v == v),
    )
    L.append('')
    nodes = ('sim_node', 'fault_injector', 'smc_controller')
    bare4 = next((results[kd] for kd in results if kd.split(':')[0] == 'bare-4hop'), None)
    for gk in [kd for kd in results if kd.startswith('graph')]:
        g = results[gk]
        if bare4 is not None:
            ours = sum(g['cpu_pct'].get(n, 0.0) for n in nodes)
            theirs = sum(bare4['cpu_pct'].get(n, 0.0) for n in ('timer', 'relay', 'ctrl'))
            L.append(
                f'{gk}: CPU of the three nodes {ours:.0f} % of a core, bare four-hop chain '
                f'{theirs:.0f} %: {ours / theirs:.2f}x (goal 1.2x); heli_record '
                f'{g["cpu_pct"].get("heli_record", float("nan")):.0f} % (goal < 20 %)'
            )
        for base in [kd for kd in results if kd.split(':')[0] in ('bare-1hop', 'bare-4hop')]:
            b = results[base]
            L.append(
                f'ratio {gk} / {base}: latency p50 '
                f'{g["latency_ms"]["p50"] / b["latency_ms"]["p50"]:.2f}x, '
                f'p99 {g["latency_ms"]["p99"] / b["latency_ms"]["p99"]:.2f}x; '
                f'period jitter p99 {g["jitter_pub_ms"]["p99"] / b["jitter_pub_ms"]["p99"]:.2f}x'
            )
        ok1 = g['latency_gt_T_share'] < 0.001
        ok2 = g['latency_ms']['p99'] < 3.0
        L.append(
            f'{gk}: goal < 0.1 % of answers later than 5 ms: {"met" if ok1 else "NOT met"} '
            f'({100 * g["latency_gt_T_share"]:.3f} %); goal p99 latency < 3 ms: '
            f'{"met" if ok2 else "NOT met"} ({g["latency_ms"]["p99"]:.2f} ms)'
        )
    for kd, r in results.items():
        if 'log_missed_line' in r:
            L.append(f'{kd} log: {r["log_missed_line"]}')
        if r.get('stamp_gaps') or r.get('answers_off_grid'):
            L.append(
                f'{kd}: stamp gaps {r["stamp_gaps"]}, answers off the 5 ms grid '
                f'(controller watchdog) {r["answers_off_grid"]}'
            )
    return '\n'.join(L)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=600.0, help='graph measurement window, s')
    ap.add_argument('--baseline-seconds', type=float, default=60.0, help='each bare baseline, s')
    ap.add_argument(
        '--warmup', type=float, default=5.0, help='s after the first sample not counted'
    )
    ap.add_argument('--executor', choices=('single', 'events'), default='single')
    ap.add_argument(
        '--variants',
        default='bare-1hop,bare-1hop-half,bare-4hop,graph,bare-1hop:after,bare-4hop:after',
    )
    ap.add_argument('--out', default=str(HERE / 'out' / 'realtime.txt'))
    ap.add_argument('--json', default=None)
    ap.add_argument('--keep', default=None, help='keep the logs (and probe data) in this folder')
    ap.add_argument(
        '--chrt',
        type=int,
        default=0,
        metavar='PRIO',
        help='run every process of a phase (nodes, bare scripts, probe) SCHED_FIFO at '
        'PRIO (chrt -f; the kernel keeps 5 %% for the rest); 0 = normal',
    )
    ap.add_argument(
        '--profile',
        default=None,
        help='also py-spy every node for the first 30 s of '
        'each window into this folder (PY_SPY= its path; perturbs the figures)',
    )
    ap.add_argument('--probe', default=None, help=argparse.SUPPRESS)
    ap.add_argument('--probe-topics', default=None, help=argparse.SUPPRESS)
    ap.add_argument('--probe-seconds', type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.probe:
        sys.exit(probe_main(args.probe, json.loads(args.probe_topics), args.probe_seconds, 60.0))
    meta = {
        'date': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
        'uptime0': subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip(),
    }
    results = {}
    with tempfile.TemporaryDirectory(prefix='bench_realtime_') as d:
        tmp = Path(args.keep or d)
        tmp.mkdir(parents=True, exist_ok=True)
        for name in args.variants.split(','):
            kind = name.split(':')[0]  # 'bare-1hop:after' = a second run of bare-1hop
            secs = args.seconds if kind.startswith('graph') else args.baseline_seconds
            print(f'  {name}: {secs:g} s (+{args.warmup:g} s warm-up) ...', flush=True)
            results[name] = run_phase(
                kind,
                secs,
                args.warmup,
                args.executor,
                tmp,
                keep_data=bool(args.keep),
                profile=Path(args.profile) if args.profile else None,
                rt_prio=args.chrt,
            )
    meta['chrt'] = args.chrt
    meta['uptime1'] = subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()
    text = report(results, args.executor, meta)
    print(text, flush=True)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + '\n')
    if args.json:
        Path(args.json).write_text(
            json.dumps({'meta': meta, 'executor': args.executor, 'results': results}, indent=1)
        )


if __name__ == '__main__':
    main()
