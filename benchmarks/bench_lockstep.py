"""Lockstep throughput: the heli-ftc three-node graph beside a bare rclpy chain, same run.

Variants (each ``--repeats`` times, interleaved so load drifts hit all alike; median reported):

  bare-single  benchmarks/bare_chain.py, 3 processes, 4 hops/step, SingleThreadedExecutor
  bare-events  the same chain with rclpy's EventsExecutor
  graph        heli_sim_node (lockstep) + heli_fault_injector + heli_smc_controller
               (super_twisting, use_sim_time), one probe subscribed to /heli/ground_truth (as the
               heli_experiment runner is); HELI_EXECUTOR as in the environment (default of
               heli_common.runtime.node_main.make_executor)
  graph-rec    graph plus heli_record recording every topic (heli_experiment --isolated)
  bare-composed  the bare chain's three nodes in one process, EventsExecutor
  stack        sim + injector + controller in one heli_stack process (EventsExecutor), probe
  stack-rec    stack plus the recorder in the same process (what heli_experiment runs)

Steps/s are timed inside the graph: from the first to the last sample the probe receives
(``--steps`` samples of 5 ms), so process start-up and discovery are not counted.

Usage:  source ./env.sh && python benchmarks/bench_lockstep.py [--steps 2000] [--repeats 3]
        [--variants bare-single,bare-events,bare-composed,graph,graph-rec,stack,stack-rec]
        [--executor single|events]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from heli_common.system.procs import NodeProcess
from heli_common.system.rosenv import lease_domain, ros_environment

HERE = Path(__file__).resolve().parent


def _wait_line(proc: NodeProcess, timeout: float) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for line in proc.output().splitlines():
            if line.startswith('{"steps"'):
                return json.loads(line)
        if not proc.alive() and '{"steps"' not in proc.output():
            raise RuntimeError(f'{proc.name} exited: {proc.output()[-1500:]}')
        time.sleep(0.05)
    raise RuntimeError(f'no result within {timeout} s: {proc.output()[-1500:]}')


def run_bare(
    steps: int, executor: str, tmp: Path, depth: int = 10, composed: bool = False
) -> float:
    """Steps/s of the bare chain."""
    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp / 'ros')
        py = sys.executable
        script = str(HERE / 'bare_chain.py')
        common = ['--executor', executor, '--depth', str(depth)]
        tag = f'{executor}_{time.time_ns()}'  # logs are appended to: one file per run
        procs = (
            []
            if composed
            else [
                NodeProcess(
                    py, [script, role, *common], env=env, log_path=tmp / f'bare_{role}_{tag}.log'
                )
                for role in ('relay', 'ctrl')
            ]
        )
        sim = NodeProcess(
            py,
            [script, 'all' if composed else 'sim', '--steps', str(steps), *common],
            env=env,
            log_path=tmp / f'bare_sim_{tag}.log',
        )
        try:
            return _wait_line(sim, 60.0 + steps / 50.0)['steps_per_s']
        finally:
            for p in [sim, *procs]:
                p.stop(timeout=5.0)


def _start_graph(
    steps: int, tmp: Path, record: bool, env: dict, need: int, procs: list
) -> NodeProcess:
    """One process per node (heli_experiment --isolated); returns the sim."""
    st = ['-p', 'use_sim_time:=true']
    if record:
        procs.append(
            NodeProcess(
                'heli_record',
                ['-o', str(tmp / f'bag{time.time_ns()}'), '--ros-args', *st],
                env=env,
                log_path=tmp / 'rec.log',
            )
        )
    procs += [
        NodeProcess('heli_fault_injector', ['--ros-args', *st], env=env, log_path=tmp / 'inj.log'),
        NodeProcess(
            'heli_smc_controller',
            ['--ros-args', *st, '-p', 'law:=super_twisting'],
            env=env,
            log_path=tmp / 'ctrl.log',
        ),
    ]
    sim = NodeProcess(
        'heli_sim_node',
        [
            '--ros-args',
            '-p',
            'mode:=lockstep',
            '-p',
            f'stop_time:={steps * 0.005}',
            '-p',
            'exit_at_stop:=true',
            '-p',
            f'lockstep.min_subscribers:={need}',
            '-p',
            'imu.enable:=false',
        ],
        env=env,
        log_path=tmp / 'sim.log',
    )
    procs.append(sim)
    return sim


def run_graph(
    steps: int, tmp: Path, record: bool, executor: str | None, composed: bool = False
) -> float:
    """Steps/s of the heli-ftc graph, timed by a probe on /heli/ground_truth."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp / 'ros')
        if executor:
            env['HELI_EXECUTOR'] = executor
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=lease.domain_id)
        node = rclpy.create_node('bench_probe', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        times: list[float] = []
        node.create_subscription(
            JointState, '/heli/ground_truth', lambda _m: times.append(time.perf_counter()), 10
        )
        # joint_states: injector (+ recorder); ground_truth: this probe (+ recorder)
        need = 2 if record else 1
        procs = []
        try:
            if composed:
                from heli_experiment.runner import write_params_file

                pfile = tmp / f'stack{time.time_ns()}.yaml'
                write_params_file(
                    pfile,
                    {
                        'heli_sim_node': {
                            'mode': 'lockstep',
                            'stop_time': steps * 0.005,
                            'exit_at_stop': True,
                            'lockstep.min_subscribers': need,
                            'imu.enable': False,
                        },
                        'heli_fault_injector': {'use_sim_time': True},
                        'heli_smc_controller': {'use_sim_time': True, 'law': 'super_twisting'},
                        'heli_record': {'use_sim_time': True},
                    },
                )
                roles = 'record,sim,injector,controller' if record else 'sim,injector,controller'
                sim = NodeProcess(
                    'heli_stack',
                    [
                        '--nodes',
                        roles,
                        '--record-output',
                        str(tmp / f'bag{time.time_ns()}'),
                        '--ros-args',
                        '--params-file',
                        str(pfile),
                    ],
                    env=env,
                    log_path=tmp / 'stack.log',
                )
                procs.append(sim)
            else:
                sim = _start_graph(steps, tmp, record, env, need, procs)
            end = time.monotonic() + 60.0 + steps / 20.0
            while sim.alive() and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.05)
            ex.spin_once(timeout_sec=0.2)
            if len(times) < steps // 2:
                raise RuntimeError(f'only {len(times)} samples: {sim.output()[-1500:]}')
            # first samples may be re-sends of sample 0 while discovery completes: time from the
            # last 90 % of the run
            n = len(times)
            i0 = n // 10
            return (n - 1 - i0) / (times[-1] - times[i0])
        finally:
            for p in procs:
                p.stop(timeout=10.0)
            ex.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument(
        '--variants',
        default='bare-single,bare-events,bare-composed,graph,graph-rec,stack,stack-rec',
    )
    ap.add_argument('--executor', default=None, help='HELI_EXECUTOR for the graph variants')
    ap.add_argument('--json', default=None, help='write the results here')
    ap.add_argument('--keep', default=None, help='keep the logs in this folder')
    args = ap.parse_args()
    variants = args.variants.split(',')
    res: dict[str, list[float]] = {v: [] for v in variants}
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix='bench_lockstep_') as d:
        tmp = Path(args.keep or d)
        tmp.mkdir(parents=True, exist_ok=True)
        for r in range(args.repeats):
            for v in variants:
                if v == 'bare-composed':
                    rate = run_bare(args.steps, 'events', tmp, composed=True)
                elif v.startswith('bare-'):
                    rate = run_bare(args.steps, v.split('-', 1)[1], tmp)
                else:
                    rate = run_graph(
                        args.steps,
                        tmp,
                        record=v.endswith('-rec'),
                        executor=args.executor,
                        composed=v.startswith('stack'),
                    )
                res[v].append(rate)
                print(f'  repeat {r + 1} {v}: {rate:.0f} steps/s', flush=True)
    load1 = os.getloadavg()
    print(
        f'loadavg start {load0[0]:.2f}, end {load1[0]:.2f}; {args.steps} steps, '
        f'executor {args.executor or os.environ.get("HELI_EXECUTOR", "(default)")}'
    )
    print('| variant | median steps/s | min | max | x real time (200 Hz) |')
    print('|---|---:|---:|---:|---:|')
    out = {}
    for v, rates in res.items():
        med = statistics.median(rates)
        out[v] = {'median': med, 'all': rates}
        print(f'| {v} | {med:.0f} | {min(rates):.0f} | {max(rates):.0f} | {med / 200:.2f} |')
    if args.json:
        Path(args.json).write_text(
            json.dumps({'load': [load0, load1], 'steps': args.steps, 'results': out}, indent=1)
        )


if __name__ == '__main__':
    main()
