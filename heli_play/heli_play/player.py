"""``heli_play BAG``: publish a recorded bag's messages again, with their original relative timing.

Each topic of the bag (or of ``--topics``) gets a publisher of its recorded type, resolved to the
installed rosidl Python class (``pkg/msg/Name`` -> ``pkg.msg.Name``), with the QoS its recorded
publishers offered (reliable unless one was best effort, transient-local if all were; keep-last
depth at least 100 for volatile topics). The stored CDR bytes are published as they are
(``Publisher.publish(bytes)``): nothing is decoded, so what a subscriber gets is byte for byte
what was recorded. A message stamped ``t`` in the bag goes out ``(t − t_first) / rate`` seconds
after the pass started.

``--clock`` publishes ``rosgraph_msgs/Clock`` with the bag timestamp of each message before the
message itself (nodes with ``use_sim_time`` then follow the bag's time); the bag's own ``/clock``
is then not played. ``--loop`` starts over at the end (the time then jumps back).
``--wait-for-subscribers S`` holds the start until every played topic has a subscriber (at most
S seconds, then 0.5 s for the subscribers' side of the match), so that a recorder or a node
started at the same time misses nothing. At the end
the player waits (at most 5 s) until reliable subscribers acknowledged everything.

Exit codes: 0 at the end, and on Ctrl-C or SIGTERM; 1 for a bag that is missing, unreadable or
corrupt (a one-line message); 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
import time
from typing import Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from heli_bag.errors import BagContentError, BagError
from heli_bag.source import BagSource, Track, wall_offset
from heli_common.contract import graph
from heli_common.runtime.node_main import init, teardown
from heli_common.runtime.qos import EVENTS
from heli_common.system.shutdown import requested

__all__ = ['Player', 'main', 'message_class', 'playback_qos']

_MIN_DEPTH = 100  # keep-last depth of volatile publishers (bursts at --rate > 1)
_NAP = 0.05  # s, longest sleep between checks for Ctrl-C/SIGTERM
_SETTLE = 0.5  # s after the publishers matched before --wait-for-subscribers starts
_PROGRESS_PERIOD = 1.0  # s between progress lines
_HELD_S = 0.01  # s, a publish call longer than this was held inside DDS (counted in .held)


def message_class(msgtype: str):
    """The installed rosidl class of ``pkg/msg/Name``.

    Raises:
        ImportError: the package or the type is not installed.
    """
    pkg, kind, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except AttributeError as err:
        msg = f'{msgtype} is not installed'
        raise ImportError(msg) from err


def playback_qos(track: Track) -> QoSProfile:
    """The publisher QoS for a track, from the profiles its recorded publishers offered."""
    # rosbags' Qos enums carry rmw's values, as rclpy's policies do
    reliable = all(q.reliability.value == ReliabilityPolicy.RELIABLE.value for q in track.qos)
    latched = bool(track.qos) and all(
        q.durability.value == DurabilityPolicy.TRANSIENT_LOCAL.value for q in track.qos
    )
    depth = max((int(q.depth) for q in track.qos), default=0)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(1, depth) if latched else max(_MIN_DEPTH, depth),
        reliability=(ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE),
    )


class _Stopped(Exception):
    """A stop request (Ctrl-C, SIGTERM: :mod:`heli_common.system.shutdown`) or the context went
    down."""


class Player(Node):
    """Publishers for the tracks of a :class:`BagSource`, and the timed playback loop.

    Args:
        source: the open bag.
        rate: speed factor, > 0.
        clock: publish ``/clock`` from the bag timestamps.
        **kwargs: passed to ``rclpy.node.Node``.

    Raises:
        ImportError: a track's type is not installed (the message names it).
    """

    def __init__(
        self, source: BagSource, rate: float = 1.0, clock: bool = False, **kwargs
    ) -> None:
        super().__init__(graph.PLAY_NODE, **kwargs)
        self.source = source
        self.rate = float(rate)
        self.pubs = {
            t.topic: self.create_publisher(message_class(t.msgtype), t.topic, playback_qos(t))
            for t in source.tracks
        }
        self.clock_pub = None
        if clock:
            self._clock_msg = Clock()
            self.clock_pub = self.create_publisher(Clock, graph.CLOCK_TOPIC.name, EVENTS)
        self.played = 0
        self.passes = 0
        #: the latest a message went out after its due time, s, and the bag time it was due at
        self.lag = (0.0, 0)
        #: time spent in publish calls longer than _HELD_S, s: Fast DDS can hold a write for
        #: hundreds of ms while it matches a reader (rclpy holds the GIL meanwhile); lateness
        #: that no player loop can avoid, so it is told apart from the player's own
        self.held = 0.0

    def _nap(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            if requested() or not self.context.ok():
                raise _Stopped
            left = end - time.monotonic()
            if left <= 0:
                return
            time.sleep(min(left, _NAP))

    def wait_for_subscribers(self, timeout: float) -> bool:
        """Wait until every publisher has a matched subscription (at most ``timeout`` s), then
        :data:`_SETTLE` s more: the publisher sees the match before the subscriber has matched
        the publisher, and a volatile subscriber drops what arrives before that."""
        end = time.monotonic() + timeout
        pubs = [*self.pubs.values(), *([self.clock_pub] if self.clock_pub else [])]
        while not all(p.get_subscription_count() > 0 for p in pubs):
            if time.monotonic() >= end:
                return False
            self._nap(0.01)
        self._nap(_SETTLE)
        return True

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait until every reliable subscriber acknowledged what was published (at most
        ``timeout`` s in all), so that ending the process loses nothing in flight."""
        end = time.monotonic() + timeout
        pubs = [*self.pubs.values(), *([self.clock_pub] if self.clock_pub else [])]
        return all(
            p.wait_for_all_acked(Duration(nanoseconds=max(0, int((end - time.monotonic()) * 1e9))))
            for p in pubs
        )

    def play_once(self, progress) -> None:
        """One pass over the bag at the original relative timing (divided by the rate)."""
        origin = self.source.start_ns
        t0 = time.monotonic()
        last_clock = None
        for topic, stamp, raw in self.source.messages():
            due = t0 + wall_offset(stamp, origin, self.rate)
            self._nap(due - time.monotonic())
            start = time.monotonic()
            if self.clock_pub is not None and stamp != last_clock:
                self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(stamp, 10**9)
                self.clock_pub.publish(self._clock_msg)
                last_clock = stamp
            self.pubs[topic].publish(raw)
            now = time.monotonic()
            if now - start > _HELD_S:
                self.held += now - start
            late = now - due
            if late > self.lag[0]:
                self.lag = (late, stamp - origin)
            self.played += 1
            progress(stamp - origin)
        self.passes += 1


class _Progress:
    """A progress line on stderr (rewritten in place on a terminal), at most once a second."""

    def __init__(self, player: Player, prog: str) -> None:
        self.player, self.prog = player, prog
        self.tty = sys.stderr.isatty()
        self.next = 0.0
        self.total = player.source.duration_ns * 1e-9

    def __call__(self, elapsed_ns: int, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now < self.next:
            return
        self.next = now + _PROGRESS_PERIOD
        p = self.player
        line = (
            f'{self.prog}: {elapsed_ns * 1e-9:7.2f} / {self.total:.2f} s of bag time, '
            f'{p.played} messages, pass {p.passes + 1}'
        )
        print(
            ('\r' + line) if self.tty else line,
            end='' if self.tty else '\n',
            file=sys.stderr,
            flush=True,
        )

    def done(self) -> None:
        if self.tty:
            print(file=sys.stderr)


def _parser(prog: str | None) -> argparse.ArgumentParser:
    def positive(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float('nan')
        if not value > 0 or value == float('inf'):
            msg = f'must be a number > 0, got {text!r}'
            raise argparse.ArgumentTypeError(msg)
        return value

    p = argparse.ArgumentParser(
        prog=prog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Play a rosbag2 bag (MCAP or sqlite3) back onto its topics with its '
        'original relative timing; the recorded bytes are published as they are. '
        'Ctrl-C or SIGTERM stops.',
        epilog='exit codes: 0 done or stopped, 1 missing/unreadable/corrupt bag, 2 bad arguments',
    )
    p.add_argument('bag', metavar='BAG', help='bag folder (the one holding metadata.yaml)')
    p.add_argument(
        '--rate',
        type=positive,
        default=1.0,
        metavar='R',
        help='speed factor (2 = twice as fast; default 1)',
    )
    p.add_argument('--topics', nargs='+', metavar='T', help='play only these topics')
    p.add_argument(
        '--clock',
        action='store_true',
        help="publish /clock from the bag timestamps (the bag's own /clock is then not played)",
    )
    p.add_argument('--loop', action='store_true', help='start over at the end, until stopped')
    p.add_argument(
        '--wait-for-subscribers',
        type=positive,
        metavar='S',
        help='start only once every played topic has a subscriber (at most S s)',
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``heli_play``."""
    argv = list(sys.argv if argv is None else argv)
    parser = _parser(os.path.basename(argv[0]) if argv else None)
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    prog = parser.prog
    exclude = [graph.CLOCK_TOPIC.name] if args.clock else []
    try:
        source = BagSource(args.bag, args.topics, exclude=exclude)
    except BagContentError as err:  # a --topics entry not in the bag
        print(f'{prog}: {err}', file=sys.stderr)
        return 2
    except BagError as err:
        print(f'{prog}: {err}', file=sys.stderr)
        return 1
    if not source.tracks:
        print(f'{prog}: {args.bag}: nothing to play', file=sys.stderr)
        source.close()
        return 1
    init(
        argv
    )  # Ctrl-C/SIGTERM: a stop request the playback loop reads (heli_common.system.shutdown)
    node = None
    code = 0
    progress = None
    try:
        node = Player(source, args.rate, args.clock)
        progress = _Progress(node, prog)
        if args.wait_for_subscribers is not None:
            if not node.wait_for_subscribers(args.wait_for_subscribers):
                print(
                    f'{prog}: not every topic has a subscriber after '
                    f'{args.wait_for_subscribers:g} s; playing anyway',
                    file=sys.stderr,
                )
        # Everything allocated so far (rclpy, rosbags, the bag's index) is long-lived: out of
        # the collector's way, so that a full collection during playback does not stall it.
        gc.collect()
        gc.freeze()
        while True:
            node.play_once(progress)
            if not args.loop:
                break
        progress(source.duration_ns, force=True)
        node.flush()
    except (KeyboardInterrupt, _Stopped):  # KeyboardInterrupt: Ctrl-C twice
        pass
    except ImportError as err:
        print(f'{prog}: cannot publish: {err}', file=sys.stderr)
        code = 1
    except BagError as err:
        print(f'{prog}: {err}', file=sys.stderr)
        code = 1
    finally:
        if progress is not None:
            progress.done()
        if node is not None:
            print(
                f'{prog}: played {node.played} messages of {len(source.tracks)} topics'
                f'{f" in {node.passes} passes" if node.passes > 1 else ""}; at most '
                f"{node.lag[0] * 1e3:.1f} ms behind the bag's timing "
                f'(at {node.lag[1] * 1e-9:.2f} s of bag time); '
                f'held in publish calls {node.held * 1e3:.0f} ms',
                file=sys.stderr,
                flush=True,
            )
        source.close()
        teardown(None, [node])
    return code


if __name__ == '__main__':
    sys.exit(main())
