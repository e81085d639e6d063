"""Results of the batched closed loop and of the single-run core stay what they were.

``data/batch_reference.json`` holds final states, last commands and metrics of small batches
(every law, two differentiators, a square reference, every batchable fault model, per-run
magnitudes, two faults at once) and of single runs through ``ControllerCore.update`` and
``Plant.step`` (the nodes' path), written by ``batch_reference.py`` with the code before the
Monte-Carlo speed-up (commit 2bc6c71). A faster implementation may evaluate in another order, so
the comparison allows 1e-12 relative (plus 1e-12 absolute for values near 0); anything beyond is
a change of the results. Pure (no rclpy).
"""

import json

import numpy as np
import pytest

from batch_reference import DATA, _summary, _variants, run_batch, run_single
from heli_smc_controller.core import controller_defaults

REF = json.loads(DATA.read_text())
VARIANTS = {name: (vals, law) for name, vals, law in _variants(controller_defaults())}


def _check(got: dict, want: dict, what: str) -> None:
    assert set(got) == set(want)
    for key, value in want.items():
        np.testing.assert_allclose(
            np.asarray(got[key], dtype=float),
            np.asarray(value, dtype=float),
            rtol=1e-12,
            atol=1e-12,
            err_msg=f'{what}: {key}',
        )


@pytest.mark.parametrize('name', sorted(REF['batch']))
def test_batch_results_unchanged(name):
    vals, law = VARIANTS[name]
    _check(_summary(run_batch(vals, law)), REF['batch'][name], f'batch {name}')


@pytest.mark.parametrize('name', sorted(REF['single']))
def test_single_run_results_unchanged(name):
    vals, law = VARIANTS[name]
    _check(run_single(vals, law), REF['single'][name], f'single {name}')
