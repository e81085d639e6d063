"""Viewers that come and go beside the realtime graph (the harness: ``churn.py``).

The three nodes and heli_record in realtime with default parameters; then 20 viewer processes,
one after the other, each reading every loop topic for a second and leaving (every other one
killed with -9), a second heli_record killed with -9 once it has written, and 50
``heli_fault list`` calls meanwhile (two at a time); then a quiet phase again. The viewers take
two set-ups by turns, ten each (half of them killed with -9): the nodes' DDS set-up (``python
-m heli_common.system.ddsconfig``) and rmw's own localhost defaults (shared memory and UDP, as
``ros2 topic echo`` on a full ROS 2 install has them). One graph for both (it was one run per
set-up, two minutes each; ``benchmarks/bench_churn.py`` still measures them apart).

Behaviour, not timing (the figures against the issue's goals are ``benchmarks/bench_churn.py``'s):
the helicopter stays in the 2 % band in every phase, every viewer got samples, every
``heli_fault list`` answered, no node thread goes over its CPU budget in any phase, nothing is
left spinning once the viewers are gone (the nodes' CPU comes back to the quiet phase's), and
the loop keeps answering: under 5 % late answers while viewers churn (shared-memory writers to
dead readers gave 16 % before the transport was changed), every figure printed.

Late answers are judged only while the hypervisor runs this VM: with steal time (CPU the host
gave to other guests, /proc/stat) above ``StealWindow.MAX`` of a core in the churn phase, every
thread of the VM, the SCHED_FIFO ones too, stands still for whole host time slices and the
deadline misses measure the host, not the graph (a fresh-clone CI run saw 73 % steal in a quiet
phase and 39 % late answers there, with nothing else running in the VM). The band, the budgets
and the rest are asserted in every case.
"""

from __future__ import annotations

import pytest
from churn import ChurnRun
from graphwatch import StealWindow

pytestmark = pytest.mark.ros

BAND = (0.02, 0.04)  # rad: 2 % of [1, 2]


def test_viewers_joining_and_dying_leave_the_loop_alone(ros_env, tmp_path):
    run = ChurnRun(ros_env, tmp_path, viewers='mixed')
    try:
        assert run.wait_settled(), run.sim_log()[-3000:]
        failures: list[str] = []
        run.phase('quiet', 10.0)
        run.phase('churn', action=lambda: failures.extend(run.churn(20, 50)))
        run.phase('after', 10.0)
    finally:
        phases = run.finish()
    print()
    for ph in phases:
        print(ph.line())
    print('\n'.join(run.events))
    quiet, churn, after = phases
    assert not failures, failures
    assert run.codes == [0, 0, 0], (run.codes, run.sim_log()[-3000:])
    for ph in phases:
        # the sim stepped through the phase (by the stamps), and the probe took enough samples
        # to judge the band (a probe in a starved test process misses some: its loss)
        seconds = ph.t1 - ph.t0
        assert ph.steps > 0.9 * 200 * seconds, f'{ph.name}: only {ph.steps} steps: {ph.line()}'
        assert ph.seen > 0.2 * 200 * seconds, f'{ph.name}: the probe saw {ph.seen}: {ph.line()}'
        assert ph.worst[0] <= BAND[0] and ph.worst[1] <= BAND[1], f'{ph.name}: {ph.line()}'
        assert not ph.over_budget, f'{ph.name}: threads over their CPU budget: {ph.over_budget}'
    if churn.steal <= StealWindow.MAX:  # the harness measures steal per phase
        assert churn.late_share < 0.05, churn.line()
    else:
        print(f'late answers not judged: the hypervisor took {churn.steal:.0%} of a core')
    assert after.cpu < quiet.cpu + 0.25, f'left spinning? quiet {quiet.line()}; {after.line()}'
