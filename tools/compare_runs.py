#!/usr/bin/env python3
"""Compare the metrics.json of two heli_experiment output folders, case by case.

Prints one line per case that differs (and which top-level keys) and a summary; exit 0 when every
case of A is in B with the same metrics, 1 otherwise, 2 on bad arguments. Two things are not
compared by default because they are not results: ``bag`` (the path of the run's own bag) and
the message count of ``/heli/fault_state`` under ``topics`` (latched and published on change:
how many of its states the recorder sees depends on when it subscribed; test_stall.py). Used to
show that a refactoring leaves ``make paper`` unchanged (docs/paper_run/compare.md):

    python tools/compare_runs.py runs/paper_before runs/paper
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

IGNORED_TOPICS = ('/heli/fault_state',)


def comparable(path: Path, strict: bool = False) -> dict:
    """metrics.json of a case without what is not a result (unless ``strict``)."""
    m = json.loads(path.read_text())
    if not strict:
        m.pop('bag', None)
        for topic in IGNORED_TOPICS:
            m.get('topics', {}).pop(topic, None)
    return m


def compare(a: Path, b: Path, strict: bool = False) -> tuple[list[str], dict[str, list[str]]]:
    """(cases equal, {case: differing keys or ['missing in B']}) over the cases of ``a``."""
    same, diff = [], {}
    for path in sorted(a.glob('*/metrics.json')):
        name = path.parent.name
        other = b / name / 'metrics.json'
        if not other.is_file():
            diff[name] = ['missing in B']
            continue
        x, y = comparable(path, strict), comparable(other, strict)
        if x == y:
            same.append(name)
        else:
            diff[name] = sorted(k for k in set(x) | set(y) if x.get(k) != y.get(k))
    return same, diff


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('a', type=Path, help='first output folder (e.g. runs/paper_before)')
    parser.add_argument('b', type=Path, help='second output folder')
    parser.add_argument('--strict', action='store_true', help='compare every key, bag included')
    args = parser.parse_args(argv)
    for d in (args.a, args.b):
        if not d.is_dir():
            parser.error(f'{d} is not a folder')
    same, diff = compare(args.a, args.b, args.strict)
    if not same and not diff:
        parser.error(f'no */metrics.json under {args.a}')
    for name, keys in diff.items():
        print(f'differs: {name}: {", ".join(keys)}')
    print(f'{len(same)}/{len(same) + len(diff)} cases with the same metrics.json')
    return 0 if not diff else 1


if __name__ == '__main__':
    sys.exit(main())
