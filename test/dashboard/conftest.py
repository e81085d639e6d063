"""Fixtures of the dashboard tests: the realtime graph with heli_dashboard, a probe of the
graph in a thread, and Debian's Chromium driven by Playwright (never a browser download).

The graph is one per test module (starting it and settling takes ~10 s of a 2-core machine);
each browser test opens pages of its own in one Chromium.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import pytest
from dash_util import SETPOINT
from graphwatch import GraphWatch

from heli_common.system.procs import NodeProcess
from heli_common.system.rosenv import lease_domain, ros_environment

CHROMIUM = '/usr/bin/chromium'
#: how this machine runs Chromium headless (.library/env/machines/python.md)
CHROMIUM_ARGS = [
    '--no-sandbox',
    '--disable-gpu',
    '--disable-quic',
    '--no-first-run',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
]
NODES = ('heli_sim_node', 'heli_fault_injector', 'heli_smc_controller')


class GraphProbe(GraphWatch):
    """The graph seen from this process: ground truth, the sim's counters, the fault state."""

    def __init__(self, domain_id: int) -> None:
        self.fault_states: list = []
        super().__init__(domain_id, 'heli_dash_test_probe')

    def subscribe(self, node) -> None:
        from heli_common.contract import graph
        from heli_common.runtime.qos import profile
        from heli_interfaces.msg import FaultState

        node.create_subscription(
            FaultState,
            graph.FAULT_STATE_TOPIC.name,
            self.fault_states.append,
            profile(graph.FAULT_STATE_TOPIC.qos),
        )

    @property
    def late(self) -> list[tuple[float, int]]:
        """``(monotonic time, late answers so far)`` as the sim published them."""
        return self.series['late']

    def faults(self) -> list | None:
        """The injector's latest fault list (ids, targets, models), None before any state."""
        if not self.fault_states:
            return None
        return [
            (f.id, f.description.target, f.description.model, tuple(f.description.magnitude))
            for f in self.fault_states[-1].faults
        ]

    def worst(self, t0: float, t1: float) -> tuple[float, float, int, float]:
        """Worst |true error| of pitch and yaw over the samples the sim published between
        monotonic t0 and t1 (:meth:`GraphWatch.window`), their count and the plant time
        they span, s."""
        rows = self.window(t0, t1)
        if not rows:
            return (float('inf'), float('inf'), 0, 0.0)
        return (
            max(abs(r[2] - SETPOINT[0]) for r in rows),
            max(abs(r[3] - SETPOINT[1]) for r in rows),
            len(rows),
            (rows[-1][1] - rows[0][1]) * 1e-9,
        )

    def flowed(self, worst: tuple, seconds: float) -> bool:
        """The sim published through the window: its samples span it, and the probe took
        enough of them to judge the band (at least a fifth: a probe in a loaded test process
        can fall more than the writers' 1 s of history behind and miss some, which is the
        probe's loss, not the loop's)."""
        return worst[3] >= 0.9 * seconds and worst[2] >= 0.2 * 200 * seconds


class DashGraph:
    """The three nodes in realtime (as the README starts them) and heli_dashboard."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.lease = lease_domain()
        self.env = ros_environment(self.lease.domain_id, tmp / 'roslog')
        self.procs: dict[str, NodeProcess] = {}
        self.dash: NodeProcess | None = None
        self.url = ''
        for exe in NODES:
            self.procs[exe] = NodeProcess(exe, [], env=self.env, log_path=tmp / f'{exe}.log')
        self.probe = GraphProbe(self.lease.domain_id)

    def start_dashboard(self, *args: str) -> str:
        n = sum(1 for p in self.tmp.glob('heli_dashboard-*.log'))
        self.dash = NodeProcess(
            'heli_dashboard',
            ['--port', '0', *args],
            env=self.env,
            log_path=self.tmp / f'heli_dashboard-{n}.log',
        )
        assert self.dash.wait_for_output('open http', 30), self.dash.output()
        self.url = re.search(r'open (http://\S+)', self.dash.output()).group(1)
        return self.url

    def logs(self) -> str:
        out = []
        for p in [*self.procs.values(), self.dash]:
            if p is not None:
                out.append(f'--- {p.name}\n{p.output()[-1500:]}')
        return '\n'.join(out)

    def close(self) -> dict[str, int]:
        codes = {}
        if self.dash is not None:
            codes['heli_dashboard'] = self.dash.stop()
        for name, p in reversed(list(self.procs.items())):
            codes[name] = p.stop()
        self.probe.close()
        self.lease.release()
        return codes


@pytest.fixture(scope='module')
def dash_graph(tmp_path_factory):
    g = DashGraph(tmp_path_factory.mktemp('dash'))
    yield g
    g.close()


@pytest.fixture(scope='module')
def chromium():
    """Debian's Chromium under Playwright: a fresh profile, headless, this machine's flags."""
    if not os.access(CHROMIUM, os.X_OK):
        pytest.fail(f'{CHROMIUM} missing: make setup installs Debian chromium')
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            tempfile.mkdtemp(prefix='heli-chromium-'),
            executable_path=CHROMIUM,
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={'width': 1400, 'height': 960},
        )
        try:
            yield ctx
        finally:
            ctx.close()
