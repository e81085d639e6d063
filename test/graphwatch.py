"""What the realtime graph tests of every folder share: a probe that watches the running graph
from a thread of its own, the host's steal time, and a poll-until helper.

A module of its own under ``test/`` (which pytest puts on ``sys.path`` for the root conftest):
tests and harnesses import from here, never ``from conftest import`` (that names whichever
conftest was imported last). ``benchmarks/bench_churn.py`` puts ``test/`` on its path too.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

from heli_common.wire.cdr import decode_joint_state

__all__ = ['GraphWatch', 'StealWindow', 'steal_seconds', 'wait_until']


def wait_until(pred, timeout: float, step: float = 0.05) -> bool:
    """Poll ``pred`` until true or ``timeout`` s; its last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def steal_seconds() -> float:
    """Seconds of CPU the hypervisor has given to other guests since boot (all CPUs)."""
    fields = Path('/proc/stat').read_text().split('\n', 1)[0].split()
    return int(fields[8]) / os.sysconf('SC_CLK_TCK')


class StealWindow:
    """Steal time over a window: CPU the hypervisor gave to other guests, as a share of one
    core. While it is high every thread of this VM, SCHED_FIFO ones too, stands still for whole
    host time slices: the loop's deadline misses then measure the host, not the graph (20 % of a
    core of steal gave 3-6 % late answers on an idle VM here), so tests judge late answers only
    in a :meth:`calm` window. Band, CPU budgets and the rest are judged always.
    """

    #: steal (share of one core) up to which a window's deadline misses are the graph's
    MAX = 0.05

    def __init__(self) -> None:
        self.s0, self.t0 = steal_seconds(), time.monotonic()

    def share(self) -> float:
        return (steal_seconds() - self.s0) / max(time.monotonic() - self.t0, 1e-3)

    def calm(self) -> bool:
        """Steal up to :data:`MAX` since the window opened (prints why not, when not)."""
        share = self.share()
        if share > self.MAX:
            print(f'late answers not judged: the hypervisor took {share:.0%} of a core')
        return share <= self.MAX


class GraphWatch:
    """An rclpy node in a context of its own on ``domain_id``, spun by a thread of its own: the
    sim's health counters and the ground truth as they arrive.

    ``series[key]``: ``(monotonic time, value)`` of the sim's ``late_answers`` (``late``),
    ``missed_periods`` (``missed``) and ``tick_gap`` (``gap``, s); ``truth``: ``(monotonic
    time, stamp ns, θ, ψ)`` per ``/heli/ground_truth`` sample. Subclasses add subscriptions in
    :meth:`subscribe`, which runs before the thread starts spinning.
    """

    def __init__(self, domain_id: int, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, UInt64

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.lock = threading.Lock()
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.series: dict[str, list[tuple[float, float]]] = {'late': [], 'missed': [], 'gap': []}
        self.truth: list[tuple[float, int, float, float]] = []
        for key, topic, typ in (
            ('late', '/heli_sim_node/late_answers', UInt64),
            ('missed', '/heli_sim_node/missed_periods', UInt64),
            ('gap', '/heli_sim_node/tick_gap', Float64),
        ):
            self.node.create_subscription(
                typ,
                topic,
                lambda m, k=key: self.series[k].append((time.monotonic(), m.data)),
                latched,
            )
        # raw, decoded by heli_common.wire.cdr: a third of the cost of a rosidl message, so the
        # probe keeps up with 200 Hz on a loaded machine (the writer keeps 1 s for a lagging
        # reader)
        self.node.create_subscription(
            JointState, '/heli/ground_truth', self._on_truth, 1000, raw=True
        )
        self.subscribe(self.node)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def subscribe(self, node) -> None:
        """More subscriptions of a subclass (none here)."""

    def _on_truth(self, data: bytes) -> None:
        msg = decode_joint_state(data)
        with self.lock:
            self.truth.append((time.monotonic(), msg.stamp_ns, msg.position[0], msg.position[1]))

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def window(
        self, t0: float, t1: float, wait: float = 5.0
    ) -> list[tuple[float, int, float, float]]:
        """The ground-truth samples the sim published between monotonic ``t0`` and ``t1``.

        Chosen by their stamps, not by when this probe took them: on a loaded machine the
        probe (normal priority, Python deserialisation) falls behind the graph by seconds, and
        a window of receive times would then hold fewer samples than the sim published in it
        (a dashboard test saw 1015 of 2000 at load 7.6 while the band held). The stamps map to
        this clock by the least-delayed sample around the window (realtime plant time runs
        with the wall clock); the probe is given up to ``wait`` s to take the window's last
        sample.
        """
        with self.lock:
            near = [r for r in self.truth if t0 - 2.0 <= r[0] <= t1 + 2.0]
        if not near:
            return []
        offset = min(r[0] - r[1] * 1e-9 for r in near)
        s0, s1 = int((t0 - offset) * 1e9), int((t1 - offset) * 1e9)
        wait_until(lambda: self.truth and self.truth[-1][1] >= s1, wait)
        with self.lock:
            return [r for r in self.truth if s0 <= r[1] <= s1]

    def value_at(self, key: str, t: float) -> float:
        """The counter's value as known at monotonic time ``t`` (0 before any)."""
        known = [v for at, v in self.series[key] if at <= t]
        return known[-1] if known else 0

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
