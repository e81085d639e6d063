"""heli_stack: the lockstep nodes in one process give the same run as one process per node.

* ``heli_experiment`` on the smoke scenario composed with intra-process delivery (default),
  composed through DDS only (``HELI_INTRA_PROCESS=off``) and ``--isolated``: metrics.json
  identical bit for bit (but the bag path and the stamp-0 re-send counts) and every loop
  message identical; the two composed bags identical entry by entry (bag stamp and bytes); the
  intra-process run wrote to DDS only what a reader outside the stack reads (the runner's
  progress probe on ground truth) and the latched fault state.
* A reader in another process gets every sample of every loop topic of a running lockstep
  stack, the same bytes in the same order as the stack's own recorder.
* Realtime with ``--intra-process on``: the loop closes (the sim's tick thread publishes, the
  answers come back through the executor) and the stack stops cleanly.
* ``heli_stack`` refuses bad arguments with exit 2 and one line.
* SIGINT to a running stack closes its bag (metadata.yaml written, messages readable).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE = 'sensor_additive__super_twisting'
#: the loop's topics, each written once per sample (SPEC 2)
LOOP_TOPICS = (
    '/clock',
    '/heli/joint_states',
    '/heli/measured_joint_states',
    '/heli/voltage_cmd',
    '/heli/motor_voltages',
    '/heli/controller_state',
    '/heli/ground_truth',
)


def _run(out: Path, *extra: str, intra: str | None = None) -> Path:
    env = dict(os.environ)
    if intra is not None:
        env['HELI_INTRA_PROCESS'] = intra
    res = subprocess.run(
        [
            'heli_experiment',
            str(ROOT / 'config/scenarios/smoke.yaml'),
            '--out',
            str(out),
            '--no-plots',
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out / CASE


def _entries(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    """topic -> [(bag stamp ns, CDR bytes)] in bag order."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, bytes(raw)))
    return out


def _dds_writes(log: str) -> dict[str, int]:
    """The intra-process summary line of a stack log: topic -> writes also sent to DDS."""
    found = re.findall(r'also written to DDS[^:]*: (.*)', log)
    assert found, log[-3000:]
    if found[-1].strip() == 'none':
        return {}
    return {t: int(n) for t, n in (item.rsplit(' ', 1) for item in found[-1].split(', '))}


def _by_stamp(bag: Path, topic: str) -> dict[int, bytes]:
    from rosbags.highlevel import AnyReader

    out = {}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            out[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = bytes(raw)
    return out


@pytest.mark.ros
def test_intra_process_dds_and_isolated_runs_are_identical(tmp_path):
    intra = _run(tmp_path / 'intra')
    dds = _run(tmp_path / 'dds', intra='off')
    isolated = _run(tmp_path / 'isolated', '--isolated')
    assert (intra / 'logs' / 'heli_stack.log').is_file()
    assert (isolated / 'logs' / 'heli_sim_node.log').is_file()
    assert not (isolated / 'logs' / 'heli_stack.log').exists()
    metrics = [json.loads((d / 'metrics.json').read_text()) for d in (intra, dds, isolated)]
    for m in metrics:
        m.pop('bag'), m.pop('topics')
    assert metrics[0] == metrics[1] == metrics[2]
    for topic in (
        '/heli/ground_truth',
        '/heli/voltage_cmd',
        '/heli/motor_voltages',
        '/heli/controller_state',
        '/heli/measured_joint_states',
    ):
        a, b, c = (_by_stamp(d / 'bag', topic) for d in (intra, dds, isolated))
        assert len(a) >= 0.95 * 4.0 / 0.005, topic
        # CDR padding bytes are not specified: compare what the messages say
        assert a.keys() == b.keys() == c.keys(), topic
        assert all(_payload(topic, a[k]) == _payload(topic, b[k]) for k in a), topic
        assert all(_payload(topic, a[k]) == _payload(topic, c[k]) for k in a), topic
    # in one process the recorder receives in the same order either way: the same bag stamps
    # (sim time at reception) and bytes, entry by entry, on every loop topic
    ea, eb = _entries(intra / 'bag'), _entries(dds / 'bag')
    for topic in LOOP_TOPICS:
        assert len(ea[topic]) >= 0.95 * 4.0 / 0.005, topic
        assert ea[topic] == eb[topic], topic
    # nothing but the latched fault state went to DDS: no reader outside the stack (the runner
    # follows the stack's plant-time lines, not a loop topic)
    log = (intra / 'logs' / 'heli_stack.log').read_text()
    assert set(_dds_writes(log)) == {'/heli/fault_state'}, log[-2000:]
    assert 'heli_stack: plant time' in log
    assert 'also written to DDS' not in (dds / 'logs' / 'heli_stack.log').read_text()


def _payload(topic: str, raw: bytes):
    from heli_common.contract.graph import CONTROLLER_STATE_PAIRS
    from heli_common.wire import cdr

    if topic in ('/heli/ground_truth', '/heli/measured_joint_states'):
        return cdr.decode_joint_state(raw)
    if topic == '/heli/controller_state':
        from rclpy.serialization import deserialize_message

        from heli_interfaces.msg import ControllerState

        m = deserialize_message(raw, ControllerState)
        return [list(getattr(m, f)) for f in CONTROLLER_STATE_PAIRS] + [m.law, m.saturated]
    return cdr.decode_motor_voltages(raw)


@pytest.mark.ros
@pytest.mark.parametrize(
    'args, says',
    [
        (['--nodes', 'sim,bogus'], 'unknown role'),
        (['--nodes', 'sim,sim'], 'named twice'),
        (['--nodes', 'sim,record'], 'needs --record-output'),
    ],
)
def test_bad_arguments(args, says, ros_env):
    res = subprocess.run(
        ['heli_stack', *args], capture_output=True, text=True, env=ros_env, timeout=60
    )
    assert res.returncode == 2 and says in res.stderr, res.stderr


@pytest.mark.ros
def test_bad_parameter_exits_2_with_the_reason(ros_env, tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('heli_smc_controller:\n  ros__parameters:\n    law: no_such_law\n')
    res = subprocess.run(
        ['heli_stack', '--nodes', 'controller', '--ros-args', '--params-file', str(params)],
        capture_output=True,
        text=True,
        env=ros_env,
        timeout=60,
    )
    assert res.returncode == 2 and 'no_such_law' in res.stderr, res.stderr[-2000:]


@pytest.mark.ros
def test_sigint_closes_the_bag(ros_env, tmp_path):
    from heli_campaign.scenario import Case
    from heli_experiment.runner import node_params

    case = Case(name='c', law='super_twisting', fault='none', faults=[], duration=600.0)
    params = node_params(case)
    params['heli_sim_node']['paused'] = False
    params['heli_sim_node']['lockstep.min_subscribers'] = 1
    bag = tmp_path / 'bag'
    proc = _stack(
        ros_env, tmp_path, params, 'record,sim,injector,controller', '--record-output', str(bag)
    )
    try:
        # recording for real: the recorder's periodic flush has put messages in the MCAP file
        def recorded() -> bool:
            return any(f.stat().st_size > 50_000 for f in bag.glob('*.mcap'))

        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not recorded():
            time.sleep(0.1)
        assert recorded(), (tmp_path / 'stack.log').read_text()[-2000:]
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = (tmp_path / 'stack.log').read_text()
    assert rc == 0, text[-3000:]
    assert (bag / 'metadata.yaml').is_file(), text[-3000:]
    truth = _by_stamp(bag, '/heli/ground_truth')
    assert len(truth) > 50, text[-2000:]
    assert 'closed' in text and 'shutdown at t =' in text


def _stack(ros_env, tmp_path, params: dict, nodes: str, *extra: str) -> subprocess.Popen:
    from heli_experiment.runner import write_params_file

    write_params_file(tmp_path / 'p.yaml', params)
    log = open(tmp_path / 'stack.log', 'wb')
    try:
        return subprocess.Popen(
            [
                'heli_stack',
                '--nodes',
                nodes,
                *extra,
                '--ros-args',
                '--params-file',
                str(tmp_path / 'p.yaml'),
            ],
            env=ros_env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    finally:
        log.close()


@pytest.mark.ros
def test_reader_outside_the_stack_gets_every_sample(ros_env, tmp_path, probe):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from heli_campaign.scenario import Case
    from heli_experiment.runner import node_params

    case = Case(name='c', law='super_twisting', fault='none', faults=[], duration=2.0)
    params = node_params(case)  # paused, as heli_experiment starts it
    # the first sample waits for two readers of ground truth: the recorder and this probe
    params['heli_sim_node']['lockstep.min_subscribers'] = 2
    bag = tmp_path / 'bag'
    proc = _stack(
        ros_env, tmp_path, params, 'record,sim,injector,controller', '--record-output', str(bag)
    )
    try:
        boxes, subs = {}, {}
        # ground truth last: once the sim's writer has matched it (min_subscribers), the stack
        # has processed the announcements of this probe's earlier readers as well
        for topic in LOOP_TOPICS:
            boxes[topic] = []
            cls = _msg_class(topic)
            subs[topic] = probe.node.create_subscription(
                cls, topic, boxes[topic].append, 5000, raw=True
            )
        unpause = probe.node.create_client(SetParameters, '/heli_sim_node/set_parameters')

        def recorder_on(topic: str) -> bool:
            infos = probe.node.get_subscriptions_info_by_topic(topic)
            return any(i.node_name == 'heli_record' for i in infos)

        assert probe.spin_until(
            lambda: (
                unpause.service_is_ready()
                and all(s.get_publisher_count() >= 1 for s in subs.values())
                and all(recorder_on(t) for t in LOOP_TOPICS)
            ),
            60.0,
        ), (tmp_path / 'stack.log').read_text()[-2000:]
        fut = unpause.call_async(
            SetParameters.Request(parameters=[Parameter('paused', value=False).to_parameter_msg()])
        )
        assert probe.spin_until(fut.done, 20.0)
        assert probe.spin_until(lambda: proc.poll() is not None, 120.0)
        probe.spin_for(0.5)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(30)
    log = (tmp_path / 'stack.log').read_text()
    assert proc.returncode == 0, log[-3000:]
    recorded = _entries(bag)
    writes = _dds_writes(log)
    for topic in LOOP_TOPICS:
        mine = boxes[topic]
        theirs = [data for _t, data in recorded[topic]]
        assert len(theirs) >= 2.0 / 0.005, (topic, len(theirs))
        assert mine == theirs, (topic, len(mine), len(theirs))
        assert writes[topic] == len(theirs), (topic, writes)


def _msg_class(topic: str):
    import importlib

    from heli_common.contract.graph import CLOCK_TOPIC, TOPICS

    msgtype = (TOPICS.get(topic) or CLOCK_TOPIC).msgtype
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


@pytest.mark.ros
def test_realtime_stack_with_intra_process_closes_the_loop(ros_env, tmp_path, probe):
    from heli_common.wire.cdr import decode_joint_state, decode_motor_voltages

    # default parameters: realtime, plant at the origin, reference [1, 2] rad
    proc = _stack(ros_env, tmp_path, {}, 'sim,injector,controller', '--intra-process', 'on')
    samples, answers = [], []
    try:
        js = probe.node.create_subscription(
            _msg_class('/heli/joint_states'),
            '/heli/joint_states',
            lambda d: samples.append(decode_joint_state(d).stamp_ns),
            5000,
            raw=True,
        )
        probe.node.create_subscription(
            _msg_class('/heli/motor_voltages'),
            '/heli/motor_voltages',
            lambda d: answers.append(decode_motor_voltages(d).stamp_ns),
            5000,
            raw=True,
        )
        assert probe.spin_until(lambda: len(answers) >= 600, 60.0), (
            len(samples),
            len(answers),
            (tmp_path / 'stack.log').read_text()[-3000:],
        )
        assert js.get_publisher_count() == 1
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    log = (tmp_path / 'stack.log').read_text()
    assert rc == 0, log[-3000:]
    assert 'Traceback' not in log, log[-3000:]
    # every answer answers a sample, and (on a machine busy with other work) most are answered
    answered = {a for a in answers if a >= samples[0]}  # the probe's readers match one by one
    assert answered <= set(samples)
    recent = samples[len(samples) // 2 :][:-5]
    assert sum(s in answered for s in recent) >= 0.8 * len(recent), log[-2000:]
    summary = re.findall(r'intra-process: (\d+) deliveries', log)
    assert summary and int(summary[-1]) > 3 * len(answers), log[-2000:]
