"""JSON-ready copies of nested results (NumPy scalars and arrays, non-finite floats). No rclpy."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ['json_safe']


def json_safe(obj: Any, inf_as_text: bool = False) -> Any:
    """A copy of ``obj`` that ``json.dumps(..., allow_nan=False)`` accepts.

    Mappings get string keys, tuples and arrays become lists, NumPy scalars Python scalars;
    NaN becomes None (JSON null, "undefined" as in ``step_info``), and so does ±inf unless
    ``inf_as_text`` gives ``'inf'`` / ``'-inf'`` (e.g. an unbounded tolerance).
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v, inf_as_text) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v, inf_as_text) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist(), inf_as_text)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isfinite(f):
            return f
        if math.isnan(f) or not inf_as_text:
            return None
        return 'inf' if f > 0 else '-inf'
    return obj
