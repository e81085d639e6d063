"""The rclpy side shared by every heli-ftc node: described parameters and a clean ``main()``.

``declare_described`` declares a node's parameters from its
:class:`~heli_common.contract.params.ParamSpec` list with defaults from the package's params file,
and installs one on-set callback that checks ranges and choices of the node's own names (others are
left alone, as rclpy asks). ``run_node`` is the ``main()`` of ros2/demos' talker: init, spin,
``finally`` close, destroy and ``try_shutdown``; :func:`init` sets the process's DDS up first
(:mod:`heli_common.system.ddsconfig`: localhost-only UDP unless the user chose otherwise). Ctrl-C
and SIGTERM end the spin loop through
:mod:`heli_common.system.shutdown` (:func:`init` keeps rclpy's own handlers out), at any moment:
exit 0.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any, Callable, Iterable, Sequence

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.signals import SignalHandlerOptions

from heli_common.contract.params import ParamSpec, check_value, specs_by_name
from heli_common.system import ddsconfig, rtsched
from heli_common.system.shutdown import STOP
from heli_common.system.shutdown import install as install_stop_handlers

__all__ = [
    'HeliNode',
    'declare_described',
    'realtime_scheduling',
    'run_node',
    'make_executor',
    'init',
    'spin',
    'start_error',
]


def _descriptor(spec: ParamSpec, default: Any) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.choices:
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    if isinstance(default, bool):
        return desc
    if isinstance(default, float) and (spec.min is not None or spec.max is not None):
        lo = -sys.float_info.max if spec.min is None else float(spec.min)
        hi = sys.float_info.max if spec.max is None else float(spec.max)
        desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    elif isinstance(default, int) and (spec.min is not None or spec.max is not None):
        lo = -(2**63) if spec.min is None else int(spec.min)
        hi = 2**63 - 1 if spec.max is None else int(spec.max)
        desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    return desc


def declare_described(
    node: Node,
    specs: Iterable[ParamSpec],
    defaults: dict[str, Any],
    extra_check: Callable[[dict[str, Any]], str | None] | None = None,
) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` with values from ``defaults``; return the values in force.

    Args:
        node: the node.
        specs: what each parameter is.
        defaults: default values from the package's params file (dotted names).
        extra_check: called with the proposed ``{name: value}`` of this node's own parameters
            (only those being set); returns a reason to refuse, or None.

    Raises:
        KeyError: a spec has no default in the params file (the file is incomplete).
        ValueError: a value given at start-up is out of range.
    """
    by_name = specs_by_name(specs)
    missing = [name for name in by_name if name not in defaults]
    if missing:
        msg = f'params file has no default for: {", ".join(missing)}'
        raise KeyError(msg)
    for name, spec in by_name.items():
        default = defaults[name]
        if (
            isinstance(default, list)
            and default
            and all(isinstance(v, (int, float)) for v in default)
        ):
            default = [float(v) for v in default]
        node.declare_parameter(name, default, _descriptor(spec, default))
    values = {name: node.get_parameter(name).value for name in by_name}
    for name, value in values.items():
        reason = check_value(by_name[name], value)
        if reason:
            raise ValueError(reason)

    def on_set(params: list[Parameter]) -> SetParametersResult:
        own = {p.name: p.value for p in params if p.name in by_name}
        for name, value in own.items():
            reason = check_value(by_name[name], value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        if own and extra_check is not None:
            reason = extra_check(own)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


class HeliNode(Node):
    """A Node whose parameter services start only once the subclass says it is ready.

    rclpy creates ``~/get_parameters``, ``~/set_parameters``, ... in ``Node.__init__``, before a
    subclass has declared anything: a client that found the service (e.g. heli_experiment
    unpausing the sim) could be answered "undeclared parameter(s)" by a node half built. A
    subclass calls :meth:`ready` at the end of its ``__init__``; a node whose services answer
    has every parameter declared and every topic in place.
    """

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self._serve_parameters = kwargs.pop('start_parameter_services', True)
        super().__init__(node_name, start_parameter_services=False, **kwargs)

    def ready(self) -> None:
        if self._serve_parameters and getattr(self, '_parameter_service', None) is None:
            self._parameter_service = ParameterService(self)

    def log_at(self, level: str, text: str) -> None:
        """Log ``text`` at ``level`` ('debug', 'info', 'warning', 'error'), as a pure core's
        log action asks. One call site per level: rclpy keeps a logging context per call site
        and refuses a second level at the same one."""
        log = self.get_logger()
        if level == 'error':
            log.error(text)
        elif level == 'warning':
            log.warning(text)
        elif level == 'info':
            log.info(text)
        else:
            log.debug(text)


#: The ``realtime.priority`` parameter of the three nodes (read by :func:`realtime_scheduling`).
REALTIME_PRIORITY = ParamSpec(
    'realtime.priority',
    'realtime only (the sim in realtime mode, the others without use_sim_time): SCHED_FIFO '
    "priority of the loop's threads (the executor thread, the sim's tick, DDS user-data "
    'reception; never DDS housekeeping) (1-99; 0 = normal scheduling); refused privileges '
    'leave normal scheduling with a warning',
    min=0,
    max=99,
    read_only=True,
)

#: ``realtime.housekeeping_nice``: the nice value of the DDS housekeeping threads under a
#: realtime loop (:func:`heli_common.system.rtsched.promote_loop_threads`).
REALTIME_HOUSEKEEPING_NICE = ParamSpec(
    'realtime.housekeeping_nice',
    'with realtime.priority > 0: nice value (-20..0) of the DDS housekeeping and discovery '
    "threads, which stay at normal scheduling but hold locks the loop's threads wait for "
    '(0 = leave them as they are)',
    min=-20,
    max=0,
    read_only=True,
)


def realtime_scheduling(node: Node, priority: int, housekeeping_nice: int = 0) -> bool:
    """The loop's threads of this process under SCHED_FIFO ``priority`` (0: leave all as is).

    Call from the thread that spins the executor, once the node's entities exist: that thread
    and the participant's user-data reception threads are promoted
    (:func:`heli_common.system.rtsched.promote_loop_threads`); a loop thread of the node's own
    promotes itself (:class:`heli_common.system.periodic.PeriodicThread` ``priority``). DDS
    housekeeping, rmw's discovery listener and every other thread keep normal scheduling: a thread
    that may poll or spin must not run at realtime priority. As ros2_control's controller manager
    puts only its update loop under SCHED_FIFO: a 200 Hz loop of three processes on a machine busy
    with other work is otherwise scheduled late by several periods now and then
    (benchmarks/results.md section 2). Logs what it did and returns True under SCHED_FIFO;
    without the privilege (CAP_SYS_NICE or an ``rtprio`` limit) the process keeps normal
    scheduling and the warning says what that costs and how to grant it.
    """
    if priority <= 0:
        return False
    names, refused = rtsched.promote_loop_threads(
        priority, node.context.get_domain_id(), housekeeping_nice
    )
    if refused:
        node.get_logger().warning(
            f'normal scheduling: SCHED_FIFO {priority} refused ({refused}). The loop still '
            'runs, but a busy machine can delay it by several periods now and then (missed '
            'periods, late answers). Grant it with an rtprio limit in '
            '/etc/security/limits.conf or CAP_SYS_NICE, or set realtime.priority 0 to '
            'silence this'
        )
        return False
    node.get_logger().info(
        f"SCHED_FIFO priority {priority} on the loop's threads: {', '.join(names)}; "
        'the others (DDS housekeeping, discovery) at normal priority'
        + (f', nice {housekeeping_nice}' if housekeeping_nice else '')
    )
    return True


def start_error(err: Exception) -> str:
    """The one-line text of a node's refused start-up (a parameter of the wrong type or out
    of range, a params file without a default), with the usual cause of a type error."""
    hint = ' (floats need a decimal point, e.g. 1.0)' if 'INTEGER' in str(err) else ''
    return f'{err}{hint}'


def make_executor(context=None):
    """The executor the nodes spin in: rclpy's EventsExecutor; ``HELI_EXECUTOR=single`` picks
    the SingleThreadedExecutor.

    The EventsExecutor dispatches from rmw event callbacks instead of rebuilding a wait set for
    every callback: at 200 Hz the three nodes take less than half the CPU with it
    (benchmarks/results.md section 2). Spin it with :func:`spin` (its ``spin()`` dispatches
    nothing in this rclpy 7.1.5).
    """
    if os.environ.get('HELI_EXECUTOR', 'events') == 'single':
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental.events_executor import EventsExecutor

    return EventsExecutor(context=context)


#: Fast DDS 2.14 can deadlock destroying a participant while it handles the discovery of a
#: remote endpoint: ``set_listener(nullptr)`` in rmw's ``destroy_participant`` waits, with the
#: participant's mutex held, for a discovery callback that waits for that mutex (seen with gdb:
#: a node stopped in its first second hung for good, about 1 start-up in 100 beside a running
#: graph). Start-up is when a participant discovers the whole graph, so a participant is not
#: destroyed younger than this (s); a stop request meanwhile is still seen at once.
DISCOVERY_SETTLE_S = 2.0
_init_at: float | None = None


def settle_discovery() -> None:
    """Wait until the participant that :func:`init` created is :data:`DISCOVERY_SETTLE_S` old:
    call before destroying the last node (Ctrl-C twice still interrupts the wait)."""
    if _init_at is not None:
        left = _init_at + DISCOVERY_SETTLE_S - time.monotonic()
        if left > 0:
            time.sleep(left)


def teardown(executor, nodes: Iterable[Node | None]) -> None:
    """The end of an executable's rclpy life, in the order that does not hang: the executor
    first (a node destroyed while the executor still holds its entities can wait on a DDS
    listener that waits for the GIL: a hang at exit, seen once in 256 runs), then the nodes once
    the participant has settled (:func:`settle_discovery`), then the context."""
    if executor is not None:
        executor.shutdown()
    nodes = [n for n in nodes if n is not None]
    if nodes:
        settle_discovery()
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()


def init(args: Sequence[str] | None = None, context=None, domain_id: int | None = None) -> None:
    """``rclpy.init`` without rclpy's signal handlers: SIGINT/SIGTERM become a stop request
    (:mod:`heli_common.system.shutdown`) that :func:`spin` reads, so the context is shut down only
    by the executable itself, after its loop has left and its files are closed. The DDS
    environment (transport, thread settings, localhost discovery) is set first
    (:func:`heli_common.system.ddsconfig.configure`; a bad ``HELI_DDS_TRANSPORT`` ends the process
    with exit code 2 and a one-line message)."""
    global _init_at
    _init_at = time.monotonic()
    install_stop_handlers()
    try:
        ddsconfig.configure()
    except ValueError as err:
        print(f'{os.path.basename(sys.argv[0]) or "heli"}: {err}', file=sys.stderr)
        raise SystemExit(2) from None
    kwargs = {} if domain_id is None else {'domain_id': domain_id}
    rclpy.init(
        args=None if args is None else list(args),
        context=context,
        signal_handler_options=SignalHandlerOptions.NO,
        **kwargs,
    )


def spin(executor, period: float = 0.1, until: Callable[[], bool] | None = None) -> None:
    """Spin ``executor`` until a stop signal, its context's shutdown or ``until()`` (any executor).

    A stop request is seen within ``period`` s (the longest a ``spin_once`` waits for work).
    The EventsExecutor's ``spin_once`` handles one event: a lockstep step is about twenty of
    them, so its context is checked every 64 calls, not every call (``Context.ok`` takes a
    lock); a ``spin_once`` that fails because the executable's own code shut the context down
    in a callback (the sim at ``stop_time``) ends the loop like the check would.
    """
    from rclpy.executors import Executor

    ok = executor.context.ok
    every = 1 if isinstance(executor, Executor) else 64
    n = 0
    while not STOP and (n % every or ok()):
        try:
            executor.spin_once(timeout_sec=period)
        except (ExternalShutdownException, RCLError):
            if ok():
                raise
            return
        n += 1
        if until is not None and until():
            return


def run_node(
    factory: Callable[[], Node],
    argv: Sequence[str] | None,
    description: str,
    specs: Iterable[ParamSpec] = (),
    epilog: str = '',
) -> int:
    """``main()`` body of a node: ``--help``, init, spin, clean shutdown; returns the exit code."""
    argv = list(sys.argv if argv is None else argv)
    user_args = rclpy.utilities.remove_ros_args(argv)[1:]
    lines = [f'  {s.name}: {s.description}' for s in specs]
    parser = argparse.ArgumentParser(
        prog=os.path.basename(argv[0]) if argv else None,
        description=description,
        epilog=(
            (
                'parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):\n'
                + '\n'.join(lines)
                + '\n\n'
            )
            if lines
            else ''
        )
        + epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.parse_args(user_args)
    init(argv)
    node = None
    executor = make_executor()
    try:
        node = factory()
        executor.add_node(node)
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (KeyError, ValueError, ParameterException) as err:
        print(f'{parser.prog}: {start_error(err)}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
        teardown(executor, [node])
    return 0
