"""heli_common.json_safe: what metrics.json, the FDI state and the robustness JSON rely on."""

import json
import math

import numpy as np

from heli_common.contract.jsonsafe import json_safe


def test_numpy_and_non_finite_values_become_strict_json():
    doc = {
        'a': np.float64(1.5),
        'b': [np.int64(3), np.bool_(True)],
        'c': np.array([[1.0, np.nan]]),
        'd': (math.inf, -math.inf),
        4: {'e': float('nan')},
    }
    out = json_safe(doc)
    assert out == {
        'a': 1.5,
        'b': [3, True],
        'c': [[1.0, None]],
        'd': [None, None],
        '4': {'e': None},
    }
    json.dumps(out, allow_nan=False)
    assert json_safe([math.inf, -math.inf, math.nan], inf_as_text=True) == ['inf', '-inf', None]
    assert type(json_safe(np.float32(2.0))) is float and type(json_safe(np.int32(2))) is int
