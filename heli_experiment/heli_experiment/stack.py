"""``heli_stack``: several heli-ftc nodes in one process and one executor (manual composition).

The nodes are the same classes their own executables run (``heli_sim_node``, ...), built with
the parameters of a params file whose sections are keyed by node name, as for ROS 2
composition. They share one context, hence one DDS participant, and one thread runs the whole
loop, so no step waits for another process to be scheduled on a busy machine. With rclpy's
EventsExecutor this runs a lockstep case several times faster than one process per node
(``benchmarks/results.md``); the lockstep protocol makes the result the same either way
(``test/experiment/test_stack.py`` checks it bit for bit).

Intra-process delivery (``--intra-process``, :mod:`heli_experiment.intra`): a message one
hosted node publishes for another is handed over directly (same bytes, same callbacks, in the
order DDS would deliver them, on the executor's thread), and written to DDS only while a reader
outside the process is matched. ``auto`` (the default; ``HELI_INTRA_PROCESS`` overrides it)
turns it on when the hosted sim runs lockstep, or with no sim when every hosted node runs on sim
time. Realtime stacks keep DDS: there, readers outside the process are the rule (heli_record,
the dashboard, a ``ros2 topic echo``), so each sample would still be written to DDS and each
reader of the process would also take and drop its echo, more work than DDS alone, for a loop
that has the CPU it needs at 200 Hz; ``on`` forces it (the realtime semantics hold: the sim's
tick thread publishes, each callback runs on the executor thread, keep-last inboxes keep the
newest sample).

When the sim reaches ``stop_time`` with ``exit_at_stop``, the stack spins a little longer so the
last sample's answers reach the recorder, closes the bag and exits 0. Ctrl-C or SIGTERM close
the bag too.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from typing import Callable, Sequence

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
INTRA_CHOICES = ('auto', 'on', 'off')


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
    p.add_argument(
        '--progress',
        type=float,
        default=0.0,
        metavar='S',
        help="print the sim's plant time every S seconds of wall time (heli_experiment reads "
        'it instead of subscribing to a loop topic, which would add a DDS write per sample); '
        'default 0: never',
    )
    p.add_argument(
        '--intra-process',
        choices=INTRA_CHOICES,
        default=os.environ.get('HELI_INTRA_PROCESS', 'auto'),
        help='deliver messages between the hosted nodes directly, and through DDS only to '
        'readers outside the process (auto: when the sim runs lockstep, or with no sim when '
        'every node runs on sim time; default: $HELI_INTRA_PROCESS or auto)',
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


#: the progress line, and how heli_experiment.runner finds the plant time in it
PROGRESS = 'heli_stack: plant time {:.3f} s'
PROGRESS_RE = re.compile(r'heli_stack: plant time (\d+\.\d+) s')


def _progress(every: float, sim, finished: list) -> Callable[[], bool]:
    """The spin loop's ``until``: True once the sim finished; on the way, every ``every`` s of
    wall time, prints the sim's plant time (:data:`PROGRESS`)."""
    if every <= 0 or sim is None:
        return lambda: bool(finished)
    due = [time.monotonic()]

    def until() -> bool:
        now = time.monotonic()
        if now >= due[0]:
            due[0] = now + every
            print(PROGRESS.format(sim.plant.time), file=sys.stderr, flush=True)
        return bool(finished)

    return until


def wants_intra_process(choice: str, nodes: dict[str, object]) -> bool:
    """Whether ``--intra-process choice`` turns direct delivery on for these built nodes.

    ``auto``: a lockstep graph, where the loop is one message in flight at a time and the
    readers are the stack's own (see the module docstring for why realtime keeps DDS).
    """
    if choice != 'auto':
        return choice == 'on'
    sim = nodes.get('sim')
    if sim is not None:
        return sim.get_parameter('mode').value == 'lockstep'
    return bool(nodes) and all(n.get_parameter('use_sim_time').value for n in nodes.values())


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``heli_stack``; returns the exit code (2: bad arguments or parameters)."""
    argv = list(sys.argv if argv is None else argv)
    import importlib

    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    from heli_common.runtime.node_main import init, spin, start_error, teardown
    from heli_experiment.intra import IntraProcess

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
    # the entities of every hosted node are registered from the start; delivery is direct only
    # once enabled (below), and a realtime "auto" gives them back to DDS alone
    intra = None if args.intra_process == 'off' else IntraProcess()
    try:
        executor = _executor(args.executor)
        # the recorder first: it is subscribed before the others publish anything
        for role in sorted(roles, key=lambda r: r != 'record'):
            module, cls_name, _ = ROLES[role]
            cls = getattr(importlib.import_module(module), cls_name)
            if intra is not None:
                cls = intra.compose(cls)
            node = cls(args.record_output, args.storage) if role == 'record' else cls()
            nodes[role] = node
            executor.add_node(node)
        if 'sim' in nodes:
            nodes['sim'].on_exit = lambda: finished.append(time.monotonic())
        share_time_source(list(nodes.values()))
        if intra is not None and wants_intra_process(args.intra_process, nodes):
            intra.attach(executor)
            intra.enable()
        elif intra is not None:
            intra.release()  # DDS alone, as with --intra-process off
        direct = intra is not None and intra.enabled
        spin(executor, until=_progress(args.progress, nodes.get('sim'), finished))
        if finished:
            # directly delivered answers are all in this process: done once none is waiting
            spin(
                executor,
                0.05,
                until=lambda: (
                    (direct and intra.idle()) or time.monotonic() - finished[0] >= DRAIN_S
                ),
            )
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
        if intra is not None and intra.enabled:
            print(f'{parser.prog}: {intra.summary()}', file=sys.stderr, flush=True)
    return code


if __name__ == '__main__':
    sys.exit(main())
