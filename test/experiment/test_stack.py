"""heli_stack: the lockstep nodes in one process give the same run as one process per node.

* ``heli_experiment`` on the smoke scenario composed (default) and ``--isolated``: metrics.json
  identical bit for bit (but the bag path and the stamp-0 re-send counts) and every ground-truth,
  command and controller-state message identical byte for byte.
* ``heli_stack`` refuses bad arguments with exit 2 and one line.
* SIGINT to a running stack closes its bag (metadata.yaml written, messages readable).
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE = 'sensor_additive__super_twisting'


def _run(out: Path, *extra: str) -> Path:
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
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out / CASE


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
def test_composed_and_isolated_runs_are_identical(tmp_path):
    composed = _run(tmp_path / 'composed')
    isolated = _run(tmp_path / 'isolated', '--isolated')
    assert (composed / 'logs' / 'heli_stack.log').is_file()
    assert (isolated / 'logs' / 'heli_sim_node.log').is_file()
    assert not (isolated / 'logs' / 'heli_stack.log').exists()
    m1, m2 = (json.loads((d / 'metrics.json').read_text()) for d in (composed, isolated))
    for key in ('bag', 'topics'):
        m1.pop(key), m2.pop(key)
    assert m1 == m2
    for topic in (
        '/heli/ground_truth',
        '/heli/voltage_cmd',
        '/heli/motor_voltages',
        '/heli/controller_state',
        '/heli/measured_joint_states',
    ):
        a, b = _by_stamp(composed / 'bag', topic), _by_stamp(isolated / 'bag', topic)
        assert len(a) >= 0.95 * 4.0 / 0.005, topic
        # CDR padding bytes are not specified: compare what the messages say
        assert a.keys() == b.keys(), topic
        assert all(_payload(topic, a[k]) == _payload(topic, b[k]) for k in a), topic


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
    from heli_experiment.runner import node_params, write_params_file

    case = Case(name='c', law='super_twisting', fault='none', faults=[], duration=600.0)
    params = node_params(case)
    params['heli_sim_node']['paused'] = False
    params['heli_sim_node']['lockstep.min_subscribers'] = 1
    write_params_file(tmp_path / 'p.yaml', params)
    bag = tmp_path / 'bag'
    log = open(tmp_path / 'stack.log', 'wb')
    proc = subprocess.Popen(
        [
            'heli_stack',
            '--nodes',
            'record,sim,injector,controller',
            '--record-output',
            str(bag),
            '--ros-args',
            '--params-file',
            str(tmp_path / 'p.yaml'),
        ],
        env=ros_env,
        stdout=log,
        stderr=subprocess.STDOUT,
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
        log.close()
    text = (tmp_path / 'stack.log').read_text()
    assert rc == 0, text[-3000:]
    assert (bag / 'metadata.yaml').is_file(), text[-3000:]
    truth = _by_stamp(bag, '/heli/ground_truth')
    assert len(truth) > 50, text[-2000:]
    assert 'closed' in text and 'shutdown at t =' in text
