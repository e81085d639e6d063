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
  stack        sim + injector + controller in one heli_stack process (EventsExecutor,
               intra-process delivery: heli_experiment.intra), no reader outside it
  stack-rec    stack plus the recorder in the same process (what heli_experiment runs)
  stack-dds, stack-rec-dds  the same with ``--intra-process off``: every message through Fast
               DDS inside the process (the composed stack before intra-process delivery)
  stack-rec-reader  stack-rec plus the probe on /heli/ground_truth in this process: one
               reader outside the stack, so each ground-truth sample is written to DDS too
               and its echo taken and dropped by the recorder's reader

Steps/s are timed inside the graph, so process start-up and discovery are not counted: with
the probe (graph variants, stack-rec-reader), from the first to the last sample it receives
(``--steps`` samples of 5 ms), by the DDS source timestamps the sim's writer put on them; the
other stack variants, which heli_experiment runs with no reader outside the stack, by the plant
time the stack prints every 20 ms (``heli_stack --progress``) over the middle 80 % of the run.

Usage:  source ./env.sh && python benchmarks/bench_lockstep.py [--steps 2000] [--repeats 3]
        [--variants bare-single,bare-events,bare-composed,graph,graph-rec,stack,stack-rec,
                    stack-dds,stack-rec-dds,stack-rec-reader]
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


def _stack_params(path: Path, steps: int, need: int, **sim) -> None:
    """The params file of a lockstep stack of ``steps`` samples whose sample 0 waits for
    ``need`` readers of joint states and ground truth (more sim parameters in ``sim``)."""
    from heli_experiment.runner import write_params_file

    write_params_file(
        path,
        {
            'heli_sim_node': {
                'mode': 'lockstep',
                'stop_time': steps * 0.005,
                'exit_at_stop': True,
                'lockstep.min_subscribers': need,
                'imu.enable': False,
                **sim,
            },
            'heli_fault_injector': {'use_sim_time': True},
            'heli_smc_controller': {'use_sim_time': True, 'law': 'super_twisting'},
            'heli_record': {'use_sim_time': True},
        },
    )


def run_graph(
    steps: int, tmp: Path, record: bool, executor: str | None, composed: bool = False
) -> float:
    """Steps/s of the heli-ftc graph, timed by a probe on /heli/ground_truth."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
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
        # the writer's own stamp of each sample (DDS source timestamp), raw and deep: a stack
        # at 2000 steps/s outruns a Python reader, which would then time its own lag
        node.create_subscription(
            JointState,
            '/heli/ground_truth',
            lambda _m, info: times.append(info['source_timestamp'] * 1e-9),
            QoSProfile(depth=steps + 1000),
            raw=True,
        )
        # joint_states: injector (+ recorder); ground_truth: this probe (+ recorder)
        need = 2 if record else 1
        procs = []
        try:
            if composed:
                pfile = tmp / f'stack{time.time_ns()}.yaml'
                _stack_params(pfile, steps, need)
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
            while True:  # what the reader still holds
                n = len(times)
                ex.spin_once(timeout_sec=0.2)
                if len(times) == n:
                    break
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


def run_stack(steps: int, tmp: Path, record: bool, intra: str) -> float:
    """Steps/s of one heli_stack with no reader outside it (what heli_experiment runs), timed by
    the plant time it prints (``--progress``) against this process's clock, over the middle 80 %
    of the run."""
    import subprocess
    import threading

    from heli_experiment.stack import PROGRESS_RE

    with lease_domain() as lease:
        env = ros_environment(lease.domain_id, tmp / 'ros')
        pfile = tmp / f'stack{time.time_ns()}.yaml'
        # the recorder on both topics; with no recorder nobody reads ground truth: sample 0 may
        # then be lost to discovery and is sent again after the timeout
        _stack_params(pfile, steps, 1 if record else 0, **{'lockstep.timeout': 0.5})
        roles = 'record,sim,injector,controller' if record else 'sim,injector,controller'
        proc = subprocess.Popen(
            [
                'heli_stack',
                '--nodes',
                roles,
                '--record-output',
                str(tmp / f'bag{time.time_ns()}'),
                '--intra-process',
                intra,
                '--progress',
                '0.02',
                '--ros-args',
                '--params-file',
                str(pfile),
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        points: list[tuple[float, float]] = []
        tail: list[str] = []

        def read() -> None:
            for line in proc.stderr:
                m = PROGRESS_RE.search(line)
                if m:
                    points.append((time.perf_counter(), float(m.group(1))))
                else:
                    tail[:] = [*tail[-30:], line]

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        try:
            proc.wait(60.0 + steps / 20.0)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        reader.join(5.0)
        if proc.returncode != 0:
            raise RuntimeError(f'heli_stack exited with {proc.returncode}: ' + ''.join(tail))
        total = steps * 0.005
        mid = [(t, x) for t, x in points if 0.1 * total <= x <= 0.9 * total]
        if len(mid) < 5:
            raise RuntimeError(f'{len(mid)} progress lines in the middle of the run: {points}')
        (t0, x0), (t1, x1) = mid[0], mid[-1]
        return (x1 - x0) / 0.005 / (t1 - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument(
        '--variants',
        default='bare-single,bare-events,bare-composed,graph,graph-rec,stack,stack-rec,'
        'stack-dds,stack-rec-dds,stack-rec-reader',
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
                elif v.startswith('stack') and not v.endswith('-reader'):
                    rate = run_stack(
                        args.steps,
                        tmp,
                        record='-rec' in v,
                        intra='off' if v.endswith('-dds') else 'auto',
                    )
                else:
                    rate = run_graph(
                        args.steps,
                        tmp,
                        record='-rec' in v,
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
    # the figures the issues ask for, as ratios of medians of this one run
    for a, b in (
        ('stack-rec', 'bare-composed'),
        ('stack', 'bare-composed'),
        ('stack-rec', 'stack-rec-dds'),
        ('stack', 'stack-dds'),
        ('stack-rec-reader', 'stack-rec'),
        ('stack-rec', 'graph-rec'),
    ):
        if a in out and b in out:
            ratio = out[a]['median'] / out[b]['median']
            print(f'same-run ratio {a} / {b}: {ratio:.2f}')
    if args.json:
        Path(args.json).write_text(
            json.dumps({'load': [load0, load1], 'steps': args.steps, 'results': out}, indent=1)
        )


if __name__ == '__main__':
    main()
