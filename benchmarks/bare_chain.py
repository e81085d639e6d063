"""A bare rclpy lockstep chain with the heli-ftc graph's hop count: the floor of what DDS costs.

Three processes, four hops per control step, std_msgs/Header messages stamped t_k:

    sim --/bare/js--> relay --/bare/meas--> ctrl --/bare/cmd--> relay --/bare/volt--> sim

The sim publishes sample k only once the answer stamped t_{k-1} arrived (like heli_sim_node in
lockstep). No numpy, no model, no parameters: only rclpy and DDS. The sim prints one JSON line
``{"steps": N, "seconds": S, "steps_per_s": R}`` (timed from the first answer to the last) and
exits; relay and ctrl run until killed.

Usage (one process per role, same ROS_DOMAIN_ID):
    python benchmarks/bare_chain.py sim --steps 3000 [--executor single|events] [--depth 10]
    python benchmarks/bare_chain.py relay
    python benchmarks/bare_chain.py ctrl
or all three nodes in one process and one executor (what heli_stack does):
    python benchmarks/bare_chain.py all --steps 3000 --executor events
``bench_lockstep.py`` starts all three on a leased domain.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from heli_common.runtime.node_main import spin


def _executor(kind: str):
    if kind == 'events':
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def _build(role: str, node, qos, state: dict, steps: int) -> None:
    """Publishers, subscriptions and timers of ``role`` on ``node``."""
    if role == 'relay':
        p_meas = node.create_publisher(Header, '/bare/meas', qos)
        p_volt = node.create_publisher(Header, '/bare/volt', qos)
        node.create_subscription(Header, '/bare/js', p_meas.publish, qos)
        node.create_subscription(Header, '/bare/cmd', p_volt.publish, qos)
    elif role == 'ctrl':
        p_cmd = node.create_publisher(Header, '/bare/cmd', qos)
        node.create_subscription(Header, '/bare/meas', p_cmd.publish, qos)
    else:
        p_js = node.create_publisher(Header, '/bare/js', qos)

        def publish(k: int) -> None:
            msg = Header()
            msg.stamp.sec, msg.stamp.nanosec = divmod(k * 5_000_000, 1_000_000_000)
            p_js.publish(msg)

        def on_volt(msg: Header) -> None:
            k = (msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec) // 5_000_000
            if k != state['k'] or state['done']:
                return
            if state['t0'] is None:
                state['t0'] = time.perf_counter()
            state['k'] = k + 1
            state['last'] = time.monotonic()
            if state['k'] > steps:
                dt = time.perf_counter() - state['t0']
                print(
                    json.dumps(
                        {
                            'steps': steps,
                            'seconds': dt,
                            'steps_per_s': steps / dt,
                            'resends': state['resends'],
                        }
                    ),
                    flush=True,
                )
                state['done'] = True
                rclpy.try_shutdown()
                return
            publish(state['k'])

        node.create_subscription(Header, '/bare/volt', on_volt, qos)

        def kick() -> None:  # sample 0 until the loop closes (discovery); a stalled sample again
            if state['t0'] is None:
                publish(0)
            elif not state['done'] and time.monotonic() - state['last'] > 0.5:
                state['resends'] += 1
                state['last'] = time.monotonic()
                publish(state['k'])

        node.create_timer(0.2, kick)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('role', choices=('sim', 'relay', 'ctrl', 'all'))
    ap.add_argument('--steps', type=int, default=3000)
    ap.add_argument('--executor', choices=('single', 'events'), default='single')
    ap.add_argument('--depth', type=int, default=10)
    args = ap.parse_args(argv)
    rclpy.init()
    qos = QoSProfile(depth=args.depth, reliability=ReliabilityPolicy.RELIABLE)
    executor = _executor(args.executor)
    state = {'k': 0, 't0': None, 'done': False, 'last': time.monotonic(), 'resends': 0}
    roles = ('relay', 'ctrl', 'sim') if args.role == 'all' else (args.role,)
    nodes = [rclpy.create_node(f'bare_{role}') for role in roles]
    for role, node in zip(roles, nodes):
        _build(role, node, qos, state, args.steps)
        executor.add_node(node)
    try:
        # EventsExecutor.spin() of this rclpy (7.1.5, experimental) dispatches nothing; the
        # spin_once loop the heli nodes use (context checked every 64 events with EventsExecutor)
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
