"""The "Equal tuning effort" section of heli_experiment's ``report.md``: the paper's claims with
every law tuned.

Applies to the cases tagged ``gains: tuned`` (``config/scenarios/paper_tuned.yaml``, written by
``heli_tune``: the paper's cases with each law at its ``config/gains/<law>.yaml``). From their
metrics.json (SPEC 8): Table 2's cells won at the tuned gains and a verdict per claim of the paper:

(a) both SMC laws tolerate all six faults: a fault is tolerated when the mean |e| after the fault
    (``*_post_fault`` IAE over the post-fault time) is below ``bound`` on both axes, on the true
    angle (the measured one for sensor faults, SPEC 7.4);
(b) super-twisting chatters less than the reaching law: total variation V_p + V_y lower under
    every fault (fault-free included);
(c) super-twisting tracks better: ISE θ + ψ (true angles, whole run) lower under every fault.

(b) and (c) are judged for the paper's eq 30 (``paper_super_twisting``) and Levant's
(``super_twisting``); "holds only if" names the one it holds for. Pure Python.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

__all__ = ['equal_effort_rows', 'tolerated', 'pair_verdict', 'PAPER_SMC', 'SUPER_TWISTING']

#: The paper's two sliding-mode laws (section 3).
PAPER_SMC = ('reaching_law', 'paper_super_twisting')
#: The two laws "super-twisting" may name: the paper's eq 30 and Levant's (SPEC 5, 7.2); the
#: claims (b), (c) are judged for each (here and in heli_tune's Monte-Carlo verdicts).
SUPER_TWISTING = ('paper_super_twisting', 'super_twisting')

#: Relative difference below which a pair of nominal cells is marked ``≈`` in the numbers: one
#: deterministic run each, so such a difference is real for the nominal plant but far inside
#: the spread over other plants (heli_tune's Monte-Carlo verdicts give the intervals).
CLOSE = 0.01


def tolerated(case, m: Mapping[str, Any], bound: float) -> bool | None:
    """Mean |e| after the fault below ``bound`` (rad) on both axes;
    None without post-fault data."""
    if not case.faults:
        return None
    kind = 'measured_post_fault' if case.faults[0]['target'] == 'sensor' else 'truth_post_fault'
    span = float(m['samples']) * float(m['dt']) - float(case.faults[0]['start'])
    try:
        iae = [m['axes'][a][kind]['IAE'] for a in ('pitch', 'yaw')]
    except (KeyError, TypeError):
        return None
    return span > 0 and all(v is not None and v / span < bound for v in iae)


def _sum(m: Mapping[str, Any] | None, get) -> float | None:
    try:
        vals = [get(m, a) for a in ('pitch', 'yaw')]
    except (KeyError, TypeError):
        return None
    return None if None in vals else float(sum(vals))


def _lower_everywhere(by: Mapping[tuple[str, str], Any], faults: Sequence[str], get):
    """(law -> lower than the reaching law under every fault, None when a case is missing;
    the numbers)."""
    judged, parts = {}, []
    for law in SUPER_TWISTING:
        pairs = [
            (f, _sum(by.get((f, law)), get), _sum(by.get((f, 'reaching_law')), get))
            for f in faults
        ]
        pairs = [(f, a, b) for f, a, b in pairs if a is not None and b is not None]
        if not pairs:
            continue
        lower = [f for f, a, b in pairs if a < b]
        parts.append(
            f'{law} lower under {len(lower)}/{len(pairs)} faults ('
            + ', '.join(
                f'{f} {a:.4g} vs {b:.4g}' + (' ≈' if abs(a - b) < CLOSE * abs(b) else '')
                for f, a, b in pairs
            )
            + ')'
            + ('' if len(pairs) == len(faults) else f' [{len(faults) - len(pairs)} cases missing]')
        )
        judged[law] = len(lower) == len(faults) if len(pairs) == len(faults) else None
    return judged, parts


def pair_verdict(ok: Mapping[str, bool | None]) -> str:
    """Claim (a) for the pair (reaching law, super-twisting): the paper's eq 30, else Levant's.

    Args:
        ok: law -> it tolerates every fault (None or absent: not judged, cases missing).
    """
    rl, pst, st = (ok.get(k) for k in ('reaching_law', 'paper_super_twisting', 'super_twisting'))
    if rl is None or (pst is None and st is None):
        return 'not judged (cases missing)'
    if rl is False:
        return 'does not hold (the reaching law fails)'
    if pst:
        return 'holds'
    if st:
        return (
            'holds only if "super-twisting" is Levant\'s algorithm (super_twisting), not eq 30'
            if pst is False
            else "holds with Levant's super_twisting (eq 30 not judged)"
        )
    return 'does not hold'


def _verdict(judged: Mapping[str, bool | None]) -> str:
    known = {l: v for l, v in judged.items() if v is not None}
    if not known:
        return 'not judged (cases missing)'
    holds = [l for l, v in known.items() if v]
    if len(holds) == len(SUPER_TWISTING):
        return 'holds'
    if holds:
        return f'holds only if "super-twisting" is {holds[0]}'
    return 'does not hold'


def equal_effort_rows(
    cases, metrics: Mapping[str, Mapping[str, Any]], wins: Mapping[str, int], bound: float = 0.1
) -> list[str]:
    """Markdown of the section (empty when no case is tagged ``gains: tuned``).

    Args:
        cases: the scenario's cases; metrics: case name -> metrics.json;
        wins: law -> Table 2 cells won (the report's count over these cases);
        bound: rad, the tracking bound of (a) (heli_robustness's ``criterion.bound``).
    """
    planned = [
        c for c in cases if c.tags.get('gains') == 'tuned' and not c.name.startswith('moving__')
    ]
    tuned = [c for c in planned if c.name in metrics]
    if not tuned:
        return []
    by = {(c.fault, c.law): metrics[c.name] for c in tuned}
    faults = list(
        dict.fromkeys(c.fault for c in planned)
    )  # every fault of the scenario, run or not
    fault6 = [f for f in faults if f != 'none']
    ok = {
        (c.fault, c.law): tolerated(c, metrics[c.name], bound) for c in tuned if c.fault != 'none'
    }
    rows = []
    laws = [l for l in (*PAPER_SMC, 'super_twisting') if any(k[1] == l for k in ok)]
    failed = {l: [f for f in fault6 if ok.get((f, l)) is False] for l in laws}
    complete = {l: all(ok.get((f, l)) is not None for f in fault6) for l in laws}
    nums = '; '.join(
        f'{l}: '
        + (
            f'fails {", ".join(failed[l])}'
            if failed[l]
            else ('all tolerated' if complete[l] else 'none failed so far')
        )
        + ('' if complete[l] else ' [cases missing]')
        for l in laws
    )
    verdict = pair_verdict(
        {l: (False if failed[l] else (True if complete[l] else None)) for l in laws}
    )
    rows.append(
        '| (a) both SMC laws tolerate all six faults (mean \\|e\\| after the fault '
        f'< {bound:g} rad) '
        f'| **{verdict}** | {nums} |'
    )
    for claim, get in (
        (
            '(b) super-twisting chatters less (TV V_p + V_y, V)',
            lambda m, a: m['control'][a]['total_variation'],
        ),
        (
            '(c) super-twisting tracks better (ISE θ + ψ, true angles, rad²·s)',
            lambda m, a: m['axes'][a]['truth']['ISE'],
        ),
    ):
        judged, parts = _lower_everywhere(by, faults, get)
        rows.append(f'| {claim} | **{_verdict(judged)}** | {"; ".join(parts)} |')
    return [
        '## Equal tuning effort',
        '',
        'Every law at its `heli_tune` gains (`config/gains/<law>.yaml`: one seeded search per law '
        'over the same envelope of perturbed plants and faults, `runs/tune/report.md`). Table 2 '
        'cells won at these gains: '
        + ', '.join(f'`{l}` {n}' for l, n in sorted(wins.items(), key=lambda kv: -kv[1]))
        + '.',
        '',
        '| claim of the paper | verdict | numbers |',
        '|---|---|---|',
        *rows,
        '',
        'Each cell is one deterministic run on the nominal plant (the same bits on every rerun), '
        'so every difference above is real for that plant, these gains and that fault, and '
        'none says anything about another plant: a difference in the fourth digit (marked ≈, '
        f'below {100 * CLOSE:g} %) is far inside the spread of the same metric over the '
        'perturbed plants. The verdicts with their uncertainty, paired over 400 plants, are '
        "`heli_tune`'s (`runs/tune/report.md`, section \"The paper's claims at equal tuning "
        'effort", and its sensitivity table).',
        '',
    ]
