"""Pure tests of the plant model (eqs 7-15) and the stateful Plant: no rclpy, no DDS."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from heli_common.contract.params import load_params_file
from heli_model import model
from heli_model.model import HeliParams
from heli_model.plant import EndStops, Plant, period_ns, plant_params

CONFIG = Path(__file__).resolve().parents[2] / 'heli_sim_node' / 'config'


def sim_values(*overlays: str) -> dict:
    values = load_params_file(CONFIG / 'sim.yaml', 'heli_sim_node')
    for name in overlays:
        values.update(load_params_file(CONFIG / name, 'heli_sim_node'))
    return values


@pytest.fixture
def params() -> HeliParams:
    return plant_params(sim_values())


def make_plant(params, **kw) -> Plant:
    kw.setdefault('rate_hz', 200.0)
    kw.setdefault('substeps', 2)
    return Plant(params, **kw)


# -- parameters ---------------------------------------------------------------------------------
def test_manufacturer_defaults_from_params_file(params):
    assert params.k_yy == pytest.approx(0.072)
    assert (params.k_pp, params.k_py, params.k_yp) == pytest.approx((0.204, 0.0068, 0.0219))
    # damping has one source: damping.pitch / damping.yaw
    assert (params.b_p, params.b_y) == pytest.approx((0.800, 0.318))
    assert 'model.b_p' not in sim_values() and 'model.b_y' not in sim_values()


def test_from_mapping_keeps_working_with_model_b_names():
    """The controller's own nominal file may name model.b_p / model.b_y: those win."""
    values = sim_values()
    values.update({'model.b_p': 0.5, 'model.b_y': 0.2})
    p = HeliParams.from_mapping(values, prefix='model.')
    assert (p.b_p, p.b_y) == (0.5, 0.2)
    with pytest.raises(KeyError, match='model.b_p'):
        HeliParams.from_mapping(sim_values(), prefix='model.', aliases={})


def test_plant_params_ignore_model_b_in_favour_of_live_damping():
    values = sim_values()
    values.update({'model.b_p': 99.0, 'damping.pitch': 0.4})
    assert plant_params(values).b_p == 0.4


@pytest.mark.parametrize(
    'name,value,match',
    [
        ('model.m_heli', 0.0, 'm_heli must be > 0'),
        ('damping.pitch', -0.1, 'b_p must be >= 0'),
        ('model.j_eq_p', float('nan'), 'j_eq_p must be finite'),
    ],
    ids=['mass-zero', 'damping-negative', 'inertia-nan'],
)
def test_impossible_parameters_refused(name, value, match):
    values = sim_values()
    values[name] = value
    with pytest.raises(ValueError, match=match):
        plant_params(values)


# -- equilibria (eqs 9-14 at rest) and the paper's K_yy (SPEC 7.1) ----------------------------
def test_voltages_holding_one_radian(params):
    u = model.equilibrium_voltages(params, 1.0)
    np.testing.assert_allclose(u, [6.77, -2.06], atol=0.01)
    # and the plant really stays there
    plant = make_plant(params, x0=[1.0, 0.3, 0.0, 0.0])
    for _ in range(400):
        plant.step(u)
    np.testing.assert_allclose(plant.x, [1.0, 0.3, 0.0, 0.0], atol=1e-9)


def test_paper_table1_kyy_overlay_needs_minus_22_7_volts():
    values = sim_values('paper_table1_kyy.yaml')
    assert set(load_params_file(CONFIG / 'paper_table1_kyy.yaml', 'heli_sim_node')) == {
        'model.k_yy'
    }
    p = plant_params(values)
    assert p.k_yy == pytest.approx(0.0072)
    u = model.equilibrium_voltages(p, 1.0)
    assert u[1] == pytest.approx(-22.7, abs=0.05)
    assert abs(u[1]) > p.v_max_y  # beyond the ±15 V yaw limit: the setpoint cannot be held
    # saturated at -15 V the yaw axis drifts away from rest
    plant = make_plant(p, x0=[1.0, 0.0, 0.0, 0.0])
    for _ in range(200):
        applied = plant.step(u)
    assert applied[1] == -15.0
    assert abs(plant.x[1]) > 0.05


# -- conservation and accuracy ---------------------------------------------------------------
def test_energy_conserved_without_damping_and_input(params):
    """B = 0, u = 0, w = 0: T + V of eqs 2-3 constant to 1e-6 relative over 10 s."""
    p = params.replace(b_p=0.0, b_y=0.0)
    plant = make_plant(p, x0=[0.4, 0.0, 1.5, 2.0])
    e0 = float(model.energy(p, plant.x))
    worst = 0.0
    for _ in range(2000):  # 10 s at 200 Hz
        plant.step([0.0, 0.0])
        worst = max(worst, abs(float(model.energy(p, plant.x)) - e0))
    assert abs(e0) > 0.5  # the scale the relative error refers to
    assert worst / abs(e0) < 1e-6, worst / abs(e0)
    # it really moved through the nonlinear range (pitch swings, yaw spins)
    assert abs(plant.x[1]) > 1.0


def test_energy_dissipated_with_damping(params):
    plant = make_plant(params, x0=[0.4, 0.0, 1.5, 2.0])
    e = [float(model.energy(params, plant.x))]
    for _ in range(400):
        plant.step([0.0, 0.0])
        e.append(float(model.energy(params, plant.x)))
    assert np.all(np.diff(e) < 1e-12)


def test_plant_matches_fine_rk4_for_constant_voltages(params):
    """The default 2 substeps per 5 ms agree with a 100-substep RK4 to far below 1e-3 rad."""
    plant = make_plant(params)
    x = np.zeros(4)
    u = np.array([14.0, -3.0])
    worst = 0.0
    for _ in range(600):  # 3 s
        plant.step(u)
        x = model.rk4_step(params, x, u, 0.005, substeps=100)
        worst = max(worst, float(np.max(np.abs(plant.x[:2] - x[:2]))))
    assert worst < 1e-6, worst
    assert abs(x[0]) > 0.3 and abs(x[1]) > 0.3  # both axes moved


def test_small_motions_follow_the_linearised_model(params):
    """About θ0 = 0.5 rad at rest, a 0.05 V step gives the response of ẋ = A δx + B δu."""
    th0 = 0.5
    x0 = np.array([th0, 0.0, 0.0, 0.0])
    u0 = model.equilibrium_voltages(params, th0)
    a, b = model.linearize(params, x0, u0)
    du = np.array([0.05, -0.05])
    plant = make_plant(params, x0=x0)
    dx = np.zeros(4)
    h = 0.005 / 20
    lin = lambda d: a @ d + b @ du  # noqa: E731
    err, amp = 0.0, 0.0
    for _ in range(200):  # 1 s
        plant.step(u0 + du)
        for _ in range(20):
            k1 = lin(dx)
            k2 = lin(dx + 0.5 * h * k1)
            k3 = lin(dx + 0.5 * h * k2)
            k4 = lin(dx + h * k3)
            dx = dx + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        err = max(err, float(np.max(np.abs(plant.x - x0 - dx))))
        amp = max(amp, float(np.max(np.abs(dx))))
    assert amp > 0.01
    assert err < 0.03 * amp, (err, amp)


def test_torque_input_equals_the_voltage_torque(params):
    """External torque w enters like K u (eq 15): w = K_pp·v on pitch equals voltage v on pitch."""
    a = make_plant(params)
    b = make_plant(params)
    v = 3.0
    for _ in range(200):
        a.step([10.0 + v, 0.0])
        b.step([10.0, 0.0], w=[params.k_pp * v, params.k_yp * v])
    np.testing.assert_allclose(a.x, b.x, rtol=1e-12, atol=1e-12)


# -- saturation, end stops, encoders, time ------------------------------------------------------
def test_voltage_saturation(params):
    plant = make_plant(params)
    np.testing.assert_array_equal(plant.step([100.0, -100.0]), [24.0, -15.0])
    np.testing.assert_array_equal(plant.applied, [24.0, -15.0])
    with pytest.raises(ValueError):
        plant.step([float('nan'), 0.0])


def test_end_stops_hold_pitch_at_rest_angle(params):
    stops = EndStops(-0.7069, 0.7069)
    plant = make_plant(params, end_stops=stops)
    for _ in range(400):
        plant.step([0.0, 0.0])  # motors off: the helicopter falls onto its lower stop
    assert plant.x[0] == pytest.approx(-0.7069)
    assert plant.x[2] == pytest.approx(0.0)
    free = make_plant(params)
    for _ in range(400):
        free.step([0.0, 0.0])
    assert free.x[0] < -1.0  # without stops it swings below
    with pytest.raises(ValueError, match='pitch_min < pitch_max'):
        EndStops(0.5, -0.5)


def test_encoder_quantisation(params):
    plant = make_plant(params, x0=[0.123456, -0.654321, 0.0, 0.0])
    r = plant.reading()
    res = 2 * np.pi / np.array([4096, 8192])
    np.testing.assert_allclose(r / res, np.round(r / res), atol=1e-9)
    assert np.all(np.abs(r - plant.x[:2]) <= res / 2 + 1e-15)
    assert r[0] != plant.x[0]


def test_plant_time_integer_ns(params):
    assert period_ns(200.0) == 5_000_000
    plant = make_plant(params)
    for _ in range(10_000):
        plant.k += 1  # time is k·T_s exactly, no float accumulation
    assert plant.time_ns == 50_000_000_000 and plant.time == 50.0


def test_live_parameter_change_takes_effect_next_step(params):
    a = make_plant(params, x0=[0.0, 0.0, 1.0, 1.0])
    b = make_plant(params.replace(b_p=0.4), x0=[0.0, 0.0, 1.0, 1.0])
    a.set_params(params.replace(b_p=0.4))
    a.step([0.0, 0.0])
    b.step([0.0, 0.0])
    np.testing.assert_array_equal(a.x, b.x)


@pytest.mark.parametrize('module', ['heli_model.model', 'heli_model.plant'])
def test_core_is_pure(module):
    code = f"import sys, {module}; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def test_quantize_resolution_constant():
    assert model.quantize(2 * math.pi / 4096 * 0.6, 4096) == pytest.approx(2 * math.pi / 4096)


def test_single_state_fast_path_equals_batched_path(params):
    """One state takes a pure-Python path (speed); it must equal the vectorised NumPy path."""
    rng = np.random.default_rng(7)
    x = rng.normal(size=(50, 4)) * [1.0, 2.0, 3.0, 3.0]
    u = rng.normal(size=(50, 2)) * 10.0
    w = rng.normal(size=(50, 2)) * 0.1
    batch_d = model.dynamics(params, x, u, w)
    batch_x = model.rk4_step(params, x, u, 0.005, w=w, substeps=3)
    for i in range(50):
        np.testing.assert_allclose(
            model.dynamics(params, x[i], u[i], w[i]), batch_d[i], rtol=1e-13, atol=1e-13
        )
        np.testing.assert_allclose(
            model.rk4_step(params, x[i], u[i], 0.005, w=w[i], substeps=3),
            batch_x[i],
            rtol=1e-13,
            atol=1e-13,
        )
    # Monte-Carlo batches of parameters still broadcast
    pb = params.replace(b_p=np.array([0.4, 0.8]))
    out = model.rk4_step(pb, np.zeros((2, 4)), np.full((2, 2), 5.0), 0.005)
    assert out.shape == (2, 4)
    assert abs(out[0, 2]) > abs(out[1, 2])  # less damping, faster (falling) pitch rate


def _perturbed(params, n, seed):
    rng = np.random.default_rng(seed)
    return params.replace(
        **{
            k: getattr(params, k) * rng.uniform(0.8, 1.2, n)
            for k in (
                'k_pp',
                'k_yy',
                'k_py',
                'k_yp',
                'b_p',
                'b_y',
                'm_heli',
                'l_cm',
                'j_eq_p',
                'j_eq_y',
            )
        }
    )


@pytest.mark.parametrize('substeps', [1, 2, 3])
@pytest.mark.parametrize('torque', [False, True])
def test_batch_rk4_equals_rk4_step_bit_for_bit(params, substeps, torque):
    """BatchRK4 (the Monte-Carlo loop's plant step, rows [θ; ψ; θ̇; ψ̇]) is rk4_step in buffers."""
    rng = np.random.default_rng(substeps)
    p = _perturbed(params, 300, 3)
    x = rng.normal(size=(300, 4)) * [1.0, 2.0, 3.0, 3.0]
    u = rng.normal(size=(300, 2)) * 10.0
    w = rng.normal(size=(300, 2)) * 0.1 if torque else None
    rows = np.ascontiguousarray(x.T)
    step = model.BatchRK4(300)
    step.step(p, rows, u, 0.005, substeps=substeps, w=w)
    np.testing.assert_array_equal(rows.T, model.rk4_step(p, x, u, 0.005, w=w, substeps=substeps))
    # and a single run's float path gives the same numbers as its row of the batch
    for i in range(0, 300, 37):
        pi = HeliParams(**{k: (float(v[i]) if np.ndim(v) else v) for k, v in p.as_dict().items()})
        one = model.rk4_step(
            pi, x[i], u[i], 0.005, w=None if w is None else w[i], substeps=substeps
        )
        np.testing.assert_allclose(one, rows[:, i], rtol=1e-15, atol=1e-15)


def test_model_terms_follow_the_parameters(params):
    """The cached parameter combinations belong to one parameter set: replace() forms new ones."""
    assert params.terms is params.terms
    assert params.terms.ml2 == params.m_heli * params.l_cm**2
    assert params.terms.j_th == params.j_eq_p + params.m_heli * params.l_cm**2
    assert params.terms.scalar
    other = params.replace(b_p=np.array([0.4, 0.8]))
    assert not other.terms.scalar and other.terms is not params.terms
    np.testing.assert_array_equal(other.terms.b_p, [0.4, 0.8])
    u = model.inverse_dynamics(params, [1.0, 0.5, 0.2, -0.1], [0.3, -0.2])
    x = np.array([1.0, 0.5, 0.2, -0.1])
    j_th, j_ps = model.inertia(params, x[0])
    q_th, q_ps = model.generalized_forces(params, x)
    np.testing.assert_allclose(
        model.input_matrix(params) @ u, [j_th * 0.3 + q_th, j_ps * -0.2 + q_ps], rtol=1e-12
    )
