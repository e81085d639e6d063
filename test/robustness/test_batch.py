"""The batched closed loop: N runs at once equal N single runs, and equal the controller's own
closed-loop helper; the ±p % draw; the fault sets as the injector validates them.
Pure (no rclpy)."""

import subprocess
import sys

import numpy as np
import pytest

from heli_fault_injector.faults import FaultSet
from heli_model.model import HeliParams
from heli_model.plant import plant_params
from heli_robustness.batch import BatchError, FaultGroup, make_fault_set, simulate_batch
from heli_robustness.perturb import FIELDS, draw_plants
from heli_sim_node.defaults import sim_defaults
from heli_smc_controller.closed_loop import simulate
from heli_smc_controller.core import build_core, controller_defaults

COUNTS = (4096, 8192)
PERTURBED = ['k_pp', 'k_yy', 'k_py', 'k_yp', 'b_p', 'b_y', 'm_heli', 'l_cm', 'j_eq_p', 'j_eq_y']


@pytest.fixture(scope='module')
def nominal():
    return plant_params(sim_defaults())


@pytest.fixture(scope='module')
def values():
    return controller_defaults()


def _row(p: HeliParams, i: int) -> HeliParams:
    return HeliParams(
        **{k: (np.asarray(v)[i : i + 1] if np.ndim(v) else v) for k, v in p.as_dict().items()}
    )


def _single(nominal, core, faults, t_end=2.0):
    """One run of ``faults`` alone: a batch of size 1 at 200 Hz, 2 substeps."""
    return simulate_batch(
        nominal,
        core,
        t_end=t_end,
        rate_hz=200.0,
        substeps=2,
        counts_per_rev=COUNTS,
        groups=[FaultGroup('x', slice(0, 1), make_fault_set(faults, 1, [24, 15]))],
        size=1,
    )


FAULTS = {
    'actuator_multiplicative': [
        {'target': 'actuator', 'model': 'multiplicative', 'magnitude': [0.3, 0.3], 'start': 1.0}
    ],
    'sensor_additive': [
        {'target': 'sensor', 'model': 'additive', 'magnitude': [0.2, 0.2], 'start': 1.0}
    ],
    'component_multiplicative': [
        {'target': 'component', 'model': 'multiplicative', 'magnitude': [0.5, 0.5], 'start': 1.0}
    ],
}


@pytest.mark.parametrize('law', ['super_twisting', 'reaching_law', 'pid'])
@pytest.mark.parametrize('fault', sorted(FAULTS))
def test_batch_equals_single_runs(nominal, values, law, fault):
    plants, _ = draw_plants(nominal, 4, 0.2, 7, PERTURBED)
    core = build_core(values, law=law)
    b_nom = np.stack([plants.b_p, plants.b_y], -1)

    def run(p, n, damp):
        g = FaultGroup(fault, slice(0, n), make_fault_set(FAULTS[fault], n, [24.0, 15.0], damp))
        return simulate_batch(
            p, core, t_end=2.0, rate_hz=200.0, substeps=2, counts_per_rev=COUNTS, groups=[g]
        )

    batch = run(plants, 4, b_nom)
    assert batch.theta.shape == (400, 4, 2)
    for i in range(4):
        one = run(_row(plants, i), 1, b_nom[i : i + 1])
        np.testing.assert_array_equal(
            one.theta[:, 0], batch.theta[:, i], err_msg=f'run {i} angles'
        )
        np.testing.assert_array_equal(one.u[:, 0], batch.u[:, i], err_msg=f'run {i} voltages')
        np.testing.assert_array_equal(one.y[:, 0], batch.y[:, i], err_msg=f'run {i} measurement')


def test_groups_of_a_batch_are_independent(nominal, values):
    """Two fault groups in one batch give what each gives alone (packing faults is harmless)."""
    core = build_core(values, law='super_twisting')
    fa, fb = FAULTS['actuator_multiplicative'], FAULTS['sensor_additive']
    both = simulate_batch(
        nominal,
        core,
        t_end=2.0,
        rate_hz=200.0,
        substeps=2,
        counts_per_rev=COUNTS,
        groups=[
            FaultGroup('a', slice(0, 1), make_fault_set(fa, 1, [24, 15])),
            FaultGroup('b', slice(1, 2), make_fault_set(fb, 1, [24, 15])),
        ],
        size=2,
    )
    for j, f in enumerate((fa, fb)):
        alone = _single(nominal, core, f)
        np.testing.assert_array_equal(alone.theta[:, 0], both.theta[:, j])


def test_batch_matches_the_controllers_closed_loop_helper(nominal, values):
    """Same sample order as heli_smc_controller.closed_loop.simulate
    (the node logic's own loop)."""
    core = build_core(values, law='super_twisting')
    f = FAULTS['actuator_multiplicative']
    res = simulate_batch(
        nominal,
        core,
        t_end=3.0,
        rate_hz=200.0,
        substeps=2,
        counts_per_rev=COUNTS,
        groups=[FaultGroup('a', slice(0, 1), make_fault_set(f, 1, [24, 15]))],
        size=1,
    )
    fs = make_fault_set(f, 1, [24, 15])
    ref = simulate(
        nominal,
        core,
        3.0,
        dt=0.005,
        substeps=2,
        counts_per_rev=COUNTS,
        actuator_fault=lambda t, u: fs.actuate(t, u),
    )
    # closed_loop uses t = k*dt, the batch the sim's integer-ns stamps: equal to rounding
    np.testing.assert_allclose(res.theta[:, 0], ref.x[:, :2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.u[:, 0], ref.u_cmd, rtol=0, atol=1e-9)


def test_per_run_magnitudes_act_like_separate_faults(nominal, values):
    core = build_core(values, law='reaching_law')
    base = FAULTS['actuator_multiplicative']
    mags = np.array([[0.0, 0.0], [0.4, 0.4]])
    res = simulate_batch(
        nominal,
        core,
        t_end=2.0,
        rate_hz=200.0,
        substeps=2,
        counts_per_rev=COUNTS,
        groups=[FaultGroup('s', slice(0, 2), make_fault_set(base, 2, [24, 15], magnitudes=mags))],
    )
    for i, m in enumerate(mags):
        f = [dict(base[0], magnitude=m.tolist())]
        one = _single(nominal, core, f)
        np.testing.assert_array_equal(one.theta[:, 0], res.theta[:, i])


def test_fault_sets_refuse_what_the_injector_refuses():
    with pytest.raises(BatchError, match='cannot be batched'):
        make_fault_set(
            [{'target': 'sensor', 'model': 'noise', 'magnitude': [0.01, 0.01]}], 3, [24, 15]
        )
    with pytest.raises(BatchError, match=r'\[0, 1\]'):
        make_fault_set(
            [{'target': 'actuator', 'model': 'additive', 'magnitude': [0.3, 0.3]}],
            2,
            [24, 15],
            magnitudes=[[0.2, 0.2], [1.5, 1.5]],
        )
    with pytest.raises(BatchError, match='-B_nom'):
        make_fault_set(
            [{'target': 'component', 'model': 'additive', 'magnitude': [-0.9, 0.0]}],
            1,
            [24, 15],
            nominal_damping=[[0.8, 0.318]],
        )
    assert isinstance(make_fault_set([], 5, [24, 15]), FaultSet)


def test_draw_stays_within_bounds_and_is_seeded(nominal):
    p, f = draw_plants(nominal, 5000, 0.2, 11, PERTURBED)
    assert f.shape == (5000, len(PERTURBED))
    assert np.all(f >= 0.8) and np.all(f <= 1.2)
    assert f.min() < 0.81 and f.max() > 1.19  # the whole range is used
    for j, k in enumerate(PERTURBED):
        v = np.asarray(getattr(p, k))
        nom = float(getattr(nominal, k))
        assert v.shape == (5000,)
        np.testing.assert_allclose(v, nom * f[:, j], rtol=1e-15)
        assert np.all(v >= 0.8 * nom * (1 - 1e-15)) and np.all(v <= 1.2 * nom * (1 + 1e-15))
    for k in set(FIELDS) - set(PERTURBED):
        assert np.ndim(getattr(p, k)) == 0 and getattr(p, k) == getattr(nominal, k)
    p2, f2 = draw_plants(nominal, 5000, 0.2, 11, PERTURBED)
    np.testing.assert_array_equal(f, f2)
    _, f3 = draw_plants(nominal, 5000, 0.2, 12, PERTURBED)
    assert not np.array_equal(f, f3)
    with pytest.raises(ValueError, match='unknown plant parameters'):
        draw_plants(nominal, 3, 0.2, 0, ['k_zz'])
    with pytest.raises(ValueError, match='spread'):
        draw_plants(nominal, 3, 1.0, 0, PERTURBED)


@pytest.mark.parametrize(
    'module',
    [
        'heli_robustness.batch',
        'heli_robustness.perturb',
        'heli_robustness.inputs',
        'heli_robustness.scoring',
        'heli_robustness.montecarlo',
        'heli_robustness.sweeps',
        'heli_robustness.parallel',
        'heli_robustness.report',
        'heli_robustness.cli',
    ],
)
def test_core_does_not_import_rclpy(module):
    code = f"import sys, {module}; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def test_split_over_processes_equals_one_process(nominal, values):
    """jobs > 1 forks workers over contiguous row ranges: every array of the result is the same,
    with groups that cross the split, per-run magnitudes, held (stuck) values
    and damping faults."""
    n = 200
    plants, _ = draw_plants(nominal, n, 0.2, 3, PERTURBED)
    b_nom = np.stack([plants.b_p, plants.b_y], -1)
    core = build_core(values, law='super_twisting')

    def groups():
        mags = np.repeat(np.linspace(0.0, 0.3, 90)[:, None], 2, axis=1)
        return [
            FaultGroup(
                's',
                slice(20, 110),
                make_fault_set(FAULTS['sensor_additive'], 90, [24, 15], magnitudes=mags),
            ),
            FaultGroup(
                'st',
                slice(110, 150),
                make_fault_set(
                    [
                        {
                            'target': 'actuator',
                            'model': 'stuck',
                            'magnitude': [1, 0],
                            'start': 0.5,
                            'duration': 0.5,
                        }
                    ],
                    40,
                    [24, 15],
                ),
            ),
            FaultGroup(
                'c',
                slice(150, 200),
                make_fault_set(FAULTS['component_multiplicative'], 50, [24, 15], b_nom[150:200]),
            ),
        ]

    def run(jobs):
        return simulate_batch(
            plants,
            core,
            t_end=1.5,
            rate_hz=200.0,
            substeps=2,
            counts_per_rev=COUNTS,
            groups=groups(),
            jobs=jobs,
        )

    one = run(1)
    for jobs in (2, 3):
        many = run(jobs)
        for field in one._fields:
            np.testing.assert_array_equal(getattr(many, field), getattr(one, field), err_msg=field)


def test_controller_results_do_not_depend_on_the_memory_layout(values):
    """The loop feeds the controller axis-major (Fortran-order) arrays; C order gives the same."""
    rng = np.random.default_rng(4)
    y = rng.uniform(-1.0, 2.0, size=(50, 300, 2))
    for law in ('super_twisting', 'reaching_law', 'paper_super_twisting', 'boundary_layer', 'pid'):
        outs = []
        for order in ('C', 'F'):
            core = build_core(values, law=law)
            rows = []
            for k in range(y.shape[0]):
                out = core.update(k * 0.005, np.array(y[k], order=order))
                rows.append(np.array(out.u))
            outs.append(np.array(rows))
        np.testing.assert_array_equal(outs[0], outs[1], err_msg=law)
