"""Per-call cost of the sim's and the injector's pure per-step work, without DDS (issue 22).

What the sim node and the injector node call once per lockstep step, on the default parameters
(``heli_sim_node/config/sim.yaml``: 200 Hz, 2 RK4 substeps, the IMU on) and on real encoded
messages (:mod:`heli_common.wire.cdr`):

  plant.step        Plant.step(cmd, w) with w = [0, 0] (what SimLoop._step passes)
  plant.reading     Plant.reading(): the encoder quantisation
  loop.sample       SimLoop.sample()
  loop.command      SimLoop.command(...) in lockstep: accept, step, sample (SimNode._on_voltages
                    without the decode and the publish)
  encoder.encode    SampleEncoder.encode(sample, True): /clock, the IMU draw, joint states, truth
  sim.step          loop.command + encoder.encode (the sim's Python per step)
  inj.js nofault    injector _on_joint_states without publish: heard, decode, joint_state_arrays,
                    on_sample, relay.joint_states; no fault
  inj.js sensor     the same with one active sensor fault (additive bias)
  inj.js component  the same with one component fault in force (the damping sync per message)
  inj.vc nofault    injector _on_voltage_cmd without publish: heard, decode, refusal,
                    on_sample, relay.voltages, hold; no fault
  inj.vc actuator   the same with one active actuator fault (loss of effectiveness)

Each line is the median (and, in parentheses, the best) over ``--runs`` runs of the mean over
``--calls`` calls, us per call (gc disabled while timing; each run in a fresh process).
``--before TREE`` also measures the sources of another tree (e.g. ``git archive main | tar -x
-C /tmp/base``), with that tree's ``heli_*`` package sources ahead of this workspace's on
``sys.path``, in processes alternating with this tree's, and prints both side by side.

Usage:  source ./env.sh && python benchmarks/bench_sim_step.py [--before /tmp/base] [--runs 9]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cases(calls: int) -> dict:
    """name -> a function running the case ``calls`` times (state set up outside the timing)."""
    from heli_common.contract.params import package_defaults
    from heli_common.wire.cdr import (
        decode_joint_state,
        decode_motor_voltages,
        encode_joint_state,
        encode_motor_voltages,
    )
    from heli_common.wire.conversions import joint_state_arrays
    from heli_fault_injector import core, relay
    from heli_fault_injector.faults import FaultSpec
    from heli_model.imu import ImuModel, ImuParams
    from heli_model.model import equilibrium_voltages
    from heli_sim_node import loop
    from heli_sim_node.outputs import SampleEncoder
    from heli_sim_node.params import build_plant

    v = dict(package_defaults('heli_sim_node', 'sim.yaml', 'heli_sim_node'))
    v['mode'] = 'lockstep'
    u0 = [float(a) for a in equilibrium_voltages(build_plant(v).params, 0.5)]

    def new_loop():
        lp = loop.SimLoop(build_plant(v), loop.LoopConfig.from_values(v), lockstep=True)
        lp.open_loop(1)
        return lp

    def inputs(n):
        return [(u0[0] + 0.3 * ((i // 40) % 2), u0[1] - 0.2 * ((i // 25) % 2)) for i in range(n)]

    cases = {}

    def plant_step():
        plant = build_plant(v)
        cmd = [__import__('numpy').array(u) for u in inputs(calls)]
        w = __import__('numpy').zeros(2)
        step = plant.step
        return lambda: [step(u, w) for u in cmd]

    def plant_reading():
        plant = build_plant(v)
        plant.step(__import__('numpy').array(u0))
        reading = plant.reading
        return lambda: [reading() for _ in range(calls)]

    def loop_sample():
        lp = new_loop()
        lp.command(0, u0[0], u0[1], 0)
        sample = lp.sample
        return lambda: [sample() for _ in range(calls)]

    def loop_command():
        lp = new_loop()
        cmds = inputs(calls)
        period = lp.plant.period_ns

        def run():
            command, t = lp.command, lp.plant.time_ns
            for i, (a, b) in enumerate(cmds):
                command(t + i * period, a, b, i)

        return run

    def encoder_encode():
        lp = new_loop()
        samples = []
        for i, (a, b) in enumerate(inputs(calls)):
            samples += [e for e in lp.command(lp.plant.time_ns, a, b, i) if type(e) is loop.Sample]
        enc = SampleEncoder(ImuModel(ImuParams.from_mapping(v)), clock=True)
        encode = enc.encode
        return lambda: [encode(s, True) for s in samples]

    def sim_step():
        lp = new_loop()
        enc = SampleEncoder(ImuModel(ImuParams.from_mapping(v)), clock=True)
        cmds = inputs(calls)
        period, sample_t = lp.plant.period_ns, loop.Sample

        def run():
            command, encode, t = lp.command, enc.encode, lp.plant.time_ns
            for i, (a, b) in enumerate(cmds):
                for e in command(t + i * period, a, b, i):
                    if type(e) is sample_t:
                        encode(e, True)

        return run

    def injector_core(fault):
        c = core.InjectorCore(
            [24.0, 15.0],
            sim_node='/heli_sim_node',
            damping_names=['damping.pitch', 'damping.yaw'],
            hold_timeout=0.5,
            input_timeout=1.0,
            ready=lambda _s: True,
        )
        if fault is not None:
            c.faults.add(FaultSpec.create(**fault))
        # the sim answers at once: B_nom read, a component fault's damping set (then the
        # per-message sync only finds it in force)
        todo = list(c.on_sample(0.0, 0.0))
        while todo:
            a = todo.pop(0)
            if isinstance(a, core.GetNominal):
                todo += c.on_nominal(a.seq, [0.8, 0.318], 0.0)
            elif isinstance(a, core.SetDamping):
                todo += c.on_set_result(a.seq, [(True, ''), (True, '')], 0.0)
        assert fault is None or fault['target'] != 'component' or c.applied is not None
        return c

    def inj_joint_states(fault):
        def make():
            c = injector_core(fault)
            datas = [
                encode_joint_state(i * 5_000_000, ('pitch', 'yaw'), (0.5 + 1e-4 * i, -0.1))
                for i in range(calls)
            ]

            def run():
                for data in datas:
                    c.heard('/heli/joint_states', 1.0)
                    msg = decode_joint_state(data)
                    pos, vel = joint_state_arrays(msg, need_velocity=len(msg.velocity) > 0)
                    c.on_sample(msg.stamp_ns / 1e9, 1.0)
                    relay.joint_states(data, msg, pos, vel, c.faults, None)

            return run

        return make

    def inj_voltages(fault):
        def make():
            c = injector_core(fault)
            datas = [
                encode_motor_voltages(i * 5_000_000, a, b, '')
                for i, (a, b) in enumerate(inputs(calls))
            ]

            def run():
                for data in datas:
                    c.heard('/heli/voltage_cmd', 1.0)
                    msg = decode_motor_voltages(data)
                    relay.voltage_refusal(msg)
                    c.on_sample(msg.stamp_ns / 1e9, 1.0)
                    out, _ = relay.voltages(data, msg, c.faults)
                    c.hold(out.stamp_ns / 1e9, out)

            return run

        return make

    cases['plant.step'] = plant_step
    cases['plant.reading'] = plant_reading
    cases['loop.sample'] = loop_sample
    cases['loop.command'] = loop_command
    cases['encoder.encode'] = encoder_encode
    cases['sim.step'] = sim_step
    sensor = dict(target='sensor', model='additive', magnitude=[0.01, 0.02], start=0.0)
    actuator = dict(target='actuator', model='multiplicative', magnitude=[0.2, 0.1], start=0.0)
    cases['inj.js nofault'] = inj_joint_states(None)
    cases['inj.js sensor'] = inj_joint_states(sensor)
    component = dict(target='component', model='multiplicative', magnitude=[0.5, 0.5], start=0.0)
    cases['inj.js component'] = inj_joint_states(component)
    cases['inj.vc nofault'] = inj_voltages(None)
    cases['inj.vc actuator'] = inj_voltages(actuator)
    return cases


def measure(runs: int, calls: int) -> dict[str, list[float]]:
    """name -> the mean us per call of each of ``runs`` runs."""
    out = {}
    for name, make in _cases(calls).items():
        times = []
        for _ in range(runs):
            fn = make()
            gc.collect()
            gc.disable()
            t0 = time.perf_counter()
            fn()
            dt = time.perf_counter() - t0
            gc.enable()
            times.append(dt / calls * 1e6)
        out[name] = times
    return out


def _subprocess(tree: Path | None, runs: int, calls: int) -> dict[str, list[float]]:
    """:func:`measure` in a fresh interpreter, ``tree``'s package sources first if given."""
    env = dict(os.environ)
    if tree is not None:
        paths = _tree_path(tree.resolve())
        env['PYTHONPATH'] = os.pathsep.join(paths + [env.get('PYTHONPATH', '')])
    cmd = [sys.executable, __file__, '--json', '--runs', str(runs), '--calls', str(calls)]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def _tree_path(tree: Path) -> list[str]:
    """The package source roots of ``tree`` (each ``heli_x/`` holding a ``heli_x/`` package)."""
    return sorted(
        str(d) for d in tree.iterdir() if d.name.startswith('heli_') and (d / d.name).is_dir()
    )


def main() -> int:
    fmt = argparse.RawTextHelpFormatter
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
    ap.add_argument('--runs', type=int, default=9, help='runs per case (default 9)')
    ap.add_argument('--calls', type=int, default=2000, help='calls per run (default 2000)')
    ap.add_argument('--before', type=Path, help='another source tree to measure too')
    ap.add_argument('--json', action='store_true', help='print the per-run times as JSON only')
    args = ap.parse_args()
    if args.json:
        print(json.dumps(measure(args.runs, args.calls)))
        return 0
    # --before: the two trees in alternating processes, one run of each case at a time, so that
    # the load of a shared machine falls on both alike
    trees = [args.before, None] if args.before is not None else [None]
    times: list[dict[str, list[float]]] = [{} for _ in trees]
    for _ in range(args.runs):
        for i, tree in enumerate(trees):
            for name, ts in _subprocess(tree, 1, args.calls).items():
                times[i].setdefault(name, []).extend(ts)
    med = [{name: statistics.median(ts) for name, ts in t.items()} for t in times]
    best = [{name: min(ts) for name, ts in t.items()} for t in times]
    head = f'us per call, median (and best) of {args.runs} runs of {args.calls} calls'
    print(f'{head} (python {sys.version.split()[0]})')
    if args.before is None:
        for name, us in med[0].items():
            print(f'  {name:16s} {us:8.2f} ({best[0][name]:.2f})')
        return 0
    print(f'  {"":16s} {"before":>16s} {"after":>16s} {"change":>7s}')
    for name, us in med[1].items():
        b = med[0][name]
        before = f'{b:.2f} ({best[0][name]:.2f})'
        after = f'{us:.2f} ({best[1][name]:.2f})'
        print(f'  {name:16s} {before:>16s} {after:>16s} {(us - b) / b:+7.0%}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
