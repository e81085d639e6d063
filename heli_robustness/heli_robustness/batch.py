"""Batched closed loop: many runs of plant + controller + faults stepped together (no rclpy).

One call of :func:`simulate_batch` steps ``B`` closed loops at once, arrays ``(B, 2)`` and
``(B, 4)``, with the same code the ROS graph runs, in the graph's order per sample ``k``
(``t_k = k·T_s``, SPEC 2 lockstep protocol):

1. encoder reading ``y_k = quantize([θ, ψ])`` (:func:`heli_model.model.quantize`, as the sim);
2. sensor faults (:class:`heli_fault_injector.faults.FaultSet` ``measure``, as the injector);
3. the controller (:class:`heli_smc_controller.core.ControllerCore` ``update``: differentiator,
   reference at ``t_k``, law, saturation to the nominal limits, as the controller node);
4. actuator faults (``FaultSet.actuate``), component faults (``FaultSet.damping``: the damping the
   injector sets on the sim, effective from the step that starts at ``t_k``);
5. the plant's own saturation and ``substeps`` RK4 steps of eqs 7–15 to ``t_{k+1}``
   (:func:`heli_model.model.rk4_step`, as :class:`heli_model.plant.Plant`).

A transport delay of ``d`` samples (``delay``, per run) sits between step 4 and step 5: the
voltage computed from measurement ``k`` drives the plant from the step that starts at
``t_{k+d}``, and 0 V drives it before ``t_d`` (a delay margin check: does a law still hold with
its command ``d`` periods late?). ``d = 0`` is the loop above, untouched.

Two loops compute this: the NumPy loop below (:class:`LoopStep` on arrays of all runs, one
NumPy call per operation) and the compiled loop of :mod:`heli_robustness.compiled` (run by
run, the scalar kernels of the model, laws, differentiators and faults compiled), which
``loop='auto'`` takes wherever it can; tests check one against the other. Each writes the
series in its own memory order.

The runs of a batch may differ in their plant parameters (every :class:`HeliParams` field may
have shape ``(B,)``) and in their faults: the batch is split into contiguous :class:`FaultGroup`
row ranges, each with a fault set whose magnitudes may themselves be per-run arrays ``(n, 2)``
(how a magnitude sweep runs its whole grid in one batch).

References
----------
The paper (``shared/paper``): eqs 7–15 (plant), 17 (sensor bias), 18 (actuator loss),
20–32 (control), 49–50 (damping change).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from heli_fault_injector.faults import FaultError, FaultSet, FaultSpec, check_component_range
from heli_model.model import HeliParams
from heli_robustness import compiled
from heli_robustness.loop_faults import GroupFaults
from heli_smc_controller.loop_step import LoopStep, RowsRK4

__all__ = [
    'BatchError',
    'FaultGroup',
    'BatchResult',
    'make_fault_set',
    'simulate_batch',
    'broadcast_params',
    'samples',
    'BATCHABLE',
    'MIN_ROWS_PER_JOB',
]

#: Fault models that act on a batch exactly as on one run (stateless, or holding one value per
#: run). Noise and dropout draw one random number per message for the whole batch, so they
#: cannot be batched faithfully and are refused.
BATCHABLE = {
    ('sensor', 'additive'),
    ('sensor', 'multiplicative'),
    ('sensor', 'drift'),
    ('sensor', 'frozen'),
    ('actuator', 'additive'),
    ('actuator', 'multiplicative'),
    ('actuator', 'stuck'),
    ('component', 'additive'),
    ('component', 'multiplicative'),
}


class BatchError(ValueError):
    """A batch that cannot be run as asked; the message says why."""


@dataclass
class FaultGroup:
    """Runs ``rows`` of a batch and the faults they get.

    Attributes:
        name: label (e.g. the scenario's fault name).
        rows: contiguous row range of the batch.
        faults: the fault set of these runs (magnitudes (2,) or (rows, 2)).
    """

    name: str
    rows: slice
    faults: FaultSet

    @property
    def size(self) -> int:
        return self.rows.stop - self.rows.start


class BatchResult(NamedTuple):
    """Time series of a batch, time on the first axis (``n`` samples ``t_k = k·T_s``).

    Attributes:
        t: shape (n,), s.
        r: shape (n, 2), setpoint [θ_d, ψ_d]: the reference before the controller's prefilter,
            what the metrics are taken against (as heli_score: e = r − y), rad.
        r_tracked: shape (n, 2), the (prefiltered) reference the controller tracks, rad.
        theta: shape (n, B, 2), true angles at ``t_k``, rad.
        y: shape (n, B, 2), measured angles the controller saw (after sensor faults), rad.
        u: shape (n, B, 2), the controller's saturated command, V.
        saturated: shape (B, 2), samples at which the raw command was beyond its limit.
        diverged: shape (B,), a run produced a non-finite measurement (kept running at y = 0).
        x_end: shape (B, 4), state at ``t_n``.
    """

    t: np.ndarray
    r: np.ndarray
    r_tracked: np.ndarray
    theta: np.ndarray
    y: np.ndarray
    u: np.ndarray
    saturated: np.ndarray
    diverged: np.ndarray
    x_end: np.ndarray


def broadcast_params(p: HeliParams, size: int) -> HeliParams:
    """``p`` with every field as a float array of shape ``(size,)``."""
    return HeliParams(
        **{
            k: np.broadcast_to(np.asarray(v, dtype=float), (size,)).copy()
            for k, v in p.as_dict().items()
        }
    )


def _damping(p: HeliParams, size: int) -> np.ndarray:
    return np.stack(
        [
            np.broadcast_to(np.asarray(p.b_p, dtype=float), (size,)),
            np.broadcast_to(np.asarray(p.b_y, dtype=float), (size,)),
        ],
        axis=-1,
    )


def make_fault_set(
    faults: Sequence[Mapping[str, Any]],
    size: int,
    v_max: Sequence[float],
    nominal_damping=None,
    magnitudes=None,
) -> FaultSet:
    """A :class:`FaultSet` for ``size`` runs, every fault validated as the injector validates it.

    Args:
        faults: fault mappings (target, model, magnitude, start, duration, seed), as a scenario
            file's ``faults:`` entries.
        size: runs of the group.
        v_max: ``[V_p, V_y]``, V (actuator additive scale, the injector's ``v_max``).
        nominal_damping: ``[B_p, B_y]`` per run, shape (size, 2) or (2,), N·m·s/rad: the component
            additive range ``Φ >= −B_nom`` is checked against it.
        magnitudes: None, or shape (size, 2): per-run magnitudes replacing those of ``faults``
            (a sweep over the magnitude of one fault).

    Raises:
        BatchError: a model that cannot be batched (noise, dropout), or a fault the injector
            would refuse (the :class:`FaultError` message is kept).
    """
    fs = FaultSet(v_max)
    mags = None if magnitudes is None else np.asarray(magnitudes, dtype=float).reshape(size, 2)
    for f in faults:
        try:
            spec = FaultSpec.create(
                f['target'],
                f['model'],
                f['magnitude'],
                f.get('start', 0.0),
                f.get('duration', 0.0),
                f.get('seed', 0),
            )
        except (FaultError, KeyError) as err:
            raise BatchError(f'fault {dict(f)}: {err}') from err
        if (spec.target, spec.model) not in BATCHABLE:
            msg = (
                f'{spec.target} {spec.model} faults draw per message and cannot be batched; '
                f'batchable models: {", ".join(" ".join(m) for m in sorted(BATCHABLE))}'
            )
            raise BatchError(msg)
        if mags is not None:
            for row in np.unique(
                mags, axis=0
            ):  # every distinct magnitude as the injector checks it
                try:
                    FaultSpec.create(
                        spec.target, spec.model, row.tolist(), spec.start, spec.duration, spec.seed
                    )
                except FaultError as err:
                    raise BatchError(
                        f'fault {dict(f)} with magnitude {row.tolist()}: {err}'
                    ) from err
            spec = replace(
                spec, magnitude=mags
            )  # per-run magnitudes: Fault._mag has shape (size, 2)
        if (spec.target, spec.model) == ('component', 'additive') and nominal_damping is not None:
            phi = np.broadcast_to(np.asarray(spec.magnitude, dtype=float), (size, 2))
            b_nom = np.broadcast_to(np.asarray(nominal_damping, dtype=float), (size, 2))
            bad = np.any(phi < -b_nom, axis=-1)
            if np.any(bad):
                i = int(np.argmax(bad))
                probe = FaultSpec.create('component', 'additive', phi[i].tolist())
                try:
                    check_component_range(probe, b_nom[i].tolist())
                except FaultError as err:
                    raise BatchError(f'run {i}: {err}') from err
        fs.add(spec, require_nominal=False)
    return fs


def simulate_batch(
    plant: HeliParams,
    core,
    *,
    t_end: float,
    rate_hz: float,
    substeps: int,
    counts_per_rev: Sequence[float] | None,
    groups: Sequence[FaultGroup] = (),
    size: int | None = None,
    x0=None,
    jobs: int = 1,
    delay=0,
    loop: str = 'auto',
) -> BatchResult:
    """Run ``B`` closed loops for ``t_end`` seconds from rest at the origin (or ``x0``).

    Args:
        plant: true plant parameters; fields scalars or shape (B,).
        core: the controller (:func:`heli_smc_controller.core.build_core`); reset here.
        t_end: duration, s; ``round(t_end · rate_hz)`` samples.
        rate_hz: control rate, Hz (the sim's ``rate_hz``).
        substeps: RK4 steps per sample (the sim's ``substeps``).
        counts_per_rev: encoder counts [pitch, yaw] (the sim's ``encoder.*``), None: exact angles.
        groups: fault groups (disjoint row ranges); rows in no group run fault-free.
        size: B; default: the largest of the groups' ends and the parameter arrays' lengths.
        x0: initial state, shape (4,) or (B, 4), rad and rad/s.
        jobs: processes; > 1 splits the rows into that many contiguous parts, each stepped by a
            forked copy of this process (``core`` and the fault sets are copied, the caller's are
            left as they were), the series written into shared memory. Every run's result is
            the same whatever ``jobs`` is (runs do not interact); at least
            :data:`MIN_ROWS_PER_JOB` rows per part, else fewer parts.
        delay: transport delay ``d`` of the command, integer samples >= 0, scalar or shape
            (B,) (one per run): the voltage computed from measurement ``k`` (after actuator
            faults) is applied from plant step ``k + d``, 0 V before. The result's ``u`` is
            still the command as computed (at ``t_k``).
        loop: ``auto``: the compiled loop (:mod:`heli_robustness.compiled`) where it can run
            this batch, else the NumPy loop; ``numpy``: the NumPy loop (the reference the
            compiled one is tested against); ``compiled``: the compiled loop or a BatchError.

    Returns:
        :class:`BatchResult`. The ``(n, B, 2)`` series are stored in the layout the loop
        produces them in: axis-major (memory order ``(n, 2, B)``) from the NumPy loop, run-major
        (memory order ``(B, n, 2)``: each run's series contiguous) from the compiled one.

    Raises:
        BatchError: overlapping groups, a batch size that does not fit the parameters, a
            delay that is not a non-negative integer, or a failed worker process.
    """
    lengths = [np.size(v) for v in plant.as_dict().values()] + [g.rows.stop for g in groups]
    b = int(size if size is not None else max(lengths + [1]))
    if any(n not in (1, b) for n in (np.size(v) for v in plant.as_dict().values())):
        raise BatchError(f'plant parameters must be scalars or shape ({b},)')
    taken = np.zeros(b, dtype=bool)
    for g in groups:
        if g.rows.start < 0 or g.rows.stop > b or np.any(taken[g.rows]):
            raise BatchError(
                f'fault group {g.name!r} rows {g.rows} overlap or exceed the batch of {b}'
            )
        taken[g.rows] = True
    delays = _delays(delay, b)
    loop = _resolve_loop(loop, core, groups, b)
    period_ns = int(round(1e9 / rate_hz))
    n = int(round(t_end / (period_ns * 1e-9)))
    p0 = broadcast_params(plant, b)
    x = np.zeros((b, 4)) if x0 is None else np.array(np.broadcast_to(x0, (b, 4)), dtype=float)
    parts = max(1, min(int(jobs), b // MIN_ROWS_PER_JOB))
    if parts == 1:
        series = tuple(_series(np.empty(_layout(loop, n, b)), loop) for _ in range(3))
        return _loop(
            p0, core, period_ns, n, substeps, counts_per_rev, groups, x, series, delays, loop
        )
    return _split(p0, core, period_ns, n, substeps, counts_per_rev, groups, x, parts, delays, loop)


def _resolve_loop(loop: str, core, groups, size: int) -> str:
    """``numpy`` or ``compiled``: the loop that runs this batch (``auto``: compiled if it can)."""
    if loop not in LOOPS:
        raise BatchError(f'loop must be one of {", ".join(LOOPS)}, got {loop!r}')
    if loop == 'numpy':
        return loop
    why = compiled.supported(core, groups, size)
    if why is None:
        return 'compiled'
    if loop == 'compiled':
        raise BatchError(f'the compiled loop cannot run this batch: {why}')
    return 'numpy'


def _layout(loop: str, n: int, b: int) -> tuple[int, int, int]:
    """Memory shape of one series: the order each loop writes it in (module docstring)."""
    return (b, n, 2) if loop == 'compiled' else (n, 2, b)


def _series(mem: np.ndarray, loop: str) -> np.ndarray:
    """``mem`` of :func:`_layout`'s shape (or its row slice) as the (n, B, 2) series."""
    return mem.transpose(1, 0, 2) if loop == 'compiled' else mem.transpose(0, 2, 1)


def _part(mem: np.ndarray, loop: str, lo: int, hi: int) -> np.ndarray:
    """Runs ``lo:hi`` of one series in :func:`_layout`'s memory shape."""
    return mem[lo:hi] if loop == 'compiled' else mem[:, :, lo:hi]


def _delays(delay, b: int) -> np.ndarray | None:
    """``delay`` as an int array of shape (B,), or None when every run has none."""
    d = np.asarray(delay)
    if d.ndim > 1 or (d.ndim == 1 and d.size != b):
        raise BatchError(f'delay must be a scalar or shape ({b},), got shape {d.shape}')
    if d.dtype.kind not in 'iu' and not (d.dtype.kind == 'f' and np.all(d == np.round(d))):
        raise BatchError(f'delay must be whole samples, got {delay!r}')
    d = np.broadcast_to(d.astype(np.int64), (b,))
    if np.any(d < 0):
        raise BatchError(f'delay must be >= 0 samples, got {int(d.min())}')
    return None if not np.any(d) else np.array(d)


#: Values of :func:`simulate_batch`'s ``loop``.
LOOPS = ('auto', 'numpy', 'compiled')

#: Fewest rows a worker process of :func:`simulate_batch` gets (below, the fork does not pay).
MIN_ROWS_PER_JOB = 64


def _loop(
    p0: HeliParams,
    core,
    period_ns: int,
    n: int,
    substeps: int,
    counts_per_rev,
    groups: Sequence[FaultGroup],
    x0: np.ndarray,
    series,
    delays=None,
    loop: str = 'numpy',
) -> BatchResult:
    """The closed loop of :func:`simulate_batch` (validated inputs), into ``series``.

    Args:
        p0: parameters, every field shape (B,). x0: shape (B, 4).
        series: ``(theta, y, u)`` arrays of shape (n, B, 2) to fill (views are fine).
        delays: None (no delay) or shape (B,) samples of transport delay
            (:class:`heli_smc_controller.loop_step.TransportDelay`).
        loop: ``numpy`` or ``compiled`` (:func:`_resolve_loop`).
    """
    b = x0.shape[0]
    if loop == 'compiled':
        sets, refs, sat, diverged, x_end = compiled.run(
            p0, core, period_ns, n, substeps, counts_per_rev, groups, x0, series, delays
        )
        t = (np.arange(n) * period_ns) * 1e-9
        return BatchResult(t, sets, refs, *series, sat, diverged, x_end)
    # the state as rows [θ; ψ; θ̇; ψ̇], shape (4, B): each row contiguous for the model's columns
    x = np.ascontiguousarray(x0.T)
    faults = GroupFaults(
        groups, _damping(p0, b), BatchError('a dropout fault dropped a batched measurement')
    )
    step = LoopStep(
        p0,
        core,
        dt=period_ns * 1e-9,
        substeps=substeps,
        counts_per_rev=counts_per_rev,
        faults=faults if groups else None,
        delay=0 if delays is None else delays,
        integrator=RowsRK4(b),
        guard=True,
    )
    theta, ys, us = series
    refs = np.empty((n, 2))
    sets = np.empty((n, 2))
    sat = np.zeros((2, b), dtype=np.int64).T
    for k in range(n):
        theta[k] = x[:2].T  # true angles at t_k
        smp = step.sample(k, (k * period_ns) * 1e-9, x)
        out = smp.control
        ys[k] = smp.y
        us[k] = out.u
        refs[k] = out.r[0]
        sets[k] = out.r[0] if out.r_set is None else out.r_set[0]
        sat += out.saturated
        x = step.advance(x, smp)
    diverged = np.zeros(b, dtype=bool) if step.diverged is None else step.diverged
    t = (np.arange(n) * period_ns) * 1e-9
    return BatchResult(t, sets, refs, theta, ys, us, sat, diverged, np.ascontiguousarray(x.T))


def _rows(p: HeliParams, lo: int, hi: int) -> HeliParams:
    """Parameters of rows ``lo:hi`` (every field has shape (B,))."""
    return HeliParams(**{k: v[lo:hi] for k, v in p.as_dict().items()})


def _slice_faults(fs: FaultSet, lo: int, hi: int) -> FaultSet:
    """The fault set of rows ``lo:hi`` of its group: per-run magnitudes (and held values)
    sliced, the same composition order (start, then id)."""
    out = FaultSet(fs.v_max)
    for f in fs.faults:  # by id: the new ids keep their order
        mag = np.asarray(f.spec.magnitude, dtype=float)
        spec = replace(f.spec, magnitude=mag[lo:hi]) if mag.ndim == 2 else f.spec
        new = out.add(spec, require_nominal=False)
        if f._held is not None:
            new._held = f._held[lo:hi] if np.ndim(f._held) == 2 else f._held
    return out


def _part_groups(groups: Sequence[FaultGroup], lo: int, hi: int) -> list[FaultGroup]:
    """``groups`` restricted to rows ``lo:hi``, renumbered from 0."""
    out = []
    for g in groups:
        a, z = max(g.rows.start, lo), min(g.rows.stop, hi)
        if a < z:
            out.append(
                FaultGroup(
                    g.name,
                    slice(a - lo, z - lo),
                    _slice_faults(g.faults, a - g.rows.start, z - g.rows.start),
                )
            )
    return out


def _split(
    p0: HeliParams,
    core,
    period_ns: int,
    n: int,
    substeps: int,
    counts_per_rev,
    groups: Sequence[FaultGroup],
    x0: np.ndarray,
    parts: int,
    delays=None,
    loop: str = 'numpy',
) -> BatchResult:
    """:func:`_loop` over ``parts`` contiguous row ranges in forked processes, the series in
    one anonymous shared mapping (memory order (3, *layout*): the layout of a serial run)."""
    import mmap
    import multiprocessing
    import traceback

    b = x0.shape[0]
    if loop == 'compiled':
        series = tuple(np.empty((1, 1, 2)) for _ in range(3))  # compile once, before the fork
        compiled.run(
            _rows(p0, 0, 1), core, period_ns, 1, substeps, counts_per_rev, [], x0[:1], series
        )
    bounds = np.linspace(0, b, parts + 1).round().astype(int)
    shm = mmap.mmap(-1, 3 * n * 2 * b * 8)  # MAP_SHARED | MAP_ANONYMOUS: the children write here
    mem = np.frombuffer(shm, dtype=float).reshape(3, *_layout(loop, n, b))
    ctx = multiprocessing.get_context('fork')
    procs = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        recv, send = ctx.Pipe(duplex=False)

        def work(lo=int(lo), hi=int(hi), send=send):
            try:
                series = tuple(_series(_part(mem[i], loop, lo, hi), loop) for i in range(3))
                res = _loop(
                    _rows(p0, lo, hi),
                    core,
                    period_ns,
                    n,
                    substeps,
                    counts_per_rev,
                    _part_groups(groups, lo, hi),
                    x0[lo:hi],
                    series,
                    None if delays is None or not np.any(delays[lo:hi]) else delays[lo:hi],
                    loop,
                )
                send.send(('ok', res.r, res.r_tracked, res.saturated, res.diverged, res.x_end))
            except BaseException:  # noqa: BLE001 - reported to the parent, which raises
                send.send(('error', traceback.format_exc()))
            finally:
                send.close()

        proc = ctx.Process(target=work, daemon=True)
        proc.start()
        send.close()
        procs.append((proc, recv, lo, hi))
    sat = np.zeros((2, b), dtype=np.int64).T
    diverged = np.zeros(b, dtype=bool)
    x_end = np.empty((b, 4))
    errors, r = [], None
    for proc, recv, lo, hi in procs:
        try:
            msg = recv.recv()
        except EOFError:
            msg = ('error', f'worker for rows {lo}:{hi} exited with code {proc.exitcode}')
        proc.join()
        if msg[0] != 'ok':
            errors.append(msg[1])
            continue
        r, r_tracked, sat[lo:hi], diverged[lo:hi], x_end[lo:hi] = msg[1:]
    if errors:
        raise BatchError('a batch worker failed:\n' + '\n'.join(errors))
    t = (np.arange(n) * period_ns) * 1e-9
    theta, ys, us = (_series(mem[i], loop) for i in range(3))
    return BatchResult(t, r, r_tracked, theta, ys, us, sat, diverged, x_end)


def samples(t_end: float, rate_hz: float) -> int:
    """Samples of a run: ``round(t_end · rate_hz)`` at the integer-ns period of the sim."""
    return int(round(t_end / (int(round(1e9 / rate_hz)) * 1e-9)))
