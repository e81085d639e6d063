"""The arrays of one bag, as the scorer reads them (pure: NumPy only).

Arrays are ``[pitch, yaw]`` on the last axis; stamps are integer nanoseconds (header stamps),
sorted (messages with equal stamps stay in bag order).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ['Series', 'RunData']


@dataclass
class Series:
    """One topic as arrays: ``t`` (n,) int64 header stamps in ns; ``fields`` name -> (n, 2)."""

    t: np.ndarray
    fields: dict[str, np.ndarray]
    law: str = ''

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass
class RunData:
    """The arrays of one bag.

    ``series``: role -> Series (the roles of :data:`heli_score.bagio.TOPICS`).
    """

    path: Path
    series: dict[str, Series] = field(default_factory=dict)
    faults: list[dict] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    fdi: list = field(default_factory=list)  # /heli/fdi_state FdiState messages, by stamp
