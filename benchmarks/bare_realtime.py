"""Bare rclpy realtime baselines for ``bench_realtime.py``: a 200 Hz steady timer and echoes.

No numpy, no model, no parameters: rclpy and Fast DDS only, std_msgs/Header stamped t_k = k T.

Roles (one process each, same ROS_DOMAIN_ID):

  timer  a steady-clock timer of period T (default 5 ms) publishing /bare/js; on each tick it
         publishes every sample the wall clock says is due (the catch-up of heli_sim_node, so a
         late tick shows as a burst); subscribes /bare/volt (no-op, as the sim takes commands)
  echo   /bare/js -> /bare/volt                       (one hop: the issue's "bare one-hop timer")
  relay  /bare/js -> /bare/meas and /bare/cmd -> /bare/volt   (the injector's place)
  ctrl   /bare/meas -> /bare/cmd                      (the controller's place)

``timer + echo`` is the one-hop baseline, ``timer + relay + ctrl`` the four-hop chain with the
heli graph's shape. ``bench_realtime.py`` starts them and measures from outside with its probe.

Usage:  python benchmarks/bare_realtime.py timer|echo|relay|ctrl [--executor single|events]
        [--period 0.005] [--depth 10] [--anchor first|half]
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

_MAX_CATCH_UP = 50  # as heli_sim_node


def _executor(kind: str):
    if kind == 'events':
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('role', choices=('timer', 'echo', 'relay', 'ctrl'))
    ap.add_argument('--executor', choices=('single', 'events'), default='single')
    ap.add_argument('--period', type=float, default=0.005)
    ap.add_argument('--depth', type=int, default=10)
    ap.add_argument(
        '--anchor',
        choices=('first', 'half'),
        default='first',
        help='timer: first = t0 from the first tick, as heli_sim_node (a tick a little '
        'later than the first counts two samples due, the next none); half = '
        'half a period of tolerance (the fix proposed in benchmarks/results.md)',
    )
    args = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node(f'bare_rt_{args.role}')
    qos = QoSProfile(depth=args.depth, reliability=ReliabilityPolicy.RELIABLE)
    executor = _executor(args.executor)
    missed = [0]

    if args.role == 'echo':
        p = node.create_publisher(Header, '/bare/volt', qos)
        node.create_subscription(Header, '/bare/js', p.publish, qos)
    elif args.role == 'relay':
        p_meas = node.create_publisher(Header, '/bare/meas', qos)
        p_volt = node.create_publisher(Header, '/bare/volt', qos)
        node.create_subscription(Header, '/bare/js', p_meas.publish, qos)
        node.create_subscription(Header, '/bare/cmd', p_volt.publish, qos)
    elif args.role == 'ctrl':
        p_cmd = node.create_publisher(Header, '/bare/cmd', qos)
        node.create_subscription(Header, '/bare/meas', p_cmd.publish, qos)
    else:
        period_ns = int(round(args.period * 1e9))
        p_js = node.create_publisher(Header, '/bare/js', qos)
        node.create_subscription(Header, '/bare/volt', lambda _m: None, qos)
        st = {'t0': None, 'k': 0}

        def tick() -> None:
            now = time.monotonic_ns()
            if st['t0'] is None:
                st['t0'] = now - period_ns - (period_ns // 2 if args.anchor == 'half' else 0)
            due = (now - st['t0']) // period_ns
            n = min(due - st['k'], _MAX_CATCH_UP)
            if n > 1:
                missed[0] += n - 1
            for _ in range(max(n, 0)):
                st['k'] += 1
                msg = Header()
                msg.stamp.sec, msg.stamp.nanosec = divmod(st['k'] * period_ns, 1_000_000_000)
                p_js.publish(msg)

        node.create_timer(args.period, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if args.role == 'timer':
            print(f'bare timer: missed periods: {missed[0]}', file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
