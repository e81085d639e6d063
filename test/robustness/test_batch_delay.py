"""The transport delay of the batched closed loop (``simulate_batch(delay=...)``)."""

import numpy as np
import pytest

from heli_model.model import BatchRK4, saturate
from heli_robustness.batch import (
    BatchError,
    FaultGroup,
    broadcast_params,
    make_fault_set,
    simulate_batch,
)
from heli_robustness.inputs import load_setup
from heli_smc_controller.core import build_core


@pytest.fixture(scope='module')
def setup():
    return load_setup('config/scenarios/paper.yaml')


def _run(setup, law='reaching_law', size=3, t_end=1.0, **kw):
    core = build_core(setup.controller, law=law)
    groups = [
        FaultGroup(
            'act',
            slice(1, 2),
            make_fault_set(
                [
                    {
                        'target': 'actuator',
                        'model': 'multiplicative',
                        'magnitude': [0.3, 0.3],
                        'start': 0.5,
                    }
                ],
                1,
                setup.v_max,
            ),
        )
    ]
    return simulate_batch(
        setup.plant,
        core,
        t_end=t_end,
        rate_hz=setup.rate_hz,
        substeps=setup.substeps,
        counts_per_rev=setup.counts,
        groups=groups,
        size=size,
        **kw,
    )


def test_zero_delay_is_the_undelayed_loop_bit_for_bit(setup):
    a, b = _run(setup), _run(setup, delay=0)
    c = _run(setup, delay=np.zeros(3, dtype=int))
    for x, y, z in zip(a, b, c):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x, z)


def test_per_run_delays_equal_runs_with_that_delay_alone(setup):
    mixed = _run(setup, delay=np.array([2, 0, 1]))
    for row, d in enumerate((2, 0, 1)):
        alone = _run(setup, delay=d)
        np.testing.assert_array_equal(mixed.theta[:, row], alone.theta[:, row])
        np.testing.assert_array_equal(mixed.u[:, row], alone.u[:, row])
    assert not np.array_equal(mixed.theta[:, 0], mixed.theta[:, 1])


def test_delayed_plant_gets_zero_then_the_command_d_samples_late(setup):
    """With d = 2 the plant is unforced over the first two periods (0 V: it falls under gravity
    from the origin, eq 13), then driven by u_0: the state at t_3 is the RK4 of those inputs."""
    d = 2
    core = build_core(setup.controller, law='reaching_law')
    res = simulate_batch(
        setup.plant,
        core,
        t_end=0.05,
        rate_hz=setup.rate_hz,
        substeps=setup.substeps,
        counts_per_rev=None,
        size=1,
        delay=d,
    )
    dt = 1.0 / setup.rate_hz
    p = broadcast_params(setup.plant, 1)
    x = np.zeros((4, 1))
    step = BatchRK4(1)
    inputs = [np.zeros((1, 2))] * d + [res.u[k] for k in range(3)]
    for k, u in enumerate(inputs[:4]):
        np.testing.assert_allclose(res.theta[k, 0], x[:2, 0], rtol=0, atol=1e-15, err_msg=f'k={k}')
        step.step(p, x, saturate(p, u), dt, substeps=setup.substeps)
    assert np.any(res.u[0] != 0)  # the command was not zero: the delay is what made the plant idle


def test_bad_delays_are_refused(setup):
    for bad, msg in ((-1, '>= 0'), (0.5, 'whole samples'), (np.array([1, 2]), r'shape \(3,\)')):
        with pytest.raises(BatchError, match=msg):
            _run(setup, delay=bad)


def test_delay_with_forked_parts_equals_one_process(setup):
    one = _run(setup, size=130, t_end=0.3, delay=np.arange(130) % 3)
    two = _run(setup, size=130, t_end=0.3, delay=np.arange(130) % 3, jobs=2)
    for x, y in zip(one, two):
        np.testing.assert_array_equal(x, y)
