"""Run one case: start the node graph as processes, record, inject the faults, stop, score.

Each case runs on a ROS domain id of its own (leased, see :mod:`heli_common.system.rosenv`), so
``--jobs N`` cases run side by side without cross-talk. Nothing is slept on: the runner waits
for the graph to be connected (publishers and subscribers matched, services up, the recorder
subscribed to every topic) before it unpauses the sim.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from heli_campaign.scenario import Case
from heli_common.contract import graph
from heli_common.system.procs import NodeProcess
from heli_common.system.rosenv import lease_domain, ros_environment
from heli_experiment.stack import PROGRESS_RE

__all__ = [
    'CaseResult',
    'CaseFailed',
    'run_case',
    'node_params',
    'write_params_file',
    'RECORDED_TOPICS',
]

#: Topics the recorder must be subscribed to before the sim is unpaused.
RECORDED_TOPICS = tuple(
    t.name
    for t in (
        graph.JOINT_STATES,
        graph.GROUND_TRUTH,
        graph.MEASURED_JOINT_STATES,
        graph.VOLTAGE_CMD,
        graph.MOTOR_VOLTAGES_TOPIC,
        graph.CONTROLLER_STATE_TOPIC,
        graph.FAULT_STATE_TOPIC,
    )
)
#: (topic, node that must subscribe to it) for a closed loop.
LOOP = (
    (graph.JOINT_STATES.name, graph.INJECTOR_NODE),
    (graph.MEASURED_JOINT_STATES.name, graph.CONTROLLER_NODE),
    (graph.VOLTAGE_CMD.name, graph.INJECTOR_NODE),
    (graph.MOTOR_VOLTAGES_TOPIC.name, graph.SIM_NODE),
)


#: seconds of wall time between a composed stack's plant-time lines (heli_stack --progress)
PROGRESS_S = 1.0

#: extra (topic, subscriber) pairs when the controller runs the FDI (fdi.mode monitor | active)
FDI_LOOP = (
    (graph.IMU_RAW.name, graph.INJECTOR_NODE),
    (graph.IMU_TOPIC.name, graph.CONTROLLER_NODE),
)
#: extra (topic, subscriber) pairs when a standalone heli_fdi_node runs
FDI_NODE_LOOP = (
    (graph.IMU_TOPIC.name, graph.FDI_NODE),
    (graph.MEASURED_JOINT_STATES.name, graph.FDI_NODE),
)


def fdi_mode(case: Case) -> str:
    """The controller's ``fdi.mode`` of a case (``disabled`` unless the case sets it)."""
    v = case.params.get(graph.CONTROLLER_NODE, {}).get('fdi.mode', 'disabled')
    return 'disabled' if v is False else str(v)


class CaseFailed(RuntimeError):
    """A case could not be run; the message names the step and the process logs."""


@dataclass
class CaseResult:
    name: str
    status: str  # ok | failed | interrupted
    wall_time: float = 0.0
    message: str = ''
    metrics: dict | None = None
    paths: dict = field(default_factory=dict)
    #: lockstep: the steps the sim reported (:func:`lockstep_steps`); None in realtime
    steps: int | None = None


def lockstep_timeouts(sim_log: str) -> int:
    """Lockstep timeouts the sim reported in its shutdown line (``heli_sim_node.close``); 0 if
    the line is not there. A timeout steps the plant on a held command: the run then depends on
    the machine's timing and is no longer the deterministic lockstep run."""
    found = re.findall(r'lockstep timeouts: (\d+)', sim_log)
    return int(found[-1]) if found else 0


def lockstep_steps(sim_log: str) -> int | None:
    """Steps the sim reported in its shutdown line (``after N steps``); None if the line is not
    there. A lockstep run published samples 0..N, each once (sample 0 maybe again)."""
    found = re.findall(r'after (\d+) steps', sim_log)
    return int(found[-1]) if found else None


def node_params(case: Case, composed: bool = False) -> dict[str, dict]:
    """Parameters of every node of ``case``, by node name (what the runner passes); ``composed``:
    for one ``heli_stack`` process, where this runner reads no loop topic (see run_case)."""
    lockstep = case.mode == 'lockstep'
    needs_imu = fdi_mode(case) != 'disabled' or graph.FDI_NODE in case.params
    sim_time = {'use_sim_time': lockstep}
    out = {
        # the IMU costs two topics per sample: only where an FDI reads it
        graph.SIM_NODE: {
            'mode': case.mode,
            'stop_time': float(case.duration),
            'exit_at_stop': True,
            'paused': True,
            # sample 0 waits for the injector and the recorder (joint_states), the recorder and,
            # one process per node, this runner's progress probe (ground_truth)
            'lockstep.min_subscribers': 1 if composed else 2,
            # the runner fails a case whose node died, so the sim's safety net (step on the held
            # command when no answer came) is only for stalls here: 10 s of wall time absorbs a
            # loaded machine's, where 1 s made an --isolated case differ from run to run
            'lockstep.timeout': 10.0,
            'imu.enable': needs_imu,
            **case.params.get(graph.SIM_NODE, {}),
        },
        graph.INJECTOR_NODE: {**sim_time, **case.params.get(graph.INJECTOR_NODE, {})},
        graph.CONTROLLER_NODE: {
            **sim_time,
            'law': case.law,
            **case.params.get(graph.CONTROLLER_NODE, {}),
        },
        graph.RECORD_NODE: dict(sim_time),
    }
    if graph.FDI_NODE in case.params:
        out[graph.FDI_NODE] = {**sim_time, **case.params[graph.FDI_NODE]}
    return out


def write_params_file(path: Path, params: dict[str, dict]) -> None:
    """A ROS 2 params file with one section per node name."""
    import yaml

    doc = {node: {'ros__parameters': dict(values)} for node, values in params.items()}
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))


def _param_args(params: dict) -> list[str]:
    args = []
    for k, v in params.items():
        if isinstance(v, bool):
            text = 'true' if v else 'false'
        elif isinstance(v, (list, tuple)):
            text = '[' + ','.join(repr(x) if isinstance(x, str) else str(x) for x in v) + ']'
        else:
            text = str(v)
        args += ['-p', f'{k}:={text}']
    return args


class _Control:
    """The runner's own rclpy node on the case's domain: waits, injects, unpauses, watches.

    ``probe_truth``: follow the plant time on /heli/ground_truth. Not for a composed stack,
    which prints its plant time instead (``heli_stack --progress``): a reader outside its
    process would make it write every ground-truth sample to DDS as well (heli_experiment.intra),
    and have this process receive it, a third of the loop's CPU for a progress line.
    """

    def __init__(self, domain_id: int, probe_truth: bool = True) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from heli_common.runtime.node_main import init

        self.rclpy = rclpy
        self.context = rclpy.Context()
        init(context=self.context, domain_id=domain_id)
        # one name per domain: --jobs N runs several of these in one process (rosout would warn)
        self.node = rclpy.create_node(f'heli_experiment_control_{domain_id}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)  # not on the hot path
        self.executor.add_node(self.node)
        self.last_stamp = 0.0
        from sensor_msgs.msg import JointState

        from heli_common.runtime.qos import FRESHEST

        # progress only: keep-last 1, read a few times a second (see drain), never the bottleneck
        if probe_truth:
            self.node.create_subscription(
                JointState, graph.GROUND_TRUTH.name, self._on_truth, FRESHEST
            )

    def _on_truth(self, msg) -> None:
        self.last_stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    def spin_until(
        self, pred: Callable[[], bool], timeout: float, alive: Callable[[], None]
    ) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            alive()
            self.executor.spin_once(timeout_sec=0.02)
        return pred()

    def drain(self, limit: int = 20) -> None:
        """Handle what is queued now (at most ``limit`` callbacks), without waiting."""
        for _ in range(limit):
            self.executor.spin_once(timeout_sec=0.0)

    def subscribed(self, topic: str, node_prefix: str) -> bool:
        return any(
            i.node_name.startswith(node_prefix)
            for i in self.node.get_subscriptions_info_by_topic(topic)
        )

    def call(self, client, request, timeout: float, alive):
        fut = client.call_async(request)
        if not self.spin_until(fut.done, timeout, alive):
            raise CaseFailed(f'no answer from {client.srv_name} within {timeout} s')
        return fut.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def run_case(
    case: Case,
    out_dir: Path,
    progress: Callable[[str], None] | None = None,
    stop_event: threading.Event | None = None,
    storage: str = 'mcap',
    setup_timeout: float = 60.0,
    isolated: bool = False,
) -> CaseResult:
    """Run ``case`` and write ``out_dir/<case>/{bag/, logs/, case.yaml}``; scoring is separate.

    A lockstep case runs its nodes in one ``heli_stack`` process (``params.yaml`` beside the bag
    holds their parameters); ``isolated=True``, and every realtime case, runs one process per node.

    Raises:
        CaseFailed: a process died, the graph did not connect, or a fault was refused.
        KeyboardInterrupt: ``stop_event`` was set (Ctrl-C); every process is stopped first.
    """
    progress = progress or (lambda _msg: None)
    stop_event = stop_event or threading.Event()
    case_dir = out_dir / case.name
    case_dir.mkdir(parents=True, exist_ok=True)
    logs = case_dir / 'logs'
    logs.mkdir(exist_ok=True)
    bag = case_dir / 'bag'
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    t0 = time.monotonic()
    lease = lease_domain()
    env = ros_environment(lease.domain_id, logs / 'ros')
    lockstep = case.mode == 'lockstep'
    procs: dict[str, NodeProcess] = {}
    control = None

    def alive() -> None:
        if stop_event.is_set():
            raise KeyboardInterrupt
        for name, p in procs.items():
            if not p.alive() and not (
                name in ('heli_sim_node', 'heli_stack') and p.proc.returncode == 0
            ):
                raise CaseFailed(
                    f'{name} exited with {p.proc.returncode} during the case; '
                    f'see {p.log_path}:\n' + p.output()[-2000:]
                )

    def start(exe: str, args: list[str]) -> None:
        # no new process once a stop was asked for (or a process died): each would only be
        # stopped again in the middle of its start-up, its DDS discovery
        alive()
        procs[exe] = NodeProcess(exe, args, env=env, log_path=logs / f'{exe}.log')

    try:
        # paused until the graph is up; then sample 0 waits for its readers (node_params)
        loop, recorded = list(LOOP), list(RECORDED_TOPICS)
        fdi_node = graph.FDI_NODE in case.params  # the standalone FDI node (heli_fdi), on request
        if fdi_mode(case) != 'disabled':
            loop += FDI_LOOP
            recorded.append(graph.FDI_STATE_TOPIC.name)
        if fdi_node:
            loop += FDI_NODE_LOOP
        composed = lockstep and not isolated
        params = node_params(case, composed)
        if composed:
            # one process, one executor (heli_experiment.stack): same result, several times faster
            params_file = case_dir / 'params.yaml'
            write_params_file(params_file, params)
            roles = ['sim', 'injector', 'controller', 'record'] + (['fdi'] if fdi_node else [])
            start(
                'heli_stack',
                [
                    '--nodes',
                    ','.join(roles),
                    '--record-output',
                    str(bag),
                    '--storage',
                    storage,
                    '--progress',
                    str(PROGRESS_S),
                    '--ros-args',
                    '--params-file',
                    str(params_file),
                ],
            )
            sim_proc = rec_proc = 'heli_stack'
        else:
            for exe in ('heli_sim_node', 'heli_fault_injector', 'heli_smc_controller'):
                start(exe, ['--ros-args', *_param_args(params[exe])])
            start(
                'heli_record',
                [
                    '-o',
                    str(bag),
                    '--storage',
                    storage,
                    '--ros-args',
                    *_param_args(params['heli_record']),
                ],
            )
            if fdi_node:
                start('heli_fdi_node', ['--ros-args', *_param_args(params['heli_fdi_node'])])
            sim_proc, rec_proc = 'heli_sim_node', 'heli_record'

        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        from heli_interfaces.msg import FaultDescription
        from heli_interfaces.srv import InjectFault

        alive()
        control = _Control(lease.domain_id, probe_truth=not composed)
        inject = control.node.create_client(InjectFault, graph.INJECT_SERVICE)
        set_sim = control.node.create_client(SetParameters, f'/{graph.SIM_NODE}/set_parameters')
        progress('waiting for the node graph')
        ready = lambda: (
            inject.service_is_ready()
            and set_sim.service_is_ready()
            and all(control.subscribed(t, n) for t, n in loop)
            and all(control.subscribed(t, graph.RECORD_NODE) for t in recorded)
        )
        if not control.spin_until(ready, setup_timeout, alive):
            missing = [f'{n} on {t}' for t, n in loop if not control.subscribed(t, n)]
            missing += [
                f'{graph.RECORD_NODE} on {t}'
                for t in recorded
                if not control.subscribed(t, graph.RECORD_NODE)
            ]
            raise CaseFailed(
                f'graph not connected after {setup_timeout} s; missing: '
                + (', '.join(missing) or 'services')
            )
        for f in case.faults:
            desc = FaultDescription(
                target=f['target'],
                model=f['model'],
                magnitude=list(f['magnitude']),
                start=f['start'],
                duration=f['duration'],
                seed=f['seed'],
            )
            # a component fault is checked against the sim's nominal damping, which the injector
            # reads from the sim's parameter service shortly after start: until then it answers
            # 'not known yet' (seen on a loaded machine); that answer is retried for a while
            deadline = time.monotonic() + 20.0
            while True:
                resp = control.call(inject, InjectFault.Request(fault=desc), 20.0, alive)
                if resp.success:
                    break
                if 'not known yet' not in resp.message or time.monotonic() > deadline:
                    raise CaseFailed(f'fault {f} refused: {resp.message}')
                control.spin_until(lambda: False, 0.2, alive)
        req = SetParameters.Request(
            parameters=[Parameter('paused', value=False).to_parameter_msg()]
        )
        # the sim's parameter services start only once it is complete
        # (heli_common.runtime.node_main .HeliNode), so its answer is final
        res = control.call(set_sim, req, 20.0, alive)
        if not res.results[0].successful:
            raise CaseFailed(f'could not unpause the sim: {res.results[0].reason}')
        t_run = time.monotonic()
        last = -1.0
        # the sim exits by itself at stop_time (exit_at_stop). No wall-clock limit on the whole run
        # (a loaded machine is slow, not broken); a plant time that stops advancing is a failure.
        stalled_after = 60.0

        def plant_time() -> float:
            if not composed:
                return control.last_stamp
            found = PROGRESS_RE.findall(procs[sim_proc].output())
            return float(found[-1]) if found else 0.0

        progress_stamp, progress_wall = plant_time(), time.monotonic()
        sim = procs[sim_proc].proc
        while procs[sim_proc].alive():
            alive()
            # sleep in the kernel, not in a wait set: on 2 cores this runner competes with the
            # four-hop loop for CPU (benchmarks/results.md); a few wake-ups a second suffice
            try:
                sim.wait(timeout=0.25)
            except subprocess.TimeoutExpired:
                pass
            control.drain()
            now = time.monotonic()
            stamp = plant_time()
            if stamp != progress_stamp:
                progress_stamp, progress_wall = stamp, now
            elif now - progress_wall > stalled_after:
                raise CaseFailed(
                    f'plant time stuck at {progress_stamp:.3f} s for {stalled_after:.0f} s '
                    f'of wall time (stop_time {case.duration} s); see {logs}/'
                )
            if now - last >= 1.0:
                last = now
                rate = stamp / max(now - t_run, 1e-9)
                progress(f't = {stamp:5.1f}/{case.duration:.0f} s ({rate:4.1f}x real time)')
        if procs[sim_proc].proc.returncode != 0:
            raise CaseFailed(
                f'{sim_proc} exited with {procs[sim_proc].proc.returncode}; '
                f'see {logs}/{sim_proc}.log'
            )
        if not composed:  # the stack closed its bag itself before exiting
            # let the last answers reach the recorder, then stop it first so it closes the bag
            control.spin_until(lambda: False, 0.3, lambda: None)
            rc = procs.pop(rec_proc).stop(timeout=30.0)
            if rc != 0:
                raise CaseFailed(
                    f'heli_record exited with {rc} on SIGINT; see {logs}/heli_record.log'
                )
        note, steps = '', None
        if lockstep:
            sim_log = procs[sim_proc].output()
            steps = lockstep_steps(sim_log)
            n = lockstep_timeouts(sim_log)
            if n:
                note = (
                    f'{n} lockstep timeout(s): the sim stepped on a held command (a node answered '
                    f'later than lockstep.timeout); a repeat of this case may differ'
                )
        return CaseResult(
            case.name,
            'ok',
            time.monotonic() - t0,
            message=note,
            paths={'bag': str(bag)},
            steps=steps,
        )
    finally:
        for p in procs.values():
            p.stop(timeout=10.0, sig=signal.SIGINT)
        if control is not None:
            control.close()
        lease.release()
        (case_dir / 'case.json').write_text(
            json.dumps(
                {
                    'name': case.name,
                    'law': case.law,
                    'fault': case.fault,
                    'faults': case.faults,
                    'mode': case.mode,
                    'duration': case.duration,
                    'params': case.params,
                    'tags': case.tags,
                },
                indent=2,
            )
        )
