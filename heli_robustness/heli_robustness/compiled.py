"""The batched closed loop of :mod:`heli_robustness.batch`, compiled (numba). No rclpy.

:func:`run` steps the same loop as :func:`heli_robustness.batch._loop` (encoder, sensor faults,
guard, controller, actuator faults, transport delay, plant saturation, RK4 of eqs 7–15) run by run
in one compiled function, instead of one NumPy call per operation on all runs. It computes nothing
of its own: every equation is a **scalar kernel** of the package that owns it, compiled as it is
written there, and this module only composes them into the loop.

* The kernels (plain Python on floats, ``*_scalar``; each module lists its own in
  ``SCALAR_KERNELS``, :data:`KERNEL_MODULES`): the model (eqs 9–15, 27–29: ``accel_scalar``,
  ``rk4_scalar``, ``inverse_at_scalar``, ``equilibrium_scalar``, ``torques_scalar``, the encoder
  and the saturation) of :mod:`heli_model.model`, the same functions the plant and the
  controllers' equivalent control evaluate on arrays, so the plant step is bit for bit
  :class:`heli_model.model.BatchRK4`'s; the laws of :mod:`heli_smc_controller.laws`, the
  differentiators of :mod:`heli_smc_controller.differentiator`, the fault models of
  :mod:`heli_fault_injector.faults`, and NumPy's ``sign``/``maximum``/``minimum``/``rint`` on
  floats (:mod:`heli_model.scalar`). Each is checked against its NumPy function by its package's
  tests (``test_*_kernels.py``).
* How they compile (:func:`_register`): each kernel is registered with
  ``numba.extending.register_jitable`` (``error_model='numpy'``: x/0 gives inf/NaN as in
  NumPy), numba's way to make a plain Python function callable from compiled code: a call of it
  inside a compiled function compiles it for the argument types there, and so do its own calls of
  other kernels, by their ordinary names. The kernels' modules import no numba, and nothing here
  rebuilds a function.
* What this module adds is the loop's composition only: the iteration over runs and samples, the
  state arrays, the faults in composition order per target, the delay ring, the re-initialisation
  after a gap, the divergence guard, and the shared fault-free start below.
* The whole loop is checked against the NumPy loop by ``test/robustness/test_compiled.py`` (every
  law, both differentiators, every batchable fault, delays, divergence: within 1e-9; bit for bit
  without the order-2 differentiator, whose ``|d|^(2/3)`` is NumPy's SIMD ``power`` in one loop
  and libm's ``pow`` in the other; the default study of ``heli_montecarlo`` came out bit for bit
  equal all the same, every array of its ``runs.npz``).
* The reference, ``dt`` and the filtered difference's ``exp``: evaluated in Python by the
  controller's own objects, once per run of samples, and passed in.
* Runs with the same inputs (the studies run every fault on the same plants) share their
  fault-free start: a later one copies the first one's samples up to its first fault and goes on
  from the state saved there (:func:`prefix_plan`), bit for bit the loop it would have run, at
  about 4/7 of the cost for seven faults switched on half-way.

:func:`supported` says whether a configuration can run here (numba installed, a law and
differentiator of the five / two known classes, a time-only :class:`Reference`, batchable
faults); :mod:`heli_robustness.batch` falls back to the NumPy loop otherwise.
``HELI_BATCH_LOOP=numpy`` in the environment forces the NumPy loop everywhere (set it on remote
Dask workers too).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import os
import shutil
import threading
from collections import namedtuple
from pathlib import Path

import numpy as np

from heli_fault_injector import faults as _f
from heli_model import model as _m
from heli_model import scalar as _sc
from heli_smc_controller import differentiator as _d
from heli_smc_controller import laws as _laws
from heli_smc_controller.differentiator import FilteredDifference, LevantDifferentiator
from heli_smc_controller.laws import (
    PID,
    BoundaryLayer,
    PaperSuperTwisting,
    ReachingLaw,
    SuperTwisting,
)
from heli_smc_controller.reference import Reference

try:  # numba is a pinned requirement; without it the NumPy loop runs
    import numba
    from numba.extending import register_jitable
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None

__all__ = [
    'available',
    'describe',
    'supported',
    'run',
    'prefix_plan',
    'LOOP_ENV',
    'KERNEL_MODULES',
]

#: Environment variable: ``numpy`` forces the NumPy loop, ``compiled`` (or unset) allows this one.
LOOP_ENV = 'HELI_BATCH_LOOP'

#: The modules whose scalar kernels (their ``SCALAR_KERNELS``) the loop is composed of.
KERNEL_MODULES = (_sc, _m, _laws, _d, _f)

#: The :class:`heli_model.model.ModelTerms` the compiled model reads (its floats), in its order.
TERMS = tuple(f for f in _m.ModelTerms.__slots__ if f not in ('scalar', 'v_hi', 'v_lo'))
_BP, _BY = TERMS.index('b_p'), TERMS.index('b_y')
assert (len(TERMS), _BP, _BY) == (13, 5, 6), TERMS  # the layout terms() below is written for
Terms = namedtuple('Terms', TERMS)

#: Columns of a run's saved loop state before its delay ring (kernel ``save``): the state
#: x (4), the law's S (2 × 2), the differentiator's Z (3 × 2), the previous sample and rate of
#: the filtered difference (2 + 2), the saturated-sample counts (2) and the divergence flag.
_SNAP = 21

_LAW_CODE = {ReachingLaw: 0, PaperSuperTwisting: 1, SuperTwisting: 2, BoundaryLayer: 3, PID: 4}
_SENSOR, _ACTUATOR, _COMPONENT = 0, 1, 2
_TARGET = {'sensor': _SENSOR, 'actuator': _ACTUATOR, 'component': _COMPONENT}
_ADD, _MUL, _DRIFT, _HOLD = 0, 1, 2, 3
_MODEL = {
    'additive': _ADD,
    'multiplicative': _MUL,
    'drift': _DRIFT,
    'frozen': _HOLD,
    'stuck': _HOLD,
}


def available() -> bool:
    """numba is importable and the environment does not ask for the NumPy loop."""
    return numba is not None and os.environ.get(LOOP_ENV, 'compiled') != 'numpy'


def describe() -> str:
    """Which batch loop this process runs, for progress lines and reports."""
    if numba is None:
        return 'numpy (numba is not installed)'
    if not available():
        return f'numpy ({LOOP_ENV}=numpy)'
    return f'compiled (numba {numba.__version__}; the NumPy loop for what it does not know)'


def _register() -> None:
    """Every scalar kernel of :data:`KERNEL_MODULES` callable from compiled code; called once,
    at import (``register_jitable`` returns the function unchanged: the Python one stays as it
    is)."""
    for module in KERNEL_MODULES:
        for kernel in module.SCALAR_KERNELS:
            register_jitable(error_model='numpy')(kernel)


#: Environment variable: the folder numba keeps the compiled loop in between processes
#: (default ``$XDG_CACHE_HOME/heli-ftc/numba``, else ``~/.cache/heli-ftc/numba``); ``off``: none.
CACHE_ENV = 'HELI_NUMBA_CACHE'


def cache_dir() -> Path | None:
    """The folder of the compiled loop's machine code, one per version of the sources it is
    compiled from (this module and :data:`KERNEL_MODULES`), or None (``HELI_NUMBA_CACHE=off``,
    or no writable place). numba's own cache checks the time stamp of this file only, not of the
    kernels' modules it calls into: keyed so, an edited kernel is compiled afresh instead of
    loading the machine code of the old one. The five newest versions are kept."""
    setting = os.environ.get(CACHE_ENV, '')
    if setting == 'off':
        return None
    if setting:
        base = Path(setting)
    else:
        home = Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache')
        base = home / 'heli-ftc' / 'numba'
    digest = hashlib.sha256()
    for source in (*(m.__file__ for m in KERNEL_MODULES), __file__):
        digest.update(Path(source).read_bytes())
    folder = base / digest.hexdigest()[:16]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        old = sorted(
            (d for d in base.iterdir() if d.is_dir() and d != folder),
            key=lambda d: d.stat().st_mtime,
            reverse=True,
        )
        for d in old[4:]:
            shutil.rmtree(d, ignore_errors=True)
    except OSError:
        return None
    return folder


if numba is not None:
    # Defined at module level, not in a function: numba keys a closure's cache entry on its
    # free variables (the other dispatchers, new objects in every process), so a closure is
    # compiled again in every process; module globals are not part of the key.
    _register()
    _CACHE = cache_dir()
    _saved_dir = numba.config.CACHE_DIR
    if _CACHE is not None:
        numba.config.CACHE_DIR = str(_CACHE)  # read when each dispatcher below is made
    # x/0 -> inf/NaN, as NumPy
    njit = functools.partial(numba.njit, error_model='numpy', cache=_CACHE is not None)

    @njit
    def terms(T, b, bp, by):
        return Terms(
            T[0, b], T[1, b], T[2, b], T[3, b], T[4, b], bp, by,
            T[7, b], T[8, b], T[9, b], T[10, b], T[11, b], T[12, b],
        )  # fmt: skip

    @njit
    def on(f, b, tk, F):
        """Fault ``f`` acts on run ``b`` at ``tk``: its rows and its window (start <= t < end)."""
        flo, fhi, fstart, fend = F[0], F[1], F[4], F[5]
        return flo[f] <= b < fhi[f] and _f.active_scalar(tk, fstart[f], fend[f])

    @njit
    def damping(P, b, tk, F):
        """``(B_p, B_y)`` of run ``b`` for the step from ``tk``: its component faults in
        composition order, clipped at 0 once (:meth:`FaultSet.damping`, eqs 49–50)."""
        ftgt, fmod, fmag = F[2], F[3], F[6]
        bp, by = P[_BP, b], P[_BY, b]
        for f in range(ftgt.shape[0]):
            if ftgt[f] != _COMPONENT or not on(f, b, tk, F):
                continue
            if fmod[f] == _ADD:
                bp = _f.component_additive_scalar(bp, fmag[f, b, 0])
                by = _f.component_additive_scalar(by, fmag[f, b, 1])
            else:
                bp = _f.component_multiplicative_scalar(bp, fmag[f, b, 0])
                by = _f.component_multiplicative_scalar(by, fmag[f, b, 1])
        return _f.damping_scalar(bp), _f.damping_scalar(by)

    @njit
    def inject(target, b, tk, v, F):
        """The faults of ``target`` active on run ``b`` at ``tk``, in composition order, on ``v``
        (2,) in place: :meth:`FaultSet.measure` / :meth:`FaultSet.actuate`."""
        ftgt, fmod, fstart, fmag, fvmax, held, hasheld = F[2], F[3], F[4], F[6], F[7], F[8], F[9]
        for f in range(ftgt.shape[0]):
            if ftgt[f] != target or not on(f, b, tk, F):
                continue
            m = fmod[f]
            if m == _HOLD and not hasheld[f, b]:  # the input of this stage at its first message
                held[f, b, 0], held[f, b, 1] = v[0], v[1]
                hasheld[f, b] = True
            for ax in range(2):
                g = fmag[f, b, ax]
                if m == _HOLD:
                    v[ax] = _f.hold_scalar(v[ax], held[f, b, ax], g)
                elif target == _SENSOR:
                    if m == _ADD:
                        v[ax] = _f.sensor_additive_scalar(v[ax], g)
                    elif m == _MUL:
                        v[ax] = _f.sensor_multiplicative_scalar(v[ax], g)
                    else:
                        v[ax] = _f.sensor_drift_scalar(v[ax], g, tk, fstart[f])
                elif m == _ADD:
                    v[ax] = _f.actuator_additive_scalar(v[ax], g, fvmax[f, ax])
                else:
                    v[ax] = _f.actuator_multiplicative_scalar(v[ax], g)

    @njit
    def save(snap, b, th, ps, thd, psd, S, Z, yp, rate, sat, diverged, ring, slots):
        """Run ``b``'s loop state into ``snap[b]`` (layout: :data:`_SNAP`)."""
        snap[b, 0], snap[b, 1], snap[b, 2], snap[b, 3] = th, ps, thd, psd
        for ax in range(2):
            snap[b, 4 + ax], snap[b, 6 + ax] = S[0, ax], S[1, ax]
            snap[b, 8 + ax], snap[b, 10 + ax], snap[b, 12 + ax] = Z[0, ax], Z[1, ax], Z[2, ax]
            snap[b, 14 + ax], snap[b, 16 + ax] = yp[ax], rate[ax]
            snap[b, 18 + ax] = float(sat[b, ax])
            for j in range(slots):
                snap[b, _SNAP + 2 * j + ax] = ring[j, ax]
        snap[b, 20] = 1.0 if diverged[b] else 0.0

    @njit
    def switching(law, G, b, ax, s, z):
        """The switching term ``v(s)`` of a sliding-mode law on one axis."""
        if law == 0:
            return _laws.reaching_law_scalar(G[1, b, ax], s)
        if law == 1:
            return _laws.paper_super_twisting_scalar(G[1, b, ax], G[2, b, ax], s)
        if law == 2:
            return _laws.super_twisting_scalar(G[1, b, ax], z, s)
        return _laws.boundary_layer_scalar(G[1, b, ax], G[2, b, ax], s)

    @njit
    def kernel(
        P, vlim, N, nlim, x0, h, substeps, res, t, dt, reinit, R,
        law, G, ff, dkind, order, dsub, DG, alpha, beta,
        flo, fhi, ftgt, fmod, fstart, fend, fmag, fvmax, held, hasheld,
        delay, slots, src, kfork, ksave, snap, theta, ys, us, sat, diverged, x_end,
    ):  # fmt: skip
        n = t.shape[0]
        nb = x0.shape[1]
        F = (flo, fhi, ftgt, fmod, fstart, fend, fmag, fvmax, held, hasheld)
        kn = terms(N.reshape(13, 1), 0, N[_BP], N[_BY])
        S = np.zeros((2, 2))  # law state per axis: [z or ∫e, s]
        Z = np.zeros((3, 2))  # differentiator state per axis
        yp = np.zeros(2)  # previous sample (filtered difference)
        rate = np.zeros(2)
        y = np.zeros(2)
        yd = np.zeros(2)
        e = np.zeros(2)
        ed = np.zeros(2)
        acc = np.zeros(2)  # the sliding-mode law's requested accelerations
        uc = np.zeros(2)  # the law's raw voltages
        u = np.zeros(2)
        ring = np.zeros((slots, 2))
        for b in range(nb):
            th, ps, thd, psd = x0[0, b], x0[1, b], x0[2, b], x0[3, b]
            ring[:, :] = 0.0
            k0 = 0
            s0 = src[b]
            if s0 >= 0:  # the first kfork samples are run s0's (prefix_plan): copy, then go on
                k0 = kfork[b]
                for k in range(k0):
                    for ax in range(2):
                        theta[k, b, ax] = theta[k, s0, ax]
                        ys[k, b, ax] = ys[k, s0, ax]
                        us[k, b, ax] = us[k, s0, ax]
                th, ps, thd, psd = snap[s0, 0], snap[s0, 1], snap[s0, 2], snap[s0, 3]
                for ax in range(2):
                    S[0, ax], S[1, ax] = snap[s0, 4 + ax], snap[s0, 6 + ax]
                    Z[0, ax], Z[1, ax], Z[2, ax] = (
                        snap[s0, 8 + ax], snap[s0, 10 + ax], snap[s0, 12 + ax]
                    )  # fmt: skip
                    yp[ax], rate[ax] = snap[s0, 14 + ax], snap[s0, 16 + ax]
                    sat[b, ax] = np.int64(snap[s0, 18 + ax])
                    for j in range(slots):
                        ring[j, ax] = snap[s0, _SNAP + 2 * j + ax]
                diverged[b] = snap[s0, 20] > 0.0
            for k in range(k0, n):
                if k == ksave[b]:  # the state at t_k, for the runs that continue from here
                    save(snap, b, th, ps, thd, psd, S, Z, yp, rate, sat, diverged, ring, slots)
                tk = t[k]
                # 1. the plant's damping for the step from t_k (component faults, eqs 49–50)
                bp, by = damping(P, b, tk, F)
                theta[k, b, 0] = th
                theta[k, b, 1] = ps
                # 2. encoder, sensor faults in composition order, guard
                if res[0] > 0.0:
                    y[0] = _m.quantize_scalar(th, res[0])
                    y[1] = _m.quantize_scalar(ps, res[1])
                else:
                    y[0], y[1] = th, ps
                inject(_SENSOR, b, tk, y, F)
                if not (math.isfinite(y[0]) and math.isfinite(y[1])):
                    diverged[b] = True
                    y[0], y[1] = 0.0, 0.0
                ys[k, b, 0] = y[0]
                ys[k, b, 1] = y[1]
                # 3. the controller: differentiator, law, equivalent control, saturation
                d = dt[k]
                if reinit[k]:  # the differentiator and the law start again at this sample
                    S[:, :] = 0.0
                    Z[:, :] = 0.0
                    Z[0, 0], Z[0, 1] = y[0], y[1]
                    yp[0], yp[1] = y[0], y[1]
                    rate[:] = 0.0
                    yd[:] = 0.0
                elif dkind == 0:  # dsub Euler steps of Levant's differentiator
                    hd = d / dsub
                    for _ in range(dsub):
                        for ax in range(2):
                            if order == 1:
                                Z[0, ax], Z[1, ax] = _d.levant1_scalar(
                                    Z[0, ax], Z[1, ax], y[ax], DG[0, b, ax], DG[1, b, ax], hd
                                )
                            else:
                                Z[0, ax], Z[1, ax], Z[2, ax] = _d.levant2_scalar(
                                    Z[0, ax], Z[1, ax], Z[2, ax], y[ax],
                                    DG[0, b, ax], DG[1, b, ax], DG[2, b, ax], hd,
                                )  # fmt: skip
                    yd[0], yd[1] = Z[1, 0], Z[1, 1]
                else:  # the filtered difference
                    for ax in range(2):
                        rate[ax] = _d.filtered_difference_scalar(
                            rate[ax], yp[ax], y[ax], alpha[k, ax], beta[k, ax], d
                        )
                        yp[ax] = y[ax]
                    yd[0], yd[1] = rate[0], rate[1]
                for ax in range(2):  # e = r − y (eq 20), ė = ṙ − ẏ
                    e[ax], ed[ax] = R[k, 0, ax] - y[ax], R[k, 1, ax] - yd[ax]
                if law == 4:  # PID, with the gravity feed-forward of eqs 9–14 at rest
                    for ax in range(2):
                        uc[ax] = _laws.pid_scalar(
                            G[0, b, ax], G[1, b, ax], G[2, b, ax], G[3, b, ax], S[0, ax], e[ax],
                            ed[ax],
                        )  # fmt: skip
                    if ff:
                        g0, g1 = _m.equilibrium_scalar(kn, y[0])
                        uc[0], uc[1] = uc[0] + g0, uc[1] + g1
                    for ax in range(2):
                        S[0, ax] = _laws.pid_integral_scalar(
                            S[0, ax], e[ax], uc[ax], d, G[4, b, ax], G[5, b, ax]
                        )
                else:  # a sliding-mode law: a = c ė + r̈ + v(s), then eqs 27–29
                    for ax in range(2):
                        S[1, ax] = _laws.sliding_variable_scalar(G[0, b, ax], e[ax], ed[ax])
                        v = switching(law, G, b, ax, S[1, ax], S[0, ax])
                        acc[ax] = _laws.acceleration_scalar(G[0, b, ax], ed[ax], R[k, 2, ax], v)
                    uc[0], uc[1] = _m.inverse_at_scalar(kn, y[0], yd[0], yd[1], acc[0], acc[1])
                    if law == 2:  # z after the output, with conditional integration
                        for ax in range(2):
                            S[0, ax] = _laws.super_twisting_integral_scalar(
                                S[0, ax], S[1, ax], uc[ax], d, G[2, b, ax], G[3, b, ax],
                                G[4, b, ax],
                            )  # fmt: skip
                us0 = _m.saturate_scalar(uc[0], nlim[0])
                us1 = _m.saturate_scalar(uc[1], nlim[1])
                if us0 != uc[0]:
                    sat[b, 0] += 1
                if us1 != uc[1]:
                    sat[b, 1] += 1
                us[k, b, 0] = us0
                us[k, b, 1] = us1
                # 4. actuator faults in composition order, transport delay, plant saturation
                u[0], u[1] = us0, us1
                inject(_ACTUATOR, b, tk, u, F)
                if slots > 1:
                    ring[k % slots, 0], ring[k % slots, 1] = u[0], u[1]
                    j = (k - delay[b]) % slots
                    u[0], u[1] = ring[j, 0], ring[j, 1]
                up = _m.saturate_scalar(u[0], vlim[0, b])
                uy = _m.saturate_scalar(u[1], vlim[1, b])
                # 5. the plant to t_{k+1}: the model's RK4 (eqs 7–15), voltage held
                kp = terms(P, b, bp, by)
                t_th, t_ps = _m.torques_scalar(kp, up, uy)
                th, ps, thd, psd = _m.rk4_scalar(kp, th, ps, thd, psd, t_th, t_ps, h, substeps)
            if ksave[b] == n:
                save(snap, b, th, ps, thd, psd, S, Z, yp, rate, sat, diverged, ring, slots)
            x_end[0, b], x_end[1, b], x_end[2, b], x_end[3, b] = th, ps, thd, psd

    numba.config.CACHE_DIR = _saved_dir
    del _saved_dir


_KERNEL = None

#: Arguments of the kernel that are the (n, 2, B) series: compiled for any memory layout, so that
#: a serial run (contiguous) and the parts of a forked split (strided views) share one compile.
_SERIES_ARGS = slice(-6, -3)


_LOCK = threading.Lock()


def _kernel(args):
    """The kernel, compiled once per process for the types of ``args`` (about 4-20 s), or
    loaded from :func:`cache_dir` (well under a second) when compiled so before."""
    global _KERNEL
    with _LOCK:
        if _KERNEL is not None:
            return _KERNEL
        kern = kernel
        sig = [numba.typeof(a) for a in args]
        sig[_SERIES_ARGS] = [t.copy(layout='A') for t in sig[_SERIES_ARGS]]
        kern.compile(tuple(sig))
        kern.disable_compile()  # one version: a type that does not match is a bug here
        _KERNEL = kern
    return _KERNEL


# -- what the kernel can run ---------------------------------------------------------------------
def _law_gains(law, b: int) -> tuple[int, np.ndarray, bool] | None:
    """(law code, gains (6, B, 2) in the order of the law's kernels, gravity feed-forward) or
    None: rows 1– are the arguments of the switching term after row 0, the slope ``c``
    (sliding-mode laws), or the PID's ``kp, ki, kd, i_max, v_max, int_max``."""
    code = _LAW_CODE.get(type(law))
    if code is None:
        return None
    if code == 0:
        rows = [law.surface.c, law.xi]
    elif code == 1:
        rows = [law.surface.c, law._a, law._b]
    elif code == 2:
        rows = [law.surface.c, law.k1, law.k2, law.z_max, law.v_max]
    elif code == 3:
        rows = [law.surface.c, law.xi, law.phi]
    else:
        rows = [law.kp, law.ki, law.kd, law.i_max, law.v_max, law._int_max]
    g = _per_run(rows, 6, b)
    return None if g is None else (code, g, bool(getattr(law, 'gravity_ff', False)))


def _per_run(rows, n: int, b: int) -> np.ndarray | None:
    """Gains ``rows`` (each (2,) or (B, 2)) as one array (n, B, 2), zero-padded; None if one
    does not broadcast to a batch of ``b``."""
    g = np.zeros((n, b, 2))
    for i, row in enumerate(rows):
        try:
            g[i] = np.broadcast_to(np.asarray(row, dtype=float), (b, 2))
        except ValueError:
            return None
    return g


def _diff_gains(diff, b: int):
    """(kind, order, substeps, gains (3, B, 2)) or None; kind 0 Levant, 1 filtered difference."""
    if type(diff) is LevantDifferentiator:
        g = _per_run(diff._g, 3, b)
        return None if g is None else (0, diff.order, diff.substeps, g)
    if type(diff) is FilteredDifference and np.shape(diff.cutoff) == (2,):
        return 1, 1, 1, _per_run((), 3, b)
    return None


def supported(core, groups, size: int | None = None) -> str | None:
    """None if :func:`run` can step this loop (of ``size`` runs, if given), else why not."""
    if numba is None:
        return 'numba is not installed'
    if not available():
        return f'{LOOP_ENV}=numpy'
    if type(core.law) not in _LAW_CODE:
        return f'law {type(core.law).__name__} is not compiled'
    if type(core.differentiator) not in (LevantDifferentiator, FilteredDifference):
        return f'differentiator {type(core.differentiator).__name__} is not compiled'
    if type(core.reference) is not Reference:
        return 'the reference is not a time-only Reference'
    if not core.nominal.terms.scalar:
        return 'the nominal model is batched'
    if size is not None and _law_gains(core.law, size) is None:
        return f'the gains of {core.law.name} do not fit a batch of {size}'
    if size is not None and _diff_gains(core.differentiator, size) is None:
        return f'the differentiator settings do not fit a batch of {size}'
    for g in groups:
        for f in g.faults.faults:
            if f.spec.target not in _TARGET or f.spec.model not in _MODEL:
                return f'{f.spec.target} {f.spec.model} faults are not compiled'
    return None


_REFS: dict = {}  # (the reference's values, n, period_ns) -> ((n, 3, 2), (n, 2))


def _ref_key(ref: Reference) -> tuple:
    """The values that define a :class:`Reference` (equal references: equal profiles)."""
    return tuple(
        tuple(np.asarray(v, dtype=float).tolist()) if isinstance(v, np.ndarray) else v
        for v in (getattr(ref, f.name) for f in dataclasses.fields(ref))
    )


def _reference(core, t: np.ndarray, period_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """``(r, ṙ, r̈)`` per sample, shape (n, 3, 2), and the setpoint (n, 2), from the core's own
    reference (a function of time only): kept for the next batch with an equal reference, as
    a study or a tuner (a new core per candidate) runs many."""
    n = t.shape[0]
    ref = core.reference
    key = (_ref_key(ref), n, int(period_ns))
    hit = _REFS.get(key)
    if hit is not None:
        return hit
    out = np.empty((n, 3, 2))
    sets = np.empty((n, 2))
    for k in range(n):
        r, rd, rdd = ref(float(t[k]))
        out[k, 0], out[k, 1], out[k, 2] = r, rd, rdd
        sets[k] = core._setpoint(float(t[k]), r)
    out.flags.writeable = sets.flags.writeable = False  # shared by the batches that hit
    if len(_REFS) >= 8:
        _REFS.clear()
    _REFS[key] = (out, sets)
    return out, sets


def _faults(groups, b: int):
    """The groups' faults as the kernel's arrays, in composition order (start, then id) per
    group; held values of frozen/stuck faults that already hold one are kept."""
    items = []
    for g in groups:
        for f in sorted(g.faults.faults, key=lambda f: f.order_key):
            items.append((g, f))
    nf = len(items)
    flo = np.zeros(nf, dtype=np.int64)
    fhi = np.zeros(nf, dtype=np.int64)
    ftgt = np.zeros(nf, dtype=np.int64)
    fmod = np.zeros(nf, dtype=np.int64)
    fstart = np.zeros(nf)
    fend = np.zeros(nf)
    fmag = np.zeros((nf, b, 2))
    fvmax = np.zeros((nf, 2))
    held = np.zeros((nf, b, 2))
    hasheld = np.zeros((nf, b), dtype=np.bool_)
    for i, (g, f) in enumerate(items):
        lo, hi = g.rows.start, g.rows.stop
        flo[i], fhi[i] = lo, hi
        ftgt[i], fmod[i] = _TARGET[f.spec.target], _MODEL[f.spec.model]
        fstart[i], fend[i] = f.spec.start, f.spec.end
        fmag[i, lo:hi] = np.broadcast_to(f._mag, (hi - lo, 2))
        fvmax[i] = g.faults.v_max
        if f._held is not None:
            held[i, lo:hi] = np.broadcast_to(f._held, (hi - lo, 2))
            hasheld[i, lo:hi] = True
    return flo, fhi, ftgt, fmod, fstart, fend, fmag, fvmax, held, hasheld, items


def prefix_plan(
    columns, fstart: np.ndarray, flo: np.ndarray, fhi: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which runs of a batch can start from another run's state instead of from ``t_0``.

    Two runs with the same inputs (plant, limits, start state, gains, differentiator gains,
    delay: the rows of every array of ``columns``, whose first axis is the run) are the same
    loop, sample for sample, until the first of their faults starts: every fault model acts
    only for ``start <= t_k < end`` (kernel ``inject`` and the damping of step 1), and the rest
    of the loop is a function of these inputs and of time. So run ``b`` copies the first
    ``kfork[b]`` samples of the earliest run ``src[b]`` with the same inputs and continues from
    its state at ``t_kfork`` (saved there, ``ksave``): bit for bit the loop it would have run
    (``test/robustness/test_compiled.py`` checks against the NumPy loop). Faults start at 25 s
    of 50 s in the studies, so a fault-free run and six faulted ones on the same plant cost
    four runs instead of seven.

    Args:
        columns: arrays whose axis 0 is the run (B, ...).
        fstart, flo, fhi: start time (s) and row range of each fault (the kernel's arrays).
        t: (n,) sample times, s.

    Returns:
        ``(src, kfork, ksave)``, shape (B,) int64: the run to copy (−1: none), the samples
        copied, and the sample at which a run's state is saved for others (n + 1: never).
    """
    n = t.shape[0]
    b = columns[0].shape[0]
    first = np.full(b, np.inf)  # the earliest start of a fault of each run
    for lo, hi, start in zip(flo, fhi, fstart):
        first[lo:hi] = np.minimum(first[lo:hi], start)
    src = np.full(b, -1, dtype=np.int64)
    kfork = np.zeros(b, dtype=np.int64)
    ksave = np.full(b, n + 1, dtype=np.int64)
    rows = np.concatenate([np.asarray(c, dtype=float).reshape(b, -1) for c in columns], axis=1)
    seen: dict[bytes, int] = {}
    for i in range(b):
        key = rows[i].tobytes()
        j = seen.setdefault(key, i)
        if j == i:
            continue
        k = int(np.searchsorted(t, min(first[i], first[j]), side='left'))
        if k > 1:
            src[i], kfork[i] = j, k
            ksave[j] = min(ksave[j], k)
    forked = src >= 0
    kfork[forked] = ksave[src[forked]]  # one saved state per source: the earliest fork
    return src, kfork, ksave


def run(
    p0,
    core,
    period_ns: int,
    n: int,
    substeps: int,
    counts_per_rev,
    groups,
    x0,
    series,
    delays=None,
    share: bool = True,
):
    """The loop of :func:`heli_robustness.batch._loop` (same arguments), compiled.

    ``share``: runs with the same inputs start from the state of the first of them where their
    faults have not begun yet (:func:`prefix_plan`); the result is the same, bit for bit.

    The caller checked :func:`supported`. Returns ``(r, r_tracked, saturated, diverged, x_end)``
    with the series written into ``series`` (``(theta, y, u)``, each (n, B, 2)). As the NumPy
    loop, the core is reset and frozen/stuck faults keep the value they first held.
    """
    b = x0.shape[0]
    core.reset()
    dt_s = period_ns * 1e-9
    t = (np.arange(n) * period_ns) * 1e-9
    dt = np.zeros(n)
    reinit = np.zeros(n, dtype=np.bool_)
    last = None
    for k in range(n):  # ControllerCore.update's interval and re-initialisation
        tk = float(t[k])
        if last is None or tk < last or tk - last > core.gap:
            reinit[k] = True
        else:
            dt[k] = tk - last
        last = tk
    refs, sets = _reference(core, t, period_ns)
    code, gains, ff = _law_gains(core.law, b)
    dkind, order, dsub, dg = _diff_gains(core.differentiator, b)
    alpha = np.zeros((n, 2))
    beta = np.zeros((n, 2))
    if dkind == 1:  # α = exp(−ω_c dt) by NumPy, as FilteredDifference forms it
        for d in np.unique(dt[dt > 0]):
            a = np.exp(-core.differentiator.cutoff * float(d))
            alpha[dt == d], beta[dt == d] = a, 1.0 - a
    k = p0.terms
    plant = np.stack(
        [np.broadcast_to(np.asarray(getattr(k, f), dtype=float), (b,)) for f in TERMS]
    )
    vlim = np.ascontiguousarray(np.broadcast_to(k.v_hi, (b, 2)).T)
    nk = core.nominal.terms
    nominal = np.array([float(getattr(nk, f)) for f in TERMS])
    nlim = np.array([float(core.nominal.v_max_p), float(core.nominal.v_max_y)])
    res = (
        np.zeros(2)
        if counts_per_rev is None
        else np.broadcast_to(2.0 * np.pi / np.asarray(counts_per_rev, dtype=float), (2,)).copy()
    )
    flo, fhi, ftgt, fmod, fstart, fend, fmag, fvmax, held, hasheld, items = _faults(groups, b)
    d = np.zeros(b, dtype=np.int64) if delays is None else np.asarray(delays, dtype=np.int64)
    slots = int(d.max()) + 1 if np.any(d) else 1
    theta, ys, us = series  # (n, B, 2), any layout (run-major is the fast one)
    sat = np.zeros((b, 2), dtype=np.int64)
    diverged = np.zeros(b, dtype=np.bool_)
    x_end = np.empty((4, b))
    if share:
        columns = (plant.T, vlim.T, x0, np.moveaxis(gains, 1, 0), np.moveaxis(dg, 1, 0), d)
        src, kfork, ksave = prefix_plan(columns, fstart, flo, fhi, t)
    else:
        src = np.full(b, -1, dtype=np.int64)
        kfork = np.zeros(b, dtype=np.int64)
        ksave = np.full(b, n + 1, dtype=np.int64)
    snap = np.zeros((b if np.any(src >= 0) else 1, _SNAP + 2 * slots))
    args = (
        plant, vlim, nominal, nlim, np.ascontiguousarray(x0.T), float(dt_s / substeps),
        int(substeps), res, t, dt, reinit, refs, int(code), gains, bool(ff), int(dkind),
        int(order), int(dsub), dg, alpha, beta,
        flo, fhi, ftgt, fmod, fstart, fend, fmag, fvmax, held, hasheld, d, int(slots),
        src, kfork, ksave, snap, theta, ys, us, sat, diverged, x_end,
    )  # fmt: skip
    _kernel(args)(*args)
    for i, (g, f) in enumerate(items):  # the held values, as the NumPy loop leaves them
        lo, hi = g.rows.start, g.rows.stop
        if f._held is None and fmod[i] == _HOLD and hasheld[i, lo:hi].all():
            f._held = held[i, lo:hi].copy()
    return sets.copy(), refs[:, 0].copy(), sat, diverged, np.ascontiguousarray(x_end.T)
