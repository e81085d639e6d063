"""Constants of the dashboard tests, in a module of their own: tests import from here, never
``from conftest import``, which names whichever conftest was imported last (the helpers they
share with other folders are in ``test/graphwatch.py``)."""

from __future__ import annotations

SETPOINT = (1.0, 2.0)
BAND = (0.02, 0.04)  # rad: 2 % of [1, 2]
