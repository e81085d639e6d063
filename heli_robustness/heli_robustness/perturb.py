"""The perturbed plants of a Monte-Carlo study: parameters drawn within ±p % of nominal
(pure NumPy).

Each perturbed field ``q`` of :class:`heli_model.model.HeliParams` becomes an array of shape
``(n,)``, ``q_i = q_nom · (1 + δ_i)``, ``δ_i ~ U(−p, p)`` independent per field and run, drawn
from ``numpy.random.default_rng(seed)`` in the order of ``names`` (so a seed fixes the plants,
whatever the laws and faults: every law and fault of a study meets the same plants).
"""

from __future__ import annotations

from dataclasses import fields
from typing import Sequence

import numpy as np

from heli_model.model import HeliParams

__all__ = ['draw_plants', 'FIELDS']

#: Every HeliParams field name.
FIELDS = tuple(f.name for f in fields(HeliParams))


def draw_plants(
    nominal: HeliParams, n: int, spread: float, seed: int, names: Sequence[str]
) -> tuple[HeliParams, np.ndarray]:
    """``n`` plants with ``names`` drawn uniformly in ``nominal · [1 − spread, 1 + spread]``.

    Args:
        nominal: nominal parameters (scalars).
        n: number of plants, >= 1.
        spread: p, the relative half-width, 0 <= p < 1 (0.2 = ±20 %).
        seed: seed of ``numpy.random.default_rng``.
        names: HeliParams fields to perturb; the others stay nominal (scalars).

    Returns:
        (params with the perturbed fields of shape (n,), factors of shape (n, len(names))).

    Raises:
        ValueError: unknown name, n < 1, spread outside [0, 1), or a drawn plant that
            :meth:`HeliParams.validate` refuses.
    """
    unknown = [k for k in names if k not in FIELDS]
    if unknown:
        raise ValueError(f'unknown plant parameters {unknown} (known: {", ".join(FIELDS)})')
    if len(set(names)) != len(names):
        raise ValueError(f'perturbed parameters listed twice: {list(names)}')
    if int(n) < 1:
        raise ValueError(f'runs must be >= 1, got {n}')
    if not (0.0 <= float(spread) < 1.0):
        raise ValueError(f'spread must satisfy 0 <= spread < 1, got {spread}')
    rng = np.random.default_rng(int(seed))
    factors = 1.0 + rng.uniform(-float(spread), float(spread), size=(int(n), len(names)))
    values = nominal.as_dict()
    for j, k in enumerate(names):
        values[k] = float(values[k]) * factors[:, j]
    params = HeliParams(**values)
    params.validate()
    return params, factors
