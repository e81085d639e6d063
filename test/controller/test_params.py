"""The controller's parameters without DDS (pure heli_smc_controller.params): the cross-parameter
check and what a live change rebuilds. The node's part (the set_parameters service accepting or
refusing, the law in /heli/controller_state) is test_controller_node.py's."""

from __future__ import annotations

import numpy as np
import pytest

from heli_smc_controller.core import build_core, controller_defaults
from heli_smc_controller.fdi_mode import FdiMode
from heli_smc_controller.params import (
    CONTROLLER_SPECS,
    LAW_PREFIXES,
    MODEL_SPECS,
    check,
    gap,
    reconfigure,
    watchdog_period,
)
from heli_smc_controller.watch import MeasurementWatch


def _running(law='super_twisting', n=40):
    """A core (defaults) after ``n`` samples of a step: integral states are non-zero."""
    v = {**controller_defaults(), 'law': law}
    core = build_core(v)
    for k in range(n):
        core.update(k * 0.005, [0.01 * k, 0.02 * k])
    return v, core


def test_every_parameter_has_a_default_the_defaults_pass_and_the_names_are_unique():
    v = controller_defaults()
    names = [s.name for s in [*CONTROLLER_SPECS, *MODEL_SPECS]]
    assert len(names) == len(set(names))
    assert set(names) <= set(v)
    assert check(v) is None
    assert all(any(s.name.startswith(p) for s in CONTROLLER_SPECS) for p in LAW_PREFIXES)
    assert gap(v) == pytest.approx(v['control.period'] * v['stale.periods'])
    assert watchdog_period(v) == pytest.approx(gap(v) / 10)
    assert watchdog_period({'control.period': 0.01, 'stale.periods': 2}) == 0.01


@pytest.mark.parametrize(
    'change,says',
    [
        ({'surface.c': [-1.0, 2.0]}, 'c'),  # the change test_controller_node.py refuses over DDS
        ({'surface.c': [1.0, 2.0, 3.0]}, 'c'),
        ({'pid.kp': [1.0]}, 'kp'),  # not the running law: refused, so switching to it never fails
        ({'boundary_layer.phi': [0.0, 0.1]}, 'phi'),
        ({'differentiator.cutoff': [0.0, 1.0]}, 'cutoff must be 2 finite values > 0'),
        ({'differentiator.type': 'levant', 'differentiator.lipschitz': [-1.0, 1.0]}, 'lipschitz'),
        ({'reference.initial': [0.0]}, 'reference.initial must be 2 finite values'),
        ({'reference.prefilter_omega': [-1.0, 0.0]}, 'prefilter_omega must be >= 0'),
        ({'model.j_eq_p': -1.0}, 'j_eq_p'),
    ],
)
def test_a_change_that_would_not_build_is_refused_with_its_reason(change, says):
    v = controller_defaults()
    reason = check({**v, **change})
    assert reason is not None and says in reason, reason


def test_a_law_change_resets_the_law_states_and_says_so():
    v, core = _running('super_twisting')
    assert np.any(core.law.state()['z'] != 0)
    done = reconfigure(core, {**v, 'law': 'pid'}, {'law'})
    assert core.law_name == 'pid' and done.log == ['law -> pid (law states reset)']
    assert not done.retime
    assert np.all(core.law.state()['integral'] == 0)
    done = reconfigure(core, {**v, 'law': 'super_twisting'}, {'law'})
    assert np.all(core.law.state()['z'] == 0)
    # setting law to the running one resets too (different laws share no state anyway)
    v, core = _running('super_twisting')
    done = reconfigure(core, v, {'law'})
    assert done.log == ['law -> super_twisting (law states reset)']
    assert np.all(core.law.state()['z'] == 0)


def test_a_gain_change_of_the_running_law_keeps_its_integral_state():
    v, core = _running('super_twisting')
    before, law_before = core.law.state()['z'], core.law
    v = {**v, 'super_twisting.k1': [2.0, 2.0]}
    done = reconfigure(core, v, {'super_twisting.k1'})
    assert done.log == [] and not done.retime
    assert core.law is not law_before and np.all(core.law.k1 == 2.0)
    np.testing.assert_array_equal(core.law.state()['z'], before)
    assert core.last_t is not None  # the differentiator goes on: no re-initialisation
    assert not core.update(40 * 0.005, [0.4, 0.8]).reinitialised


def test_a_model_change_rebuilds_nominal_law_and_the_fdi_damping_base_keeping_the_state():
    v, core = _running('super_twisting')
    fdi = FdiMode('active', core.nominal)
    z = core.law.state()['z']
    v = {**v, 'model.b_p': 1.5}
    reconfigure(core, v, {'model.b_p'}, fdi=fdi)
    assert core.nominal.b_p == 1.5 and core.law.nominal.b_p == 1.5
    assert fdi.b_nom[0] == 1.5 and fdi.damping[0] == 1.5
    np.testing.assert_array_equal(core.law.state()['z'], z)


def test_a_differentiator_change_re_initialises_at_the_next_sample():
    v, core = _running('super_twisting')
    old = core.differentiator
    v = {**v, 'differentiator.substeps': 3}
    reconfigure(core, v, {'differentiator.substeps'})
    assert core.differentiator is not old and core.last_t is None
    out = core.update(40 * 0.005, [0.4, 0.8])
    assert out.reinitialised and out.y_dot.tolist() == [0.0, 0.0]


def test_a_reference_change_applies_from_the_next_sample():
    v, core = _running('super_twisting')
    v = {**v, 'reference.amplitude': [0.5, 0.25]}
    reconfigure(core, v, {'reference.amplitude'})
    out = core.update(40 * 0.005, [0.4, 0.8])
    assert out.r_set.tolist() == [0.5, 0.25] and not out.reinitialised  # was [1, 2]


def test_a_period_or_stale_change_moves_the_gap_and_the_watch_and_renews_the_watchdog():
    v, core = _running('super_twisting')
    watch = MeasurementWatch(v['control.period'], core.gap)
    v = {**v, 'stale.periods': 10, 'control.period': 0.01}
    done = reconfigure(core, v, {'stale.periods', 'control.period'}, watch=watch)
    assert done.retime and core.gap == pytest.approx(0.1)
    assert watch.gap_s == core.gap and watch.period_s == 0.01
    assert watchdog_period(v) == pytest.approx(0.01)
    # the core's new gap: 0.2 s after the last sample is a gap now
    assert core.update(39 * 0.005 + 0.2, [0.4, 0.8]).reinitialised
