"""heli_fault: a client of heli_fault_injector for machines without the ros2 CLI (SPEC section 8).

::

    heli_fault inject --target sensor --model additive --magnitude 0.2 0.2
                      [--start 25] [--duration 0] [--seed N]
    heli_fault clear [ID ...]          # no ids: clear every fault
    heli_fault list [--json]           # the latest /heli/fault_state
    heli_fault set-damping BP BY       # set heli_sim_node's damping.pitch / damping.yaw directly

Exit codes: 0 done, 1 refused by the injector (the reason is printed), 2 bad command line,
3 the injector (or the sim) is not reachable within ``--timeout`` seconds, 130 interrupted
(Ctrl-C or SIGTERM before the answer came).
Standard ``--ros-args`` (remaps, ``-p use_sim_time:=true``) may follow the command.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import Sequence

from heli_common.contract import graph
from heli_common.system.shutdown import requested

EXIT_OK, EXIT_REFUSED, EXIT_USAGE, EXIT_UNREACHABLE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

INJECT_SERVICE = graph.INJECT_SERVICE
CLEAR_SERVICE = graph.CLEAR_SERVICE
STATE_TOPIC = graph.FAULT_STATE_TOPIC.name

__all__ = [
    'main',
    'build_parser',
    'EXIT_OK',
    'EXIT_REFUSED',
    'EXIT_USAGE',
    'EXIT_UNREACHABLE',
    'EXIT_INTERRUPTED',
]


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    from heli_fault_injector.faults import MAGNITUDE_DOC, MODELS, TARGETS

    models = '\n'.join(
        f'  {t:9s} {m:15s} {MAGNITUDE_DOC[(t, m)]}' for t in TARGETS for m in MODELS[t]
    )
    parser = argparse.ArgumentParser(
        prog=prog,
        description='Inject, clear and list faults of heli_fault_injector '
        '(services /heli/fault_injector/inject and /clear, topic /heli/fault_state).',
        epilog=f'fault models (magnitude per axis [pitch, yaw]):\n{models}\n\n'
        'exit codes: 0 done, 1 refused (reason printed), 2 bad command line, 3 not reachable.\n'
        'ROS arguments may follow: ... --ros-args -r __ns:=/x',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        '--timeout', type=float, default=5.0, help='seconds to wait for the injector (default 5)'
    )
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    inj = sub.add_parser('inject', help='inject one fault', description='Inject one fault.')
    inj.add_argument('--target', required=True, help='sensor | actuator | component | imu')
    inj.add_argument(
        '--model',
        required=True,
        help='additive | multiplicative | drift | noise | frozen | dropout | stuck',
    )
    inj.add_argument(
        '--magnitude',
        required=True,
        nargs='+',
        type=_number,
        metavar='X',
        help='per axis: PITCH YAW (meaning per model: heli_fault --help)',
    )
    inj.add_argument(
        '--start',
        type=_number,
        default=0.0,
        help="s on the injector's clock (sim time in lockstep); past = now (default 0)",
    )
    inj.add_argument('--duration', type=_number, default=0.0, help='s; 0 = permanent (default 0)')
    inj.add_argument('--seed', type=int, default=0, help='seed of the noise and dropout models')
    clr = sub.add_parser(
        'clear',
        help='clear faults by id (none: all)',
        description='Clear faults by id; without ids, all of them.',
    )
    clr.add_argument('ids', nargs='*', type=int, metavar='ID')
    lst = sub.add_parser(
        'list',
        help='print the faults the injector holds',
        description='Print the latest /heli/fault_state.',
    )
    lst.add_argument('--json', action='store_true', help='print JSON instead of a table')
    dmp = sub.add_parser(
        'set-damping',
        help="set the sim's damping.pitch and damping.yaw",
        description="Set heli_sim_node's damping parameters directly "
        '(N*m*s/rad). An active component fault overrides them when it changes.',
    )
    dmp.add_argument('pitch', type=_number, help='B_p, N*m*s/rad')
    dmp.add_argument('yaw', type=_number, help='B_y, N*m*s/rad')
    dmp.add_argument('--sim-node', default='/heli_sim_node', help='default /heli_sim_node')
    return parser


def _number(text: str) -> float:
    """A float, accepting nan and inf so that the injector (not argparse) judges them
    (:func:`heli_fault_injector.request.parse_number`, the parser heli_dashboard uses too)."""
    from heli_fault_injector.request import parse_number

    try:
        return parse_number(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from err


def _say(text: str, err: bool = False) -> None:
    print(text, file=sys.stderr if err else sys.stdout, flush=True)


class _Client:
    """An rclpy node in a context of its own, spun until a future completes."""

    def __init__(self, argv: list[str]) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from heli_common.runtime.node_main import init

        self.rclpy = rclpy
        self.context = rclpy.Context()
        init(argv, context=self.context)
        self.node = rclpy.create_node(f'heli_fault_cli_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, done, timeout: float) -> bool:
        """Spin until ``done()`` or ``timeout`` s;
        KeyboardInterrupt on Ctrl-C/SIGTERM (exit 130)."""
        end = time.monotonic() + timeout
        while not done():
            if requested():
                raise KeyboardInterrupt
            if time.monotonic() >= end:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def wait_service(self, client, timeout: float) -> bool:
        return self.spin_until(client.service_is_ready, timeout)

    def call(self, client, request, timeout: float):
        fut = client.call_async(request)
        return fut.result() if self.spin_until(fut.done, timeout) else None

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def _unreachable(what: str, timeout: float) -> int:
    _say(
        f'heli_fault: {what} not available after {timeout:g} s: is heli_fault_injector running on '
        f'this ROS_DOMAIN_ID ({os.environ.get("ROS_DOMAIN_ID", "0")})?',
        err=True,
    )
    return EXIT_UNREACHABLE


def _inject(c: _Client, args) -> int:
    from heli_fault_injector.msgs import description_msg
    from heli_interfaces.srv import InjectFault

    cli = c.node.create_client(InjectFault, INJECT_SERVICE)
    if not c.wait_service(cli, args.timeout):
        return _unreachable(f'service {INJECT_SERVICE}', args.timeout)
    if not 0 <= args.seed < 2**32:
        _say(
            f'heli_fault: refused: seed must satisfy 0 <= seed < 2**32, got {args.seed}', err=True
        )
        return EXIT_REFUSED
    req = InjectFault.Request(fault=description_msg(args))
    res = c.call(cli, req, args.timeout)
    if res is None:
        return _unreachable(f'an answer from {INJECT_SERVICE}', args.timeout)
    if not res.success:
        _say(f'heli_fault: refused: {res.message}', err=True)
        return EXIT_REFUSED
    _say(f'injected {res.message}')
    return EXIT_OK


def _clear(c: _Client, args) -> int:
    from heli_interfaces.srv import ClearFaults

    cli = c.node.create_client(ClearFaults, CLEAR_SERVICE)
    if not c.wait_service(cli, args.timeout):
        return _unreachable(f'service {CLEAR_SERVICE}', args.timeout)
    res = c.call(cli, ClearFaults.Request(ids=list(args.ids)), args.timeout)
    if res is None:
        return _unreachable(f'an answer from {CLEAR_SERVICE}', args.timeout)
    if not res.success:
        _say(f'heli_fault: refused: {res.message}', err=True)
        return EXIT_REFUSED
    _say(res.message)
    return EXIT_OK


def _list(c: _Client, args) -> int:
    from heli_common.contract import graph
    from heli_common.runtime.qos import profile
    from heli_interfaces.msg import FaultState

    box: list = []
    c.node.create_subscription(
        FaultState, STATE_TOPIC, box.append, profile(graph.FAULT_STATE_TOPIC.qos)
    )
    if not c.spin_until(lambda: bool(box), args.timeout):
        return _unreachable(f'topic {STATE_TOPIC}', args.timeout)
    # the topic keeps its history for late joiners (heli_common.contract.graph.LOGGED), oldest
    # first: let the rest of it arrive, the newest state is the answer
    c.spin_until(lambda: False, 0.3)
    state = box[-1]
    rows = [
        {
            'id': f.id,
            'active': f.active,
            'target': f.description.target,
            'model': f.description.model,
            'magnitude': list(f.description.magnitude),
            'start': f.description.start,
            'duration': f.description.duration,
            'seed': f.description.seed,
        }
        for f in state.faults
    ]
    if args.json:
        _say(
            json.dumps(
                {
                    'stamp': state.header.stamp.sec + state.header.stamp.nanosec * 1e-9,
                    'faults': rows,
                }
            )
        )
        return EXIT_OK
    if not rows:
        _say('no faults')
        return EXIT_OK
    _say(
        f'{"id":>4}  {"state":8}  {"target":9}  {"model":14}  {"magnitude":>18}  '
        f'{"start":>10}  duration'
    )
    for r in rows:
        mag = '[' + ', '.join(f'{v:g}' for v in r['magnitude']) + ']'
        span = 'permanent' if r['duration'] == 0 else f'{r["duration"]:g} s'
        _say(
            f'{r["id"]:>4}  {"active" if r["active"] else "pending":8}  {r["target"]:9}  '
            f'{r["model"]:14}  {mag:>18}  {r["start"]:>8g} s  {span}'
        )
    return EXIT_OK


def _set_damping(c: _Client, args) -> int:
    from rcl_interfaces.srv import SetParameters

    from heli_fault_injector.msgs import set_request

    values = [args.pitch, args.yaw]
    if not all(math.isfinite(v) and v >= 0 for v in values):
        _say(f'heli_fault: refused: damping must be finite and >= 0, got {values}', err=True)
        return EXIT_REFUSED
    service = '/' + args.sim_node.strip('/') + '/set_parameters'
    cli = c.node.create_client(SetParameters, service)
    if not c.wait_service(cli, args.timeout):
        _say(
            f'heli_fault: service {service} not available after {args.timeout:g} s: is '
            'heli_sim_node running?',
            err=True,
        )
        return EXIT_UNREACHABLE
    req = set_request(('damping.pitch', 'damping.yaw'), values)
    res = c.call(cli, req, args.timeout)
    if res is None:
        return _unreachable(f'an answer from {service}', args.timeout)
    bad = [r.reason for r in res.results if not r.successful]
    if bad or len(res.results) != 2:
        _say(f'heli_fault: refused: {"; ".join(bad) or "no result"}', err=True)
        return EXIT_REFUSED
    _say(
        f'damping.pitch = {values[0]:g}, damping.yaw = {values[1]:g} N*m*s/rad on {args.sim_node}'
    )
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        user, ros = argv[1:i], argv[i:]
    else:
        user, ros = argv[1:], []
    parser = build_parser(os.path.basename(argv[0]) if argv else 'heli_fault')
    args = parser.parse_args(user)  # exits 2 on a bad command line, 0 on --help
    if not math.isfinite(args.timeout) or args.timeout <= 0:
        parser.error('--timeout must be a positive number of seconds')
    try:
        client = _Client([argv[0] if argv else 'heli_fault', *ros])
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    try:
        handler = {'inject': _inject, 'clear': _clear, 'list': _list, 'set-damping': _set_damping}[
            args.command
        ]
        return handler(client, args)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    finally:
        client.close()


if __name__ == '__main__':
    sys.exit(main())
