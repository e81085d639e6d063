"""Closed loop on the pure plant (heli_model.model.rk4_step, sim.yaml defaults, encoder
quantisation, 200 Hz, zero-order hold): settling, chattering, anti-windup, bad measurements."""

from __future__ import annotations

import numpy as np
import pytest

from heli_model.model import HeliParams
from heli_sim_node.defaults import sim_plant
from heli_smc_controller.closed_loop import simulate
from heli_smc_controller.core import BadMeasurement, build_core, controller_defaults
from heli_smc_controller.laws import SuperTwisting

PLANT, COUNTS = sim_plant()  # heli_sim_node/config/sim.yaml, as the sim builds it
TARGET = np.array([1.0, 2.0])  # the paper's setpoint, rad
SMC_LAWS = ['reaching_law', 'paper_super_twisting', 'super_twisting', 'boundary_layer']


@pytest.fixture(scope='module')
def plant() -> HeliParams:
    assert COUNTS == (4096, 8192)  # SPEC section 3 encoders
    return PLANT


@pytest.fixture(scope='module')
def runs(plant):
    """One 6 s step response per law with the default gains (shared by the tests below)."""
    values = controller_defaults()
    return {
        law: simulate(plant, build_core(values, law=law), 6.0, counts_per_rev=COUNTS)
        for law in SMC_LAWS
    }


def settling_time(t, y, target, band=0.02):
    """2 % settling time: first time after which |y - target| <= band*|target| for good."""
    out = []
    for i in range(y.shape[-1]):
        bad = np.nonzero(np.abs(y[:, i] - target[i]) > band * abs(target[i]))[0]
        out.append(0.0 if len(bad) == 0 else t[bad[-1]] + (t[1] - t[0]))
    return np.array(out)


@pytest.mark.parametrize('law', SMC_LAWS)
def test_every_sliding_mode_law_settles_within_4s(runs, law):
    res = runs[law]
    ts = settling_time(res.t, res.x[:, :2], TARGET)
    assert np.all(ts < 4.0), f'{law}: 2 % settling times {ts} s'
    saturated = int(np.sum(np.any(res.u_raw != res.u_cmd, axis=-1)))
    assert saturated <= 5, f'{law}: saturated for {saturated} samples'
    assert np.all(np.abs(res.x[-1, :2] - TARGET) < 0.01)


def test_super_twisting_chatters_10x_less_than_reaching_law(runs):
    hold = runs['super_twisting'].t >= 4.0  # holding the setpoint: what is left is chattering
    tv = {law: np.abs(np.diff(runs[law].u_cmd[hold], axis=0)).sum(axis=0) for law in runs}
    ratio = tv['reaching_law'] / tv['super_twisting']
    assert np.all(ratio >= 10.0), f'total variation ratio reaching/super-twisting {ratio}, TV {tv}'
    # the paper's "super-twisting" (eq 30) is no better than the reaching law (SPEC 7.2)
    assert np.all(tv['paper_super_twisting'] > 0.5 * tv['reaching_law'])


def _loss_of_thrust(t, u):
    """Actuator fault: 80 % loss for the first 3 s (the helicopter cannot lift: saturation)."""
    return u * (0.2 if t < 3.0 else 1.0)


def test_super_twisting_integral_does_not_wind_up(plant):
    values = controller_defaults()
    core = build_core(values, law='super_twisting')
    res = simulate(plant, core, 6.0, counts_per_rev=COUNTS, actuator_fault=_loss_of_thrust)
    # a copy of the law without anti-windup (no z bound, no conditional integration)
    naive = build_core(values, law='super_twisting')
    law = naive.law
    naive.law = SuperTwisting(law.nominal, law.surface.c, law.k1, law.k2, [1e9, 1e9], [1e9, 1e9])
    res_naive = simulate(plant, naive, 6.0, counts_per_rev=COUNTS, actuator_fault=_loss_of_thrust)
    sat = np.any(res.u_raw != res.u_cmd, axis=-1)
    assert sat[res.t < 3.0].mean() > 0.5, 'scenario must saturate'
    z_bound = np.asarray(values['super_twisting.z_max'])
    assert np.all(np.abs(core.law.z) <= z_bound)
    over = res.x[res.t > 3.0, 0].max() - TARGET[0]
    over_naive = res_naive.x[res_naive.t > 3.0, 0].max() - TARGET[0]
    assert over_naive > 0.3, f'naive law should overshoot after windup, got {over_naive}'
    assert over < 0.25 * over_naive, f'overshoot with anti-windup {over}, without {over_naive}'
    assert abs(res.x[-1, 0] - TARGET[0]) < 0.05


def test_nan_measurement_never_reaches_the_output(plant):
    core = build_core(controller_defaults())
    core.reset()
    first = core.update(0.0, [0.0, 0.0])
    z = core.law.state()['z'].copy()
    for bad in ([np.nan, 0.0], [0.0, np.inf], [1.0], [[0.0, 0.0, 0.0]]):
        with pytest.raises(BadMeasurement):
            core.update(0.005, bad)
    assert core.last is first and core.last_t == 0.0
    np.testing.assert_array_equal(core.law.state()['z'], z)
    out = core.update(0.005, [0.001, 0.0])
    assert np.all(np.isfinite(out.u)) and not out.reinitialised


def test_gap_and_time_going_back_reinitialise(plant):
    core = build_core(controller_defaults())
    core.reset()
    core.update(0.0, [0.0, 0.0])
    out = core.update(0.005, [0.01, 0.0])
    assert not out.reinitialised and out.y_dot[0] > 0.1
    again = core.update(0.005, [0.5, 0.5])  # same stamp: the same answer
    assert again is out
    later = core.update(10.0, [0.5, 0.5])  # a gap: no difference across it
    assert later.reinitialised
    np.testing.assert_array_equal(later.y_dot, [0.0, 0.0])
    back = core.update(1.0, [0.5, 0.5])  # time jumped back (restarted sim)
    assert back.reinitialised


def test_monte_carlo_batch(plant):
    """The core runs many loops at once: plant parameters batched, x0 of shape (n, 4)."""
    n = 16
    rng = np.random.default_rng(3)
    batch = plant.replace(
        b_p=plant.b_p * rng.uniform(0.5, 1.5, n), b_y=plant.b_y * rng.uniform(0.5, 1.5, n)
    )
    res = simulate(
        batch, build_core(controller_defaults()), 4.0, x0=np.zeros((n, 4)), counts_per_rev=COUNTS
    )
    assert res.x.shape == (800, n, 4) and res.u.shape == (800, n, 2)
    assert np.all(np.abs(res.x[-1, :, :2] - TARGET) < 0.05)


def test_transport_delay_applies_each_command_d_periods_later(plant):
    values = controller_defaults()
    res = simulate(plant, build_core(values), 0.5, counts_per_rev=COUNTS, delay=3)
    np.testing.assert_array_equal(res.u[:3], 0.0)  # nothing has arrived yet
    np.testing.assert_array_equal(res.u[3:], res.u_cmd[:-3])  # within the limits already
    with pytest.raises(ValueError, match='whole number'):
        simulate(plant, build_core(values), 0.1, delay=1.5)


@pytest.mark.parametrize('delay', [1, 2, 3])
def test_default_law_holds_the_2_percent_band_with_a_transport_delay(plant, delay):
    """SPEC 2 realtime: an answer may reach the plant a few periods late (docs/gains.md)."""
    values = controller_defaults()
    res = simulate(plant, build_core(values), 12.0, counts_per_rev=COUNTS, delay=delay)
    worst = np.abs(res.x[res.t >= 5.0][:, :2] - TARGET).max(axis=0)
    assert np.all(worst <= 0.02 * TARGET), f'{values["law"]}, delay {delay}: worst |e| {worst}'
