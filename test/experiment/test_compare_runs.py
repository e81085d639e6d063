"""tools/compare_runs.py: the before/after check of make paper (docs/paper_run/compare.md)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / 'tools' / 'compare_runs.py'


def _case(root: Path, name: str, ise: float, fault_states: int, bag: str) -> None:
    (root / name).mkdir(parents=True)
    metrics = {
        'case': name,
        'bag': bag,
        'axes': {'pitch': {'truth': {'ISE': ise}}},
        'topics': {'/heli/ground_truth': 601, '/heli/fault_state': fault_states},
    }
    (root / name / 'metrics.json').write_text(json.dumps(metrics, indent=2))


def _run(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(TOOL), *map(str, args)], capture_output=True, text=True
    )


def test_equal_runs_pass_and_a_changed_metric_or_missing_case_fails(tmp_path):
    a, b = tmp_path / 'a', tmp_path / 'b'
    _case(a, 'x', 0.25, 3, 'a/x/bag')
    _case(b, 'x', 0.25, 2, 'b/x/bag')  # other bag path and fault-state count: the same results
    _case(a, 'y', 1.0, 3, 'a/y/bag')
    _case(b, 'y', 1.0, 3, 'b/y/bag')
    run = _run(a, b)
    assert run.returncode == 0 and '2/2 cases with the same metrics.json' in run.stdout
    strict = _run(a, b, '--strict')
    assert strict.returncode == 1 and 'differs: x: bag, topics' in strict.stdout
    (b / 'y' / 'metrics.json').write_text(
        (b / 'y' / 'metrics.json').read_text().replace('1.0', '1.0000000000000002')
    )
    _case(a, 'z', 0.5, 3, 'a/z/bag')
    run = _run(a, b)
    assert run.returncode == 1
    assert 'differs: y: axes' in run.stdout and 'differs: z: missing in B' in run.stdout
    assert '1/3 cases' in run.stdout
    assert _run(a, tmp_path / 'nope').returncode == 2
