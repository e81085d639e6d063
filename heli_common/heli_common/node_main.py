"""The rclpy side shared by every heli-ftc node: described parameters and a clean ``main()``.

``declare_described`` declares a node's parameters from its :class:`~heli_common.params.ParamSpec`
list with defaults from the package's params file, and installs one on-set callback that checks
ranges and choices of the node's own names (others are left alone, as rclpy asks).
``run_node`` is the ``main()`` of ros2/demos' talker: init, spin, clean shutdown on Ctrl-C and
SIGTERM (``ExternalShutdownException``), ``finally`` destroy and ``try_shutdown``; it defaults
``ROS_AUTOMATIC_DISCOVERY_RANGE`` to ``LOCALHOST`` when unset (:func:`default_discovery_range`).
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Callable, Iterable, Sequence

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from heli_common.params import ParamSpec, check_value, specs_by_name

__all__ = ['declare_described', 'run_node', 'make_executor', 'spin', 'default_discovery_range']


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


def declare_described(node: Node, specs: Iterable[ParamSpec], defaults: dict[str, Any],
                      extra_check: Callable[[dict[str, Any]], str | None] | None = None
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
        if isinstance(default, list) and default and all(isinstance(v, (int, float)) for v in default):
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


def make_executor(context=None):
    """The executor the nodes spin in: ``HELI_EXECUTOR=events`` picks rclpy's EventsExecutor.

    The EventsExecutor dispatches from rmw event callbacks instead of rebuilding a wait set for
    every callback: a bare four-hop rclpy chain runs about 1.6x faster with it and a lockstep
    case about 2x. It is not the default: the faster loop lets heli_record fall more than the
    publishers' keep-last 10 behind in bursts, and it then loses samples (benchmarks/results.md).
    Spin it with :func:`spin` (its ``spin()`` dispatches nothing in this rclpy 7.1.5).
    """
    if os.environ.get('HELI_EXECUTOR', 'single') == 'events':
        from rclpy.experimental.events_executor import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(executor, period: float = 0.5, until: Callable[[], bool] | None = None) -> None:
    """Spin ``executor`` until its context shuts down or ``until()`` is true (any executor).

    The EventsExecutor's ``spin_once`` handles one event: a lockstep step is about twenty of them,
    so its context is checked every 64 calls, not every call (``Context.ok`` takes a lock and
    cost ~9 % of a lockstep case when checked per call). rclpy's Python executors fail in
    ``spin_once`` after a shutdown, so theirs is checked before every call.

    Raises:
        ExternalShutdownException: as ``Executor.spin`` does on an external shutdown.
    """
    from rclpy.executors import Executor
    ok = executor.context.ok
    every = 1 if isinstance(executor, Executor) else 64
    n = 0
    while n % every or ok():
        executor.spin_once(timeout_sec=period)
        n += 1
        if until is not None and until():
            return


def default_discovery_range(environ=None) -> str:
    """Localhost-only DDS discovery unless the user chose otherwise; returns the range in force.

    ``source ./env.sh`` sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` already; this makes a node
    started from another shell (or by ``ros2 run``) just as private. Must run before ``rclpy.init``.
    """
    env = os.environ if environ is None else environ
    if not env.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env['ROS_AUTOMATIC_DISCOVERY_RANGE']


def run_node(factory: Callable[[], Node], argv: Sequence[str] | None, description: str,
             specs: Iterable[ParamSpec] = (), epilog: str = '') -> int:
    """``main()`` body of a node: ``--help``, init, spin, clean shutdown; returns the exit code."""
    argv = list(sys.argv if argv is None else argv)
    user_args = rclpy.utilities.remove_ros_args(argv)[1:]
    lines = [f'  {s.name}: {s.description}' for s in specs]
    parser = argparse.ArgumentParser(
        prog=os.path.basename(argv[0]) if argv else None, description=description,
        epilog=(('parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):\n'
                 + '\n'.join(lines) + '\n\n') if lines else '') + epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(user_args)
    default_discovery_range()
    rclpy.init(args=argv)
    node = None
    executor = make_executor()
    try:
        node = factory()
        executor.add_node(node)
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (KeyError, ValueError, ParameterException) as err:
        hint = ' (floats need a decimal point, e.g. 1.0)' if 'INTEGER' in str(err) else ''
        print(f'{parser.prog}: {err}{hint}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
