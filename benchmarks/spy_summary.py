"""Summarise py-spy ``--format raw`` profiles (collapsed stacks): where each process spends time.

Usage: python benchmarks/spy_summary.py PROFILE.txt [...] [--top 12]

Prints per file the total samples and the top functions by self time and by inclusive time
(a function counted once per stack), as shares of the samples.
"""

from __future__ import annotations

import argparse
import collections
import re
from pathlib import Path


def _frame(f: str) -> str:
    # "func (path/file.py:123)" -> "func (file.py)"
    m = re.match(r'(.*?) \((.*?):\d+\)$', f.strip())
    if not m:
        return f.strip()
    return f'{m.group(1)} ({Path(m.group(2)).name})'


def summarise(path: Path, top: int) -> str:
    self_t: collections.Counter = collections.Counter()
    incl: collections.Counter = collections.Counter()
    total = 0
    for line in path.read_text(errors='replace').splitlines():
        stack, _, n = line.rpartition(' ')
        if not stack or not n.isdigit():
            continue
        n = int(n)
        frames = [_frame(f) for f in stack.split(';') if f.strip()]
        frames = [
            f for f in frames if not f.startswith('process ') and not f.startswith('thread ')
        ]
        if not frames:
            continue
        total += n
        self_t[frames[-1]] += n
        for f in set(frames):
            incl[f] += n
    lines = [f'## {path.stem}: {total} samples (non-idle)']
    lines.append(
        'self: ' + '; '.join(f'{f} {100 * c / total:.0f}%' for f, c in self_t.most_common(top))
    )
    lines.append(
        'inclusive: ' + '; '.join(f'{f} {100 * c / total:.0f}%' for f, c in incl.most_common(top))
    )
    return '\n'.join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('files', nargs='+', type=Path)
    ap.add_argument('--top', type=int, default=12)
    args = ap.parse_args()
    for f in args.files:
        if f.exists() and f.stat().st_size:
            print(summarise(f, args.top))
            print()


if __name__ == '__main__':
    main()
