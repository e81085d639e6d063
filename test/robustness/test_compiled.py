"""The compiled batch loop (heli_robustness.compiled) against the NumPy loop it replaces.

Every law, both differentiators, every batchable fault model alone and composed, per-run
magnitudes, transport delays, exact and quantised angles, a diverging run, the forked split:
``simulate_batch(loop='compiled')`` must give what ``loop='numpy'`` gives, to 1e-9 (the
issue's bound). Without the order-2 differentiator it is also bit for bit, and asserted so: that
differentiator's ``|d|^(2/3)`` is NumPy's SIMD ``power`` in one loop and libm's ``pow`` in the
other, which differ in the last bit for some inputs. Pure (no rclpy).
"""

import os
from pathlib import Path

import numpy as np
import pytest

from batch_reference import COUNTS, PERTURBED, _f
from heli_model.model import HeliParams
from heli_model.plant import plant_params
from heli_robustness import compiled
from heli_robustness.batch import BatchError, FaultGroup, make_fault_set, simulate_batch
from heli_robustness.perturb import draw_plants
from heli_sim_node.defaults import sim_defaults
from heli_smc_controller.core import build_core, controller_defaults
from heli_smc_controller.laws import LAWS, ReachingLaw
from heli_smc_controller.reference import ExternalReference

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(compiled.numba is None, reason='numba is not installed')

B = 12


FAULTS = {
    'none': [],
    'sensor_additive': [_f('sensor', 'additive', [0.2, 0.1])],
    'sensor_multiplicative': [_f('sensor', 'multiplicative', [0.3, 0.2], duration=1.5)],
    'sensor_drift': [_f('sensor', 'drift', [0.05, -0.1])],
    'sensor_frozen_then_bias': [
        _f('sensor', 'frozen', [1, 0]),
        _f('sensor', 'additive', [0.1, 0.1], 1.5),
    ],
    'actuator_additive': [_f('actuator', 'additive', [0.2, 0.1])],
    'actuator_multiplicative': [_f('actuator', 'multiplicative', [0.6, 0.3])],
    'actuator_stuck_and_loss': [
        _f('actuator', 'multiplicative', [0.2, 0.2], 0.5),
        _f('actuator', 'stuck', [0, 1], 1.0, 1.0),
    ],
    'component_both': [
        _f('component', 'additive', [0.05, -0.02]),
        _f('component', 'multiplicative', [0.5, 0.9], 1.5),
    ],
}


@pytest.fixture(scope='module')
def setup():
    nominal = plant_params(sim_defaults())
    plants, _ = draw_plants(nominal, B, 0.2, 11, PERTURBED)
    return nominal, plants, np.stack([plants.b_p, plants.b_y], -1)


def _groups(faults, plants_damping, split=True, magnitudes=None):
    """Half the batch with ``faults``, the rest fault-free (or all of it)."""
    if not faults:
        return []
    n = B // 2 if split else B
    fs = make_fault_set(faults, n, [24, 15], plants_damping[:n], magnitudes)
    return [FaultGroup('x', slice(0, n), fs)]


def _run(setup, core, faults=(), loop='numpy', t_end=3.0, **kw):
    _, plants, damp = setup
    groups = kw.pop('groups', None)
    if groups is None:
        groups = _groups(list(faults), damp)
    return simulate_batch(
        plants,
        core,
        t_end=t_end,
        rate_hz=200.0,
        substeps=2,
        counts_per_rev=kw.pop('counts', COUNTS),
        groups=groups,
        size=B,
        loop=loop,
        **kw,
    )


def _compare(a, c):
    """Every field within 1e-9 (NaN where NaN), and the number of fields not bit for bit."""
    differ = []
    for name in a._fields:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(c, name))
        assert x.shape == y.shape, name
        assert np.array_equal(np.isnan(x), np.isnan(y)) if x.dtype.kind == 'f' else True, name
        np.testing.assert_allclose(
            y.astype(float), x.astype(float), rtol=0, atol=1e-9, equal_nan=True, err_msg=name
        )
        if not np.array_equal(x, y, equal_nan=True):
            differ.append(name)
    return differ


@pytest.mark.parametrize('law', LAWS)
@pytest.mark.parametrize('fault', sorted(FAULTS))
def test_every_law_and_fault(setup, law, fault):
    values = dict(controller_defaults(), **{'differentiator.order': 1})  # bit for bit: no pow
    a = _run(setup, build_core(values, law=law), FAULTS[fault], 'numpy')
    c = _run(setup, build_core(values, law=law), FAULTS[fault], 'compiled')
    assert _compare(a, c) == []
    assert np.ptp(a.theta[:, :, 0]) > 0.1  # the loop did move the helicopter


@pytest.mark.parametrize(
    'diff',
    [
        {'differentiator.type': 'levant', 'differentiator.order': 1},
        {'differentiator.type': 'levant', 'differentiator.order': 2, 'differentiator.substeps': 3},
        {'differentiator.type': 'filtered_difference'},
    ],
    ids=['levant1', 'levant2x3', 'filtered'],
)
def test_differentiators_prefilter_and_exact_angles(setup, diff):
    values = dict(controller_defaults(), **diff)
    values['reference.prefilter_omega'] = [4.0, 0.0]
    for counts in (COUNTS, None):
        cores = [build_core(values, law='super_twisting') for _ in range(2)]
        a = _run(setup, cores[0], FAULTS['sensor_drift'], 'numpy', counts=counts)
        c = _run(setup, cores[1], FAULTS['sensor_drift'], 'compiled', counts=counts)
        differ = _compare(a, c)  # within 1e-9
        if values.get('differentiator.order') != 2:
            assert differ == []


def test_per_run_magnitudes_delays_and_start_state(setup):
    values = controller_defaults()
    _, plants, damp = setup
    mags = np.linspace(0.0, 0.8, B)[:, None] * [1.0, 0.5]
    delay = np.arange(B) % 4
    x0 = np.array([0.3, -0.2, 0.5, 0.0])
    out = []
    for loop in ('numpy', 'compiled'):
        fs = make_fault_set(FAULTS['actuator_multiplicative'], B, [24, 15], damp, mags)
        groups = [FaultGroup('sweep', slice(0, B), fs)]
        core = build_core(values, law='paper_super_twisting')
        out.append(_run(setup, core, loop=loop, groups=groups, delay=delay, x0=x0))
    assert _compare(*out) == []
    assert out[0].saturated.sum() > 0  # the delays make some runs saturate


def test_a_diverging_run_is_flagged_alike(setup):
    values = controller_defaults()
    x0 = np.zeros((B, 4))
    x0[3, 2] = 1e300  # run 3 starts at an absurd pitch rate: its state overflows
    with np.errstate(all='ignore'):
        a = _run(setup, build_core(values, law='reaching_law'), loop='numpy', x0=x0, t_end=0.5)
    c = _run(setup, build_core(values, law='reaching_law'), loop='compiled', x0=x0, t_end=0.5)
    assert a.diverged.tolist() == [i == 3 for i in range(B)]
    assert _compare(a, c) == []


def test_the_forked_split_equals_one_process(setup):
    values = controller_defaults()
    _, plants, damp = setup
    big = 130  # two parts of 65 rows (MIN_ROWS_PER_JOB = 64)
    plants2, _ = draw_plants(plant_params(sim_defaults()), big, 0.2, 5, PERTURBED)
    d2 = np.stack([plants2.b_p, plants2.b_y], -1)
    res = []
    for loop, jobs in (('numpy', 1), ('compiled', 1), ('compiled', 2)):
        fs = make_fault_set(FAULTS['sensor_frozen_then_bias'], 100, [24, 15], d2[:100])
        res.append(
            simulate_batch(
                plants2,
                build_core(values),
                t_end=2.0,
                rate_hz=200.0,
                substeps=2,
                counts_per_rev=COUNTS,
                groups=[FaultGroup('x', slice(20, 120), fs)],
                size=big,
                jobs=jobs,
                loop=loop,
            )
        )
    assert _compare(res[0], res[1]) == []
    assert _compare(res[1], res[2]) == []


def test_held_values_carry_over_like_the_numpy_loop(setup):
    """A fault set used twice keeps the frozen value of its first run in both loops."""
    values = controller_defaults()
    _, plants, damp = setup
    out = {}
    for loop in ('numpy', 'compiled'):
        groups = _groups(FAULTS['sensor_frozen_then_bias'], damp, split=False)
        first = _run(setup, build_core(values), loop=loop, groups=groups)
        second = _run(setup, build_core(values), loop=loop, groups=groups, t_end=2.0)
        out[loop] = (first, second, groups[0].faults.faults[0]._held.copy())
    assert _compare(out['numpy'][0], out['compiled'][0]) == []
    assert _compare(out['numpy'][1], out['compiled'][1]) == []
    np.testing.assert_array_equal(out['numpy'][2], out['compiled'][2])


def test_what_is_not_compiled_falls_back_or_is_refused(setup, monkeypatch):
    values = controller_defaults()

    class MyLaw(ReachingLaw):  # a user's law: only the NumPy loop knows it
        pass

    core = build_core(values, law='reaching_law')
    core.law = MyLaw(core.nominal, [8, 6], [10, 5])
    assert 'MyLaw' in compiled.supported(core, [])
    a = _run(setup, core, loop='auto')
    b = _run(setup, core, loop='numpy')
    assert _compare(a, b) == []
    with pytest.raises(BatchError, match='compiled loop cannot run this batch: law MyLaw'):
        _run(setup, core, loop='compiled')
    odd = build_core(values, law='reaching_law')
    odd.law = ReachingLaw(odd.nominal, [8, 6], np.full((B + 1, 2), 10.0))  # gains of 13 runs
    assert 'do not fit a batch of 12' in compiled.supported(odd, [], B)
    ext = build_core(values, law='reaching_law', reference=ExternalReference([0.5, 1.0]))
    assert 'time-only' in compiled.supported(ext, [])
    monkeypatch.setenv(compiled.LOOP_ENV, 'numpy')
    assert compiled.supported(build_core(values), []) == f'{compiled.LOOP_ENV}=numpy'
    with pytest.raises(BatchError, match='loop must be one of auto, numpy, compiled'):
        _run(setup, build_core(values), loop='fast')


@pytest.mark.parametrize('law', ['super_twisting', 'reaching_law', 'pid'])
def test_runs_sharing_a_plant_start_from_the_first_ones_state_bit_for_bit(setup, law):
    """The studies' layout: the same plants under every fault (fault-free first), each copy also
    with the command 2 samples late. Runs with the same inputs are the same loop until their
    faults start; the compiled loop then continues the later ones from the first one's saved
    state (``compiled.prefix_plan``), and must still give what the NumPy loop gives."""
    _, plants, damp = setup
    n = 3  # plants per group
    names = ['none', 'sensor_frozen_then_bias', 'actuator_stuck_and_loss', 'component_both']
    tiled = HeliParams(
        **{
            k: (np.tile(v[:n], 2 * len(names)) if np.ndim(v) else v)
            for k, v in plants.as_dict().items()
        }
    )
    delay = np.repeat([0, 2], len(names) * n)

    def groups():
        return [
            FaultGroup(
                f'{f}@{d}',
                slice((d * len(names) + i) * n, (d * len(names) + i + 1) * n),
                make_fault_set(FAULTS[f], n, [24, 15], damp[:n]),
            )
            for d in range(2)
            for i, f in enumerate(names)
            if FAULTS[f]
        ]

    values = dict(controller_defaults(), **{'differentiator.order': 1})
    out = [
        simulate_batch(
            tiled,
            build_core(values, law=law),
            t_end=3.0,
            rate_hz=200.0,
            substeps=2,
            counts_per_rev=COUNTS,
            groups=groups(),
            size=2 * len(names) * n,
            delay=delay,
            loop=loop,
        )
        for loop in ('numpy', 'compiled')
    ]
    assert _compare(*out) == []
    # and the compiled loop did share: every faulted run continues a fault-free one's state
    # from its first fault's start (0.5 s: the stuck-and-loss pair starts there)
    t = np.arange(600) * 0.005
    fl = [g.rows for g in groups() for _ in g.faults.faults]
    starts = [f.spec.start for g in groups() for f in g.faults.faults]
    cols = (np.stack([tiled.k_pp, tiled.j_eq_p], -1), delay)
    src, kfork, ksave = compiled.prefix_plan(
        cols, np.array(starts), np.array([r.start for r in fl]), np.array([r.stop for r in fl]), t
    )
    b = np.arange(2 * len(names) * n)
    first_of = (b // (len(names) * n)) * len(names) * n + b % n  # the fault-free copy
    assert src[b >= 0].tolist() == np.where(b == first_of, -1, first_of).tolist()
    assert set(kfork[src >= 0].tolist()) == {100} and set(ksave[src < 0].tolist()) == {100}


# -- the compiled loop's cache between processes -------------------------------------------------
def test_cache_folder_follows_every_kernel_source_and_keeps_five(tmp_path, monkeypatch):
    import types

    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / 'cache'))
    kernel_src = tmp_path / 'kernels.py'
    kernel_src.write_text('def f_scalar(x):\n    return x\n')
    fake = types.SimpleNamespace(__file__=str(kernel_src))
    monkeypatch.setattr(compiled, 'KERNEL_MODULES', (*compiled.KERNEL_MODULES, fake))
    first = compiled.cache_dir()
    assert first is not None and first.parent == tmp_path / 'cache' and first.is_dir()
    assert compiled.cache_dir() == first  # the same sources: the same folder
    kernel_src.write_text('def f_scalar(x):\n    return 2 * x\n')  # an edited kernel
    second = compiled.cache_dir()
    assert second != first
    for i in range(6):
        kernel_src.write_text(f'def f_scalar(x):\n    return {i + 3} * x\n')
        compiled.cache_dir()
    assert len(list((tmp_path / 'cache').iterdir())) == 5
    monkeypatch.setenv(compiled.CACHE_ENV, 'off')
    assert compiled.cache_dir() is None


def test_a_second_process_loads_the_compiled_loop_and_gets_the_same_arrays(tmp_path):
    """The machine code loaded from the cache is the code compiled: the same arrays."""
    import subprocess
    import sys

    code = (
        'import numpy as np, sys\n'
        'from heli_robustness.inputs import load_config, load_setup\n'
        'from heli_robustness.montecarlo import run_montecarlo\n'
        "cfg = load_config(); cfg.update({'study.runs': 2, 'study.duration': 0.3,\n"
        "  'study.laws': ['super_twisting'], 'study.faults': ['none', 'actuator_additive'],\n"
        "  'criterion.window_start': 0.1})\n"
        "r = run_montecarlo(load_setup('config/scenarios/paper.yaml'), cfg)\n"
        "np.savez(sys.argv[1], **{f'{f}_{k}': v for f, d in r['runs']['super_twisting'].items()"
        ' for k, v in d.items()})\n'
    )
    env = dict(os.environ, HELI_NUMBA_CACHE=str(tmp_path / 'cache'))
    outs = []
    for i in range(2):  # the first compiles and saves, the second loads
        out = tmp_path / f'r{i}.npz'
        subprocess.run([sys.executable, '-c', code, str(out)], env=env, check=True, cwd=ROOT)
        outs.append(np.load(out))
    assert any((tmp_path / 'cache').rglob('*.nbc'))
    assert set(outs[0].files) == set(outs[1].files)
    for k in outs[0].files:
        np.testing.assert_array_equal(outs[0][k], outs[1][k], err_msg=k)
