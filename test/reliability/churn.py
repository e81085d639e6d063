"""Viewers that come and go beside the realtime graph: the harness of ``test_viewer_churn.py``
and ``benchmarks/bench_churn.py``.

The three nodes and ``heli_record`` run in realtime with default parameters, as the README
starts them. Phases, one after the other:

* ``quiet``: nothing else;
* ``churn``: what users do beside a running graph: ``cycles`` viewer processes, one after the
  other, each joining with a reader on every loop topic (as ``ros2 topic echo`` of each would),
  reading 1 s after its first sample and leaving, every other one by ``kill -9``; then a second
  ``heli_record`` started and ``kill -9``\\ ed once it has written; meanwhile, in parallel,
  ``fault_lists`` calls of ``heli_fault list`` (two at a time);
* ``after``: nothing again (is anything left spinning?).

Per phase, from the sim's own counters (``/heli_sim_node/late_answers``, ``missed_periods``,
``tick_gap``: read by a probe in this process) and from the recorded ground truth: steps, late
answers, missed periods, the longest tick gap (the sim's, and the longest gap between ground-truth
samples in the bag's receive times), the worst true error against [1, 2] rad, and every node
thread's share of a core (reliability_util.ThreadCpuGuard).
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from graphwatch import GraphWatch, StealWindow

from heli_common.system import ddsconfig
from heli_common.system.procs import NodeProcess
from reliability_util import ThreadCpuGuard

SETPOINT = (1.0, 2.0)
PERIOD_NS = 5_000_000  # the sim's 200 Hz
VIEWER_JOIN_S = 20.0  # s a viewer may take to get its first sample
NODES = ('heli_sim_node', 'heli_fault_injector', 'heli_smc_controller')
LABELS = ('sim', 'injector', 'controller')
#: what a viewer reads: every topic of the loop (the IMU topics start the sim's IMU)
VIEWER_TOPICS = (
    ('/heli/joint_states', 'sensor_msgs.msg', 'JointState'),
    ('/heli/ground_truth', 'sensor_msgs.msg', 'JointState'),
    ('/heli/measured_joint_states', 'sensor_msgs.msg', 'JointState'),
    ('/heli/voltage_cmd', 'heli_interfaces.msg', 'MotorVoltages'),
    ('/heli/motor_voltages', 'heli_interfaces.msg', 'MotorVoltages'),
    ('/heli/controller_state', 'heli_interfaces.msg', 'ControllerState'),
    ('/heli/imu_raw', 'sensor_msgs.msg', 'Imu'),
    ('/heli/imu', 'sensor_msgs.msg', 'Imu'),
)

VIEWER = """
import importlib, sys, rclpy
rclpy.init()
node = rclpy.create_node('churn_viewer')
topics = %r
first = []
def seen(msg):
    if not first:
        first.append(1)
        print('first', flush=True)
for name, module, cls in topics:
    node.create_subscription(getattr(importlib.import_module(module), cls), name,
                             seen if name == '/heli/ground_truth' else (lambda m: None), 10)
try:
    rclpy.spin(node)
except BaseException:
    pass
""" % (VIEWER_TOPICS,)


@dataclass
class Phase:
    name: str
    t0: float  # monotonic s
    t1: float = 0.0
    wall0: int = 0  # time.time_ns() at t0, for the bag's receive times
    wall1: int = 0
    threads: list[tuple[float, str, str]] = field(default_factory=list)
    over_budget: list[str] = field(default_factory=list)
    cpu: float = 0.0  # the three nodes together, share of one core
    steal: float = 0.0  # CPU time the hypervisor gave to other guests, share of one core
    # filled by ChurnRun.results()
    steps: int = 0  # plant steps in the phase, from the stamps of the samples the probe took
    seen: int = 0  # samples the probe took (it may miss some when its process is starved)
    late: int = 0
    missed: int = 0
    sim_gap_ms: float = 0.0
    bag_gap_ms: float = 0.0
    worst: tuple[float, float] = (0.0, 0.0)
    floor_ms: float = 0.0  # latest wake-up of a bare SCHED_FIFO thread (wakefloor.py)

    @property
    def late_share(self) -> float:
        return self.late / max(self.steps, 1)

    def line(self) -> str:
        busy = ', '.join(f'{n} ({lb}) {s:.0%}' for s, lb, n in self.threads[:2])
        dds = next(((s, lb, n) for s, lb, n in self.threads if n.startswith('dds.')), None)
        return (
            f'{self.name:>6}: {self.t1 - self.t0:5.1f} s, {self.steps:5d} steps ({self.seen} '
            f'seen), late answers {self.late:4d} ({self.late_share:.2%}), missed periods '
            f'{self.missed:4d}, longest tick gap {self.sim_gap_ms:6.1f} ms (bag: '
            f'{self.bag_gap_ms:6.1f} ms; a bare FIFO thread woke up to {self.floor_ms:.1f} ms '
            f'late), worst |e| pitch {self.worst[0]:.4f} yaw {self.worst[1]:.4f} rad, nodes '
            f'{self.cpu:.0%} of a core, steal {self.steal:.0%}; busiest: {busy}; busiest DDS '
            f'thread: ' + (f'{dds[2]} ({dds[1]}) {dds[0]:.0%}' if dds else '-')
        )


class ChurnRun:
    """The graph, the recorder, the probe; :meth:`phase` runs one phase."""

    def __init__(
        self, env: dict[str, str], tmp: Path, transport: str = 'udp', viewers: str = 'same'
    ) -> None:
        """``viewers``: ``same``, the DDS set-up of the nodes (a shell that ran ``eval
        "$(python -m heli_common.system.ddsconfig)"``); ``rmw``, rmw's own localhost defaults
        (shared memory and UDP), as ``ros2 topic echo`` on a full ROS 2 install has them;
        ``mixed``, the two by turns (two viewers of one, two of the other; the recorder and the
        ``heli_fault`` calls with the nodes' set-up)."""
        if viewers not in ('same', 'rmw', 'mixed'):
            raise ValueError(f'viewers: same, rmw or mixed, not {viewers!r}')
        self.env = dict(env, HELI_DDS_TRANSPORT=transport)
        self.tmp = Path(tmp)
        self.transport = transport
        same = dict(self.env)
        ddsconfig.configure(same)
        rmw = dict(self.env)
        for var in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'HELI_DDS_TRANSPORT'):
            rmw.pop(var, None)
        rmw['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.viewer_env = rmw if viewers == 'rmw' else same
        #: (name, environment) of the viewers' set-ups; viewer i takes [(i // 2) % len]: each
        #: set-up joins as often killed with -9 as interrupted
        self.setups = {'same': [('same', same)], 'rmw': [('rmw', rmw)]}.get(
            viewers, [('same', same), ('rmw', rmw)]
        )
        self.domain_id = int(env['ROS_DOMAIN_ID'])
        self.nodes = [
            NodeProcess(exe, env=self.env, log_path=self.tmp / f'{exe}.log') for exe in NODES
        ]
        self.bag = self.tmp / 'bag'
        self.recorder = NodeProcess(
            'heli_record', ['-o', str(self.bag)], env=self.env, log_path=self.tmp / 'record.log'
        )
        saved = dict(os.environ)
        os.environ.update(self.viewer_env)  # the probe's participant: the same set-up
        try:
            self.probe = GraphWatch(self.domain_id, 'churn_probe')
        finally:
            os.environ.clear()
            os.environ.update(saved)
        self.phases: list[Phase] = []
        self.events: list[str] = []
        # the machine's own floor, measured in the same seconds (test/wakefloor.py)
        self.floor = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve().parent.parent / 'wakefloor.py')],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        self.floor_lines: list[tuple[float, float]] = []  # (monotonic s, latest wake-up ms)
        threading.Thread(target=self._read_floor, daemon=True).start()

    def _read_floor(self) -> None:
        for line in self.floor.stdout:
            parts = line.split()
            if len(parts) == 3:
                self.floor_lines.append((float(parts[0]), float(parts[1])))

    def wait_settled(self, timeout: float = 60.0, settle_s: float = 6.0) -> bool:
        """Until the plant time reaches ``settle_s`` (the loop closed and settled)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.probe.truth and self.probe.truth[-1][1] >= settle_s * 1e9:
                return True
            if not all(p.alive() for p in self.nodes):
                return False
            time.sleep(0.1)
        return False

    def phase(self, name: str, seconds: float = 0.0, action=None) -> Phase:
        """One phase: ``action()`` (its own duration) or ``seconds`` of nothing."""
        ph = Phase(name, time.monotonic(), wall0=time.time_ns())
        guard = ThreadCpuGuard(dict(zip(LABELS, (p.pid for p in self.nodes))))
        steal = StealWindow()
        if action is not None:
            action()
        left = ph.t0 + seconds - time.monotonic()
        if left > 0:
            time.sleep(left)
        ph.t1, ph.wall1 = time.monotonic(), time.time_ns()
        ph.threads = guard.shares()
        ph.over_budget = guard.check()
        ph.cpu = sum(s for s, _, _ in ph.threads)
        ph.steal = steal.share()
        self.phases.append(ph)
        return ph

    # -- what users do ---------------------------------------------------------------------
    def _viewer_cycle(self, i: int) -> None:
        kind, setup = self.setups[(i // 2) % len(self.setups)]
        proc = subprocess.Popen(
            [sys.executable, '-c', VIEWER],
            env=setup,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            text=True,
        )
        # 'first': it reads the loop's topics; a viewer that never gets a sample (shared memory
        # held by a dead reader's port) must not hold the harness: 20 s, then it counts as one
        ready, _, _ = select.select([proc.stdout], [], [], VIEWER_JOIN_S)
        joined = bool(ready and proc.stdout.readline().strip())
        time.sleep(1.0)
        sig = signal.SIGKILL if i % 2 else signal.SIGINT
        os.killpg(proc.pid, sig)
        try:
            proc.wait(15.0)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5.0)
        self.events.append(f'viewer {i} ({kind}): {"read" if joined else "NO SAMPLE"}, {sig.name}')

    def _second_recorder(self) -> None:
        out = self.tmp / 'second_bag'
        rec = NodeProcess(
            'heli_record', ['-o', str(out)], env=self.viewer_env, log_path=self.tmp / 'rec2.log'
        )
        end = time.monotonic() + 20.0
        # until it has written to its bag (its first flush comes about a second in)
        while time.monotonic() < end and rec.alive():
            files = list(out.glob('*.mcap')) if out.exists() else []
            if files and files[0].stat().st_size > 10_000:
                break
            time.sleep(0.1)
        rec.kill()
        self.events.append('second recorder: kill -9')

    def _fault_lists(self, n: int, failures: list) -> None:
        for i in range(n):
            done = subprocess.run(
                ['heli_fault', 'list'],
                env=self.viewer_env,
                capture_output=True,
                text=True,
                timeout=60,
            )
            if done.returncode != 0:
                failures.append(
                    f'heli_fault list {i}: exit {done.returncode}: {done.stderr[-300:]}'
                )

    def churn(self, cycles: int = 20, fault_lists: int = 50, listers: int = 2) -> list[str]:
        """The churn phase's action (``fault_lists`` calls by ``listers`` threads); returns what
        went wrong on the viewers' side."""
        failures: list[str] = []
        share = [fault_lists // listers + (i < fault_lists % listers) for i in range(listers)]
        threads = [threading.Thread(target=self._fault_lists, args=(n, failures)) for n in share]
        for t in threads:
            t.start()
        for i in range(cycles):
            self._viewer_cycle(i)
        self._second_recorder()
        for t in threads:
            t.join()
        failures += [e for e in self.events if 'NO SAMPLE' in e]
        return failures

    # -- figures ---------------------------------------------------------------------------
    def finish(self) -> list[Phase]:
        """Stop the recorder and the nodes, read the bag, fill in every phase's figures."""
        self.recorder.stop()
        time.sleep(1.5)  # the last counters and tick gaps of the last phase
        self.probe.close()
        self.codes = [p.stop() for p in reversed(self.nodes)][::-1]
        self.floor.kill()
        self.floor.wait()
        recv = _bag_receive_times(self.bag)
        for ph in self.phases:
            # counters are published once a second: the value a second into the next phase
            # holds this phase's last second
            a, b = ph.t0 + 1.0, ph.t1 + 1.0
            ph.late = int(self.probe.value_at('late', b) - self.probe.value_at('late', a))
            ph.missed = int(self.probe.value_at('missed', b) - self.probe.value_at('missed', a))
            gaps = [v for at, v in self.probe.series['gap'] if a <= at <= b]
            ph.sim_gap_ms = 1e3 * max(gaps, default=0.0)
            ph.floor_ms = max(
                (ms for at, ms in self.floor_lines if a - 1.0 <= at <= b), default=0.0
            )
            window = self.probe.window(ph.t0, ph.t1, wait=0.0)  # by stamp: the probe may lag
            ph.seen = len(window)
            ph.steps = (window[-1][1] - window[0][1]) // PERIOD_NS + 1 if window else 0
            if window:
                ph.worst = (
                    max(abs(x[2] - SETPOINT[0]) for x in window),
                    max(abs(x[3] - SETPOINT[1]) for x in window),
                )
            times = [t for t in recv if ph.wall0 <= t <= ph.wall1]
            if len(times) > 1:
                ph.bag_gap_ms = max(b - a for a, b in zip(times, times[1:])) * 1e-6
        return self.phases

    def sim_log(self) -> str:
        return self.nodes[0].output()


def _bag_receive_times(bag: Path) -> list[int]:
    """Receive times (ns, wall clock) of /heli/ground_truth in the recorder's bag."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == '/heli/ground_truth']
        return sorted(t for _, t, _ in reader.messages(connections=conns))
