"""heli_record: record every ``/heli/*`` topic and ``/clock`` into a rosbag2 folder (SPEC 8).

The node polls the ROS graph (``get_topic_names_and_types``) and subscribes to each wanted topic
as soon as it has a publisher, with ``raw=True``: the CDR bytes go to the bag unchanged. The bag
timestamp of a message is its receive time on the node's clock (sim time under
``use_sim_time:=true``, wall time otherwise). Types are written with their full definitions and
RIHS01 hashes (:mod:`heli_bag.typestore`), so the bag decodes without heli-ftc installed.

QoS: a topic all of whose publishers are transient-local (``/heli/fault_state``) is subscribed
transient-local, so a recorder started late still gets the latest fault state; a topic with a
best-effort publisher is subscribed best effort; every subscription is keep-last ``qos_depth``.
The publishers' profiles are stored as the connection's ``offered_qos_profiles``.

Crash safety: every ``flush_period`` seconds the bag is flushed
(:meth:`heli_bag.writer.BagWriter.flush`); after a ``kill -9``, ``heli_record --reindex DIR``
restores a readable bag with everything flushed (:func:`heli_bag.reindex.reindex`).
"""

from __future__ import annotations

import argparse
import functools
import importlib
import os
import sys
import time
from pathlib import Path
from typing import Sequence

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from heli_bag.errors import BagError, BagRepairError
from heli_bag.reindex import reindex
from heli_bag.typestore import heli_typestore
from heli_bag.writer import BagWriter
from heli_common.contract import graph
from heli_common.contract.params import ParamSpec, package_defaults
from heli_common.runtime.node_main import (
    HeliNode,
    declare_described,
    init,
    make_executor,
    spin,
    teardown,
)

__all__ = ['Recorder', 'SPECS', 'main', 'qos_to_rosbags']

SPECS = (
    ParamSpec('include_prefixes', 'record every topic whose name starts with one of these'),
    ParamSpec('include_topics', 'record these topics by exact name as well'),
    ParamSpec(
        'discovery_period',
        's between polls of the ROS graph for new topics',
        min=0.01,
        max=60.0,
        read_only=True,
    ),
    ParamSpec(
        'flush_period',
        's between bag flushes (what a kill -9 can lose)',
        min=0.05,
        max=3600.0,
        read_only=True,
    ),
    ParamSpec(
        'qos_depth', 'keep-last depth of every subscription', min=1, max=100000, read_only=True
    ),
)

_INFINITE = (2147483647, 4294967295)


def _qos_time(duration) -> object:
    ns = int(duration.nanoseconds)
    if ns >= 2**63 - 1 or ns < 0 or ns // 1_000_000_000 >= _INFINITE[0]:
        return QosTime(*_INFINITE)
    return QosTime(*divmod(ns, 1_000_000_000))


def qos_to_rosbags(profile) -> object:
    """An rclpy ``QoSProfile`` as a rosbags ``Qos`` (the enum values of both are rmw's)."""
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def _message_class(msgtype: str):
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class Recorder(HeliNode):
    """The recorder node: ``start()`` opens the bag and records, ``stop()`` closes it.

    Args:
        output: bag folder to create (must not exist).
        storage: ``'mcap'`` or ``'sqlite3'``.
        duration: stop by itself after this many seconds of steady (wall) time; None: never.
        autostart: call :meth:`start` at once.
        **kwargs: passed to ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(
        self,
        output: str | os.PathLike,
        storage: str = 'mcap',
        duration: float | None = None,
        autostart: bool = True,
        **kwargs,
    ) -> None:
        super().__init__(graph.RECORD_NODE, **kwargs)
        values = declare_described(
            self, SPECS, package_defaults('heli_record', 'recorder.yaml', graph.RECORD_NODE)
        )
        self.prefixes = tuple(values['include_prefixes'])
        self.exact = tuple(values['include_topics'])
        self.discovery_period = float(values['discovery_period'])
        self.flush_period = float(values['flush_period'])
        self.depth = int(values['qos_depth'])
        self.output = Path(output)
        self.storage = storage
        self.duration = duration
        self.typestore = heli_typestore()
        self.sink: BagWriter | None = None
        self.done = False
        self.counts: dict[str, int] = {}
        self._subs: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._timers: list = []
        self._t_start = 0.0
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._clock_handle = self.get_clock().handle  # ROS time: sim time with use_sim_time
        if autostart:
            self.start()
        self.ready()  # parameter services last: a node that answers is complete

    # ------------------------------------------------------------------ control
    def start(self) -> None:
        """Create the bag folder and start discovering and recording topics."""
        if self.sink is not None:
            return
        self.sink = BagWriter(self.output, self.storage, self.typestore)
        self._t_start = time.monotonic()
        self._timers = [
            self.create_timer(self.discovery_period, self.discover, clock=self._steady),
            self.create_timer(self.flush_period, self.flush, clock=self._steady),
        ]
        self.get_logger().info(f'recording to {self.output} ({self.storage})')
        self.discover()

    def stop(self) -> dict[str, int]:
        """Stop recording, close the bag (writes metadata.yaml); messages per topic."""
        sink, self.sink = self.sink, None
        if sink is None:
            return self.counts
        self.counts = sink.close()
        for item in [*self._subs.values(), *self._timers]:
            try:
                (self.destroy_subscription if item in self._subs.values() else self.destroy_timer)(
                    item
                )
            except Exception:  # noqa: BLE001 - the context may be shut down already
                pass
        self._subs.clear()
        self._timers = []
        total = sum(self.counts.values())
        per_topic = ', '.join(f'{t}: {n}' for t, n in sorted(self.counts.items()))
        line = f'closed {self.output}: {total} messages ({per_topic or "no topics"})'
        if self.context.ok():
            self.get_logger().info(line)
        else:  # after Ctrl-C/SIGTERM the context is gone: rosout would complain
            print(f'[INFO] [heli_record]: {line}', file=sys.stderr, flush=True)
        return self.counts

    def close(self) -> None:
        """``run_node``-style clean-up hook: same as :meth:`stop`."""
        self.stop()

    # ------------------------------------------------------------------ callbacks
    def wanted(self, topic: str) -> bool:
        return topic in self.exact or topic.startswith(self.prefixes)

    def discover(self) -> None:
        """Subscribe to every wanted topic that has appeared
        (and has a publisher) since last time."""
        if self.sink is None:
            return
        if self.duration is not None and time.monotonic() - self._t_start >= self.duration:
            self.done = True
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or not self.wanted(topic):
                continue
            if len(types) != 1:
                self._skip(topic, f'has {len(types)} types {types}; not recorded')
                continue
            msgtype = types[0]
            if msgtype not in self.typestore.fielddefs:
                self._skip(topic, f'type {msgtype} unknown to the typestore; not recorded')
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue  # wait for a publisher: its QoS decides ours
            try:
                cls = _message_class(msgtype)
            except (ImportError, AttributeError, ValueError) as err:
                self._skip(topic, f'cannot import {msgtype}: {err}; not recorded')
                continue
            profiles = [p.qos_profile for p in pubs]
            reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
            latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self.depth,
                reliability=(
                    ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
                ),
                durability=(
                    DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
                ),
            )
            self.sink.add_topic(topic, msgtype, [qos_to_rosbags(p) for p in profiles])
            # a partial, not a lambda: one Python frame less for each of ~7 messages a step
            self._subs[topic] = self.create_subscription(
                cls,
                topic,
                functools.partial(self._on_message, self.sink.topic_writer(topic)),
                qos,
                raw=True,
            )

    def _skip(self, topic: str, why: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f'{topic} {why}')

    def _on_message(self, write, data: bytes) -> None:
        """``write``: the topic's :meth:`BagWriter.topic_writer` of the bag being written."""
        if self.sink is not None:
            # the clock's handle, not Clock.now(): no Time object per message (7 per lockstep
            # step); and not under ``with``, whose destruction guard costs as much as the read:
            # the handle lives as long as the node, which outlives every callback of its executor
            write(self._clock_handle.get_now().nanoseconds, data)

    def flush(self) -> None:
        if self.sink is not None:
            self.sink.flush()


def _default_output() -> str:
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


def _parser(prog: str | None) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Record every /heli/* topic and /clock into a rosbag2 folder '
        '(MCAP by default). Ctrl-C or SIGTERM closes the bag cleanly.',
        epilog='parameters (--ros-args -p NAME:=VALUE, or --params-file FILE):\n'
        + '\n'.join(f'  {s.name}: {s.description}' for s in SPECS)
        + '\n  use_sim_time: stamp bag entries with /clock time (lockstep runs)\n\n'
        'after a kill -9: heli_record --reindex DIR repairs the bag '
        '(everything up to the last flush, about 1 s, is kept)',
    )
    p.add_argument(
        '-o',
        '--output',
        metavar='DIR',
        help='bag folder to create (must not exist); default rosbag2_YYYY_MM_DD-HH_MM_SS',
    )
    p.add_argument(
        '--storage',
        choices=('mcap', 'sqlite3'),
        default='mcap',
        help='storage plugin (default: mcap, as Jazzy)',
    )
    p.add_argument(
        '--duration',
        type=float,
        metavar='S',
        help='stop after S seconds of wall time (default: until Ctrl-C/SIGTERM)',
    )
    p.add_argument(
        '--reindex',
        metavar='DIR',
        help='repair the bag DIR whose recorder died (kill -9) and rewrite its '
        'metadata.yaml, then exit',
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException

    parser = _parser(os.path.basename(argv[0]) if argv else None)
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    if args.reindex:
        try:
            counts = reindex(args.reindex)
        except (BagRepairError, OSError) as err:
            print(f'{parser.prog}: {err}', file=sys.stderr)
            return 1
        print(
            f'{args.reindex}: {sum(counts.values())} messages recovered '
            f'({", ".join(f"{t}: {n}" for t, n in sorted(counts.items()))})'
        )
        return 0
    if args.duration is not None and not args.duration > 0:
        parser.error('--duration must be > 0')
    output = args.output or _default_output()
    if os.path.exists(output):
        print(
            f'{parser.prog}: {output} exists already; choose a new folder with -o', file=sys.stderr
        )
        return 2
    init(argv)
    node = None
    code = 0
    executor = make_executor()
    try:
        node = Recorder(output, args.storage, duration=args.duration)
        executor.add_node(node)
        spin(executor, until=lambda: node.done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (KeyError, ValueError, OSError, BagError) as err:
        print(f'{parser.prog}: {err}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.stop()
        teardown(executor, [node])
    return code


if __name__ == '__main__':
    sys.exit(main())
