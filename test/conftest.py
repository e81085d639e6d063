"""Shared fixtures: a ROS domain per test, node processes, an rclpy probe node.

Every test that talks DDS gets a domain id of its own (leased with a file lock, so parallel
pytest sessions on one machine never meet), localhost-only discovery, Fast DDS on UDP over
loopback only (heli_common.system.ddsconfig: nothing is left in /dev/shm) and ROS logs in the
test's tmp dir.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import pytest

from heli_common.system import ddsconfig
from heli_common.system.procs import NodeProcess
from heli_common.system.rosenv import lease_domain, ros_environment

# Before any rclpy import: transport and discovery for in-process test nodes as well, set up
# as the executables set themselves up (heli_common.system.ddsconfig: UDP on loopback by default)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
ddsconfig.configure()
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='heli-test-roslog-'))

ROOT = Path(__file__).resolve().parent.parent

#: fixtures that start or reach a DDS graph: a test that takes one is marked ``ros``, so that
#: ``make test-fast`` (``-m "not ros"``) starts no process over DDS
DDS_FIXTURES = frozenset({'ros_env', 'graph', 'probe_factory', 'probe', 'dash_graph'})


def pytest_collection_modifyitems(config, items):
    """Refuse a test that takes a DDS fixture without the ``ros`` marker."""
    wrong = [
        f'{item.nodeid} takes {", ".join(sorted(DDS_FIXTURES & set(item.fixturenames)))}'
        for item in items
        if DDS_FIXTURES & set(getattr(item, 'fixturenames', ()))
        and not item.get_closest_marker('ros')
    ]
    if wrong:
        raise pytest.UsageError(
            'tests that start DDS processes must be marked @pytest.mark.ros '
            '(make test-fast leaves them out):\n  ' + '\n  '.join(wrong)
        )


@pytest.fixture
def ros_env(tmp_path):
    """Environment dict for node processes of one test, on a leased domain id."""
    lease = lease_domain()
    env = ros_environment(lease.domain_id, tmp_path / 'roslog')
    env['HELI_TEST_DOMAIN'] = str(lease.domain_id)
    yield env
    lease.release()


class Graph:
    """Node processes of one test; every process is stopped at teardown."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        self.env = env
        self.log_dir = log_dir
        self.procs: list[NodeProcess] = []

    @property
    def domain_id(self) -> int:
        return int(self.env['ROS_DOMAIN_ID'])

    def start(self, exe: str, *args: str, params: dict | None = None) -> NodeProcess:
        """Start console script ``exe``; ``params`` become ``--ros-args -p k:=v``."""
        argv = list(args)
        if params:
            if '--ros-args' not in argv:
                argv.append('--ros-args')
            for k, v in params.items():
                argv += ['-p', f'{k}:={_param_text(v)}']
        log = self.log_dir / f'{exe}-{len(self.procs)}.log'
        proc = NodeProcess(exe, argv, env=self.env, log_path=log)
        self.procs.append(proc)
        return proc

    def stop_all(self) -> dict[str, int]:
        return {p.name: p.stop() for p in self.procs}


def _param_text(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, (list, tuple)):
        return '[' + ','.join(_param_text(x) for x in v) + ']'
    return str(v)


@pytest.fixture
def graph(ros_env, tmp_path):
    g = Graph(ros_env, tmp_path)
    yield g
    g.stop_all()


class Probe:
    """An rclpy node in a context of its own on the test's domain, spun by the test."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('heli_test_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, predicate, timeout: float = 20.0) -> bool:
        """Spin until ``predicate()`` is true; False on timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def collect(self, msg_type, topic: str, qos=1000) -> list:
        """Subscribe and return the list the messages are appended to.

        The reader history is deep by default: a realtime sim catching up missed periods on a
        loaded machine sends bursts, and a keep-last 10 reader would drop some of them.
        """
        box: list = []
        self.node.create_subscription(msg_type, topic, box.append, qos)
        return box

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe_factory(ros_env):
    """Make fresh probes on the test's domain (a test that needs one per run); each is closed
    by whoever made it. Tests take this fixture rather than ``from conftest import Probe``:
    with one conftest per test folder, ``conftest`` names whichever was imported last."""
    domain = int(ros_env['ROS_DOMAIN_ID'])
    return lambda: Probe(domain)


@pytest.fixture
def probe(ros_env):
    p = Probe(int(ros_env['ROS_DOMAIN_ID']))
    yield p
    p.close()
