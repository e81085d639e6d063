"""A node dies mid-run (kill -9): the others notice, apply their safe policy, and the loop closes
again when it comes back, without restarting anything else.

Safe policies under test (docs/reliability.md):
* controller dies -> sim: no motor voltages for ``command_timeout`` (0.5 s) -> safe voltages
  [0, 0] V, logged; injector: "no /heli/voltage_cmd" warning. A restarted controller takes the
  loop back (realtime: commands applied again; lockstep: the true angles return to the 2 % band
  of [1, 2] rad while the sim and the injector keep running).
* injector dies -> sim: safe voltages; controller: stale measurements -> motors off.
* sim dies -> injector: "no /heli/joint_states" warning. A restarted sim (its time starts at 0
  again) is controlled back to the setpoint by the same injector and controller.
* lockstep: the sim cannot wait for an answer forever; after ``lockstep.timeout`` it steps with
  the held command, then the safe voltages, at one step per timeout, and the loop closes as soon
  as a restarted controller answers.
"""

from __future__ import annotations

import math

import pytest

from reliability_util import in_band, wait_loop_closed

pytestmark = pytest.mark.ros


def _truth(probe):
    from sensor_msgs.msg import JointState

    return probe.collect(JointState, '/heli/ground_truth', 50)


def _driven(m) -> bool:
    return list(m.effort) != [0.0, 0.0]


def test_realtime_controller_killed_safe_voltages_then_restarted_takes_over(graph, probe):
    """Realtime: the sim's command_timeout policy. The setpoint recovery itself is asserted in
    lockstep below (a loaded 2-core machine makes a realtime loop miss periods in bursts); here it
    is measured and printed when it happens within 20 s."""
    sim = graph.start('heli_sim_node')
    inj = graph.start('heli_fault_injector')
    ctl = graph.start('heli_smc_controller')
    truth = _truth(probe)
    assert probe.spin_until(lambda: sum(map(_driven, truth[-200:])) >= 150, timeout=40), (
        ctl.output()[-2000:]
    )
    wait_loop_closed(probe, truth, timeout=10)

    ctl.kill()  # kill -9 mid-run
    n_kill = len(truth)
    assert sim.wait_for_output('applying safe voltages', 10), sim.output()[-2000:]
    assert inj.wait_for_output('no /heli/voltage_cmd', 10), inj.output()[-2000:]
    # the sim kept publishing, and applies the safe voltages [0, 0] V (effort = applied voltages)
    assert probe.spin_until(lambda: len(truth) - n_kill > 200, timeout=10)
    assert list(truth[-1].effort) == [0.0, 0.0]
    assert sim.alive() and inj.alive()
    fell = truth[-1].position[0]

    ctl2 = graph.start('heli_smc_controller')  # the others keep running
    n_restart = len(truth)
    assert sim.wait_for_output('commands are back', 20), sim.output()[-2000:]
    assert inj.wait_for_output('/heli/voltage_cmd is back', 5)
    assert probe.spin_until(lambda: sum(map(_driven, truth[-100:])) >= 80, timeout=20)
    back = wait_loop_closed(probe, truth, timeout=20, since=n_restart)
    t = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in (truth[n_restart], truth[-1])]
    print(
        f'\nrealtime controller kill -9: safe voltages applied, pitch at {fell:.3f} rad at the '
        f'restart; 2 % band '
        + (
            f'reached and held 0.5 s within {t[1] - t[0]:.1f} s of plant time'
            if back
            else 'not reached within 20 s (machine too loaded)'
        )
    )
    assert sim.alive() and inj.alive() and ctl2.alive()


def test_lockstep_injector_then_sim_killed_and_restarted(graph, probe):
    """Lockstep, so that the load of a shared machine cannot blur it (realtime: the controller
    test above). The sim steps on its timeout when nobody answers."""
    lock = {'mode': 'lockstep', 'lockstep.timeout': 0.1}
    sim = graph.start('heli_sim_node', params=lock)
    inj = graph.start('heli_fault_injector', params={'use_sim_time': True})
    ctl = graph.start('heli_smc_controller', params={'use_sim_time': True})
    truth = _truth(probe)
    assert wait_loop_closed(probe, truth, timeout=60), ctl.output()[-2000:]

    # the injector dies: the sim steps on its timeout with the safe voltages, so sim time moves
    # on and the controller goes stale (motors off)
    inj.kill()
    assert sim.wait_for_output('applying safe voltages', 10), sim.output()[-2000:]
    # The controller goes stale after 0.5 s of *sim* time without a measurement (stale.periods
    # x control.period); nobody answering, the sim steps once per lockstep.timeout, 5 ms of sim
    # time per 0.1 s of wall time: 100 steps, about 10 s of wall time, plus up to one watchdog
    # period (0.05 s of sim time, 1 s of wall). The sim's command timeout counts steady time, so
    # its message comes after 0.5 s of wall time: waiting 10 s from it raced those 11 s.
    assert ctl.wait_for_output('motors off', 30), ctl.output()[-2000:]
    inj2 = graph.start('heli_fault_injector', params={'use_sim_time': True})
    n = len(truth)
    assert wait_loop_closed(probe, truth, timeout=60, since=n), (
        list(truth[-1].position),
        len(truth) - n,
        *(p.output()[-1500:] for p in (sim, inj2, ctl)),
    )  # a failure once: the loop did not close again; these logs say where it stopped
    assert ctl.wait_for_output('measurements resumed', 5)
    assert sim.wait_for_output('commands are back', 5)

    # the sim dies: the injector warns that joint_states went silent; the others keep running
    sim.kill()
    assert inj2.wait_for_output('no /heli/joint_states', 10), inj2.output()[-2000:]
    assert inj2.alive() and ctl.alive()
    sim2 = graph.start('heli_sim_node', params=lock)  # plant time restarts at 0
    n = len(truth)
    assert wait_loop_closed(probe, truth, timeout=60, since=n), truth[-1].position
    assert inj2.wait_for_output('/heli/joint_states is back', 5)
    assert all(math.isfinite(v) for v in truth[-1].position)
    assert sim2.alive() and inj2.alive() and ctl.alive()


def test_lockstep_controller_killed_sim_steps_safely_then_loop_closes(graph, probe):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt64

    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    sim = graph.start('heli_sim_node', params={'mode': 'lockstep', 'lockstep.timeout': 0.2})
    inj = graph.start('heli_fault_injector', params={'use_sim_time': True})
    ctl = graph.start('heli_smc_controller', params={'use_sim_time': True})
    truth = _truth(probe)
    timeouts = probe.collect(UInt64, '/heli_sim_node/lockstep_timeouts', latched)
    assert probe.spin_until(lambda: len(truth) > 400, timeout=40), sim.output()[-2000:]

    ctl.kill()
    assert sim.wait_for_output('applying safe voltages', 10), sim.output()[-2000:]
    assert probe.spin_until(lambda: timeouts and timeouts[-1].data >= 4, timeout=10)
    n_dead = len(truth)
    assert probe.spin_until(lambda: len(truth) > n_dead + 2, timeout=5)
    assert list(truth[-1].effort) == [0.0, 0.0]  # safe voltages applied while stepping slowly

    graph.start('heli_smc_controller', params={'use_sim_time': True})
    n = len(truth)
    # the loop closes: hundreds of steps per second again, and the setpoint is reached
    assert probe.spin_until(lambda: len(truth) > n + 400, timeout=30), sim.output()[-2000:]
    assert sim.wait_for_output('commands are back', 5)
    assert wait_loop_closed(probe, truth, timeout=60, since=n), truth[-1].position
    assert in_band(truth[-1]) and sim.alive() and inj.alive()
