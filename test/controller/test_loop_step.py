"""The one closed-loop step (heli_smc_controller.loop_step) that the pure closed loop, the FDI loop
and the Monte-Carlo batch all run: the transport delay, dropout and divergence handling, and the
three loops agreeing sample for sample where they model the same thing. Pure (no rclpy)."""

from __future__ import annotations

import numpy as np
import pytest

from heli_fault_injector.faults import FaultSet, FaultSpec
from heli_robustness.batch import FaultGroup, make_fault_set, simulate_batch
from heli_robustness.fdi_loop import run_loop
from heli_sim_node.defaults import sim_plant
from heli_smc_controller.closed_loop import simulate
from heli_smc_controller.core import build_core, controller_defaults
from heli_smc_controller.loop_step import CallableFaults, LoopStep, RowsRK4, TransportDelay

PLANT, COUNTS = sim_plant()
V_MAX = [24.0, 15.0]


def test_transport_delay_hands_each_command_over_d_samples_later_and_0_V_before():
    line = TransportDelay(3, (2,))
    got = [line(k, np.array([k + 1.0, -(k + 1.0)])).copy() for k in range(8)]
    assert [g.tolist() for g in got[:3]] == [[0.0, 0.0]] * 3
    assert [g[0] for g in got[3:]] == [1.0, 2.0, 3.0, 4.0, 5.0]
    per_run = TransportDelay(np.array([0, 2]), (2, 2))
    out = [per_run(k, np.full((2, 2), k + 1.0)).copy() for k in range(4)]
    assert [o[0, 0] for o in out] == [1.0, 2.0, 3.0, 4.0]  # run 0: no delay
    assert [o[1, 0] for o in out] == [0.0, 0.0, 1.0, 2.0]  # run 1: two samples late
    with pytest.raises(ValueError, match='>= 0'):
        TransportDelay(-1, (2,))


def _step(**kw) -> LoopStep:
    core = build_core(controller_defaults())
    return LoopStep(PLANT, core, dt=0.005, substeps=2, counts_per_rev=COUNTS, **kw)


def test_a_dropped_sample_holds_the_last_reading():
    drops = {3, 4}
    step = _step(
        faults=CallableFaults(sensor=lambda t, y: None if round(t / 0.005) in drops else y)
    )
    x = np.array([0.2, 0.1, 0.0, 0.0])
    ys = []
    for k in range(8):
        s = step.sample(k, k * 0.005, x)
        ys.append(s.y.copy())
        x = step.advance(x, s)
    np.testing.assert_array_equal(ys[3], ys[2])
    np.testing.assert_array_equal(ys[4], ys[2])
    assert not np.array_equal(ys[5], ys[2])  # the plant moved meanwhile (motors on)


def test_guard_sets_a_non_finite_reading_to_zero_and_flags_only_that_run():
    core = build_core(controller_defaults())
    bad_row = lambda t, y: np.where(np.arange(3)[:, None] == 1, np.nan, y)  # run 1 reads NaN
    step = LoopStep(
        PLANT,
        core,
        dt=0.005,
        substeps=2,
        counts_per_rev=COUNTS,
        faults=CallableFaults(sensor=bad_row),
        integrator=RowsRK4(3),
        guard=True,
    )
    x = np.zeros((4, 3))
    s = step.sample(0, 0.0, x)
    assert step.diverged.tolist() == [False, True, False]
    assert s.y[1].tolist() == [0.0, 0.0] and np.all(np.isfinite(s.u))


def test_fdi_loop_in_monitor_mode_is_the_plain_closed_loop_sample_for_sample():
    """The FDI only watches in monitor mode: with the same faults the loops must coincide."""
    spec = dict(target='sensor', model='additive', magnitude=[0.1, 0.0], start=1.0)
    fdi = run_loop(2.0, faults=[spec], substeps=2)
    fs = FaultSet(V_MAX)
    fs.add(FaultSpec.create(**spec))
    plain = simulate(
        PLANT,
        build_core(controller_defaults()),
        2.0,
        substeps=2,
        counts_per_rev=COUNTS,
        sensor_fault=fs.measure,
    )
    np.testing.assert_array_equal(fdi.x, plain.x)
    np.testing.assert_array_equal(fdi.u, plain.u)
    assert np.any(fdi.y[-1] != plain.x[-1, :2])  # the bias is in the reading


def test_batch_with_a_per_run_delay_equals_the_closed_loop_with_that_delay():
    core = build_core(controller_defaults(), law='reaching_law')
    f = [dict(target='actuator', model='multiplicative', magnitude=[0.3, 0.3], start=0.5)]
    res = simulate_batch(
        PLANT,
        core,
        t_end=1.5,
        rate_hz=200.0,
        substeps=2,
        counts_per_rev=COUNTS,
        groups=[FaultGroup('a', slice(0, 2), make_fault_set(f, 2, V_MAX))],
        size=2,
        delay=np.array([0, 3]),
    )
    for i, d in enumerate((0, 3)):
        fs = make_fault_set(f, 1, V_MAX)
        ref = simulate(
            PLANT,
            core,
            1.5,
            substeps=2,
            counts_per_rev=COUNTS,
            actuator_fault=lambda t, u, fs=fs: fs.actuate(t, u),
            delay=d,
        )
        # the batch's clock is the sim's integer-ns stamps, the closed loop's k*dt: equal to
        # rounding
        np.testing.assert_allclose(res.theta[:, i], ref.x[:, :2], rtol=0, atol=1e-12)
