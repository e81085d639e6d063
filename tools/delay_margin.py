#!/usr/bin/env python3
"""Delay margin of each law's default gains on the pure closed loop (docs/gains.md).

For every law and a transport delay of d = 0, 1, 2, 3 (and more with --delays) sample periods,
the step of the paper ([0, 0] -> [1, 2] rad, encoders quantised, nominal plant) is simulated for
--duration s; the table gives the worst true |e| from --since s on, pitch / yaw in rad, and
whether it stays in the 2 % band ([0.02, 0.04] rad). Run after `source ./env.sh`:

    python tools/delay_margin.py [--delays 0 1 2 3 5 8 12] > table.md
"""

from __future__ import annotations

import argparse

import numpy as np

from heli_sim_node.defaults import sim_plant
from heli_smc_controller.closed_loop import simulate
from heli_smc_controller.core import build_core, controller_defaults
from heli_smc_controller.laws import LAWS

SETPOINT = np.array([1.0, 2.0])


def worst_error(law: str, delay: int, duration: float, since: float) -> np.ndarray:
    """Worst true |e| [pitch, yaw] from ``since`` on, rad."""
    values = controller_defaults()
    values['law'] = law
    plant, counts = sim_plant()  # heli_sim_node/config/sim.yaml, as the sim builds it
    res = simulate(plant, build_core(values), t_end=duration, counts_per_rev=counts, delay=delay)
    return np.abs(res.x[res.t >= since][:, :2] - SETPOINT).max(axis=0)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--delays', type=int, nargs='+', default=[0, 1, 2, 3])
    p.add_argument('--duration', type=float, default=20.0, help='s of plant time')
    p.add_argument('--since', type=float, default=5.0, help='s; the band applies from here on')
    args = p.parse_args()
    print('| law | ' + ' | '.join(f'd = {d} ({5 * d} ms)' for d in args.delays) + ' |')
    print('|---|' + '---|' * len(args.delays))
    for law in LAWS:
        cells = []
        for d in args.delays:
            e = worst_error(law, d, args.duration, args.since)
            ok = bool(np.all(e <= 0.02 * SETPOINT))
            cells.append(f'{e[0]:.4f} / {e[1]:.4f}' + ('' if ok else ' **out**'))
        print(f'| `{law}` | ' + ' | '.join(cells) + ' |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
