"""Tables of many metrics dicts (SPEC 8 form): Markdown and CSV, one row per case and axis."""

from __future__ import annotations

import csv
import io
from typing import Iterable, Sequence

__all__ = ['COLUMNS', 'rows', 'markdown_table', 'csv_table']

_ERR = ('ISE', 'IAE', 'ITSE', 'ITAE')
_STEP = ('rise_time', 'settling_time', 'overshoot', 'steady_state_error')
_CTRL = ('total_variation', 'hf_share', 'saturated_fraction')


def COLUMNS(convention: str = 'seconds') -> list[str]:  # noqa: N802 - a column list "constant"
    """Column names of the tables for ``convention`` ('seconds' or 'samples')."""
    suffix = '' if convention == 'seconds' else '_samples'
    return (
        ['case', 'law', 'fault', 'axis']
        + [f'truth{suffix}.{k}' for k in _ERR]
        + [f'measured{suffix}.{k}' for k in _ERR]
        + [f'truth{suffix}_post_fault.{k}' for k in ('ISE', 'IAE')]
        + [f'step.{k}' for k in _STEP]
        + [f'control.{k}' for k in _CTRL]
    )


def _fault_label(fault: dict) -> str:
    if not fault:
        return 'none'
    mag = ','.join(f'{m:g}' for m in fault.get('magnitude', []))
    return (
        f'{fault.get("target", "?")}/{fault.get("model", "?")}[{mag}]@{fault.get("start", 0):g}s'
    )


def rows(results: Iterable[dict], convention: str = 'seconds') -> list[dict]:
    """Flatten metrics dicts into table rows (dict per case and axis, keys :func:`COLUMNS`)."""
    out = []
    for res in results:
        for axis, entry in res['axes'].items():
            row = {
                'case': res.get('case', ''),
                'law': res.get('law', ''),
                'fault': _fault_label(res.get('fault') or {}),
                'axis': axis,
            }
            for col in COLUMNS(convention)[4:]:
                group, key = col.rsplit('.', 1)
                src = res['control'][axis] if group == 'control' else entry.get(group) or {}
                row[col] = src.get(key)
            out.append(row)
    return out


def _fmt(v) -> str:
    if v is None:
        return '—'
    if isinstance(v, float):
        return f'{v:.4g}'
    return str(v)


def markdown_table(results: Sequence[dict], convention: str = 'seconds') -> str:
    """A GitHub Markdown table; undefined values print as an em dash."""
    cols = COLUMNS(convention)
    lines = ['| ' + ' | '.join(cols) + ' |', '|' + '---|' * len(cols)]
    for row in rows(results, convention):
        lines.append('| ' + ' | '.join(_fmt(row[c]) for c in cols) + ' |')
    return '\n'.join(lines) + '\n'


def csv_table(results: Sequence[dict], convention: str = 'seconds') -> str:
    """CSV text with a header row; undefined values are empty cells."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS(convention), lineterminator='\n')
    w.writeheader()
    for row in rows(results, convention):
        w.writerow({k: ('' if v is None else v) for k, v in row.items()})
    return buf.getvalue()
