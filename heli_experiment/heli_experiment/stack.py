"""``heli_stack``: several heli-ftc nodes in one process and one executor (manual composition).

The nodes are the same classes their own executables run (``heli_sim_node``, ...), built with
the parameters of a params file whose sections are keyed by node name, as for ROS 2
composition. They share one context, hence one DDS participant: Fast DDS hands a message to a
reader of the same process without the loopback socket, and one thread runs the whole
lockstep loop, so no step waits for another process to be scheduled on a busy machine. With
rclpy's EventsExecutor this runs a lockstep case several times faster than one process per node
(``benchmarks/results.md``); the lockstep protocol makes the result the same either way
(``test/experiment/test_composed.py`` checks it bit for bit).

When the sim reaches ``stop_time`` with ``exit_at_stop``, the stack spins a little longer so the
last sample's answers reach the recorder, closes the bag and exits 0. Ctrl-C or SIGTERM close
the bag too.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Sequence

from heli_common.contract import graph

__all__ = ['ROLES', 'main']

#: role -> (module, class, node name) of each node a stack can host
ROLES = {
    'sim': ('heli_sim_node.sim_node', 'SimNode', graph.SIM_NODE),
    'injector': ('heli_fault_injector.injector_node', 'FaultInjectorNode', graph.INJECTOR_NODE),
    'controller': ('heli_smc_controller.controller_node', 'ControllerNode', graph.CONTROLLER_NODE),
    'fdi': ('heli_fdi.fdi_node', 'FdiNode', graph.FDI_NODE),
    'record': ('heli_record.recorder', 'Recorder', graph.RECORD_NODE),
}
#: seconds spun after the sim stopped, for the last answers to reach the recorder
DRAIN_S = 0.3


def _parser(prog: str | None) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Run several heli-ftc nodes in one process with one executor (what '
        'heli_experiment does for lockstep cases). Parameters come from '
        '--ros-args --params-file FILE with one section per node name.',
        epilog='roles: ' + ', '.join(f'{r} ({v[2]})' for r, v in ROLES.items()) + '\n'
        'example: heli_stack --nodes sim,injector,controller --ros-args --params-file p.yaml',
    )
    p.add_argument(
        '--nodes',
        default='sim,injector,controller',
        help='comma-separated roles to host (default: sim,injector,controller)',
    )
    p.add_argument(
        '--record-output',
        metavar='DIR',
        help='bag folder for the record role (must not exist); required with record',
    )
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    p.add_argument(
        '--executor',
        choices=('events', 'single'),
        default='events',
        help="rclpy executor (default: events, rclpy's EventsExecutor)",
    )
    return p


def _roles(text: str, parser: argparse.ArgumentParser) -> list[str]:
    roles = [r.strip() for r in text.split(',') if r.strip()]
    unknown = [r for r in roles if r not in ROLES]
    if unknown or not roles:
        parser.error(f'--nodes: unknown role(s) {unknown}; choose from {", ".join(ROLES)}')
    if len(set(roles)) != len(roles):
        parser.error('--nodes: a role is named twice')
    return roles


def _executor(kind: str):
    if kind == 'events':
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def share_time_source(nodes: list) -> int:
    """Let the sim-time nodes of this process follow /clock through one subscription.

    Each rclpy node subscribes to /clock for its own clock: in lockstep that is one event and one
    Python callback per node per step, for the same value. Here the first sim-time node's
    TimeSource also drives the other nodes' clocks, whose own /clock subscriptions are dropped.
    Uses rclpy's ``Node._time_source`` (rclpy 7, Jazzy); without it nothing changes. Returns how
    many subscriptions were dropped.
    """
    sim_time = [
        n
        for n in nodes
        if n.get_parameter('use_sim_time').value and getattr(n, '_time_source', None) is not None
    ]
    if len(sim_time) < 2:
        return 0
    shared = sim_time[0]._time_source
    for node in sim_time[1:]:
        node._time_source.detach_node()
        shared.attach_clock(node.get_clock())
    return len(sim_time) - 1


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``heli_stack``; returns the exit code (2: bad arguments or parameters)."""
    argv = list(sys.argv if argv is None else argv)
    import importlib

    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    from heli_common.runtime.node_main import init, spin, start_error, teardown

    parser = _parser(os.path.basename(argv[0]) if argv else None)
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    roles = _roles(args.nodes, parser)
    if 'record' in roles:
        if not args.record_output:
            parser.error('the record role needs --record-output DIR')
        if os.path.exists(args.record_output):
            parser.error(f'{args.record_output} exists already')
    init(argv)
    nodes: dict[str, object] = {}
    finished: list[float] = []
    code = 0
    executor = None
    try:
        executor = _executor(args.executor)
        # the recorder first: it is subscribed before the others publish anything
        for role in sorted(roles, key=lambda r: r != 'record'):
            module, cls_name, _ = ROLES[role]
            cls = getattr(importlib.import_module(module), cls_name)
            node = cls(args.record_output, args.storage) if role == 'record' else cls()
            nodes[role] = node
            executor.add_node(node)
        if 'sim' in nodes:
            nodes['sim'].on_exit = lambda: finished.append(time.monotonic())
        share_time_source(list(nodes.values()))
        spin(executor, until=lambda: bool(finished))
        if finished:
            spin(executor, 0.05, until=lambda: time.monotonic() - finished[0] >= DRAIN_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (KeyError, ValueError, ParameterException, OSError) as err:
        print(f'{parser.prog}: {start_error(err)}', file=sys.stderr)
        code = 2
    finally:
        # the recorder first, so the bag is closed whatever the others do at shutdown
        for role in sorted(nodes, key=lambda r: r != 'record'):
            node = nodes[role]
            stop = (
                getattr(node, 'stop', None) if role == 'record' else getattr(node, 'close', None)
            )
            if stop is not None:
                try:
                    stop()
                except Exception as err:  # noqa: BLE001 - keep closing the others
                    print(f'{parser.prog}: closing {role}: {err}', file=sys.stderr)
        teardown(executor, nodes.values())
    return code


if __name__ == '__main__':
    sys.exit(main())
