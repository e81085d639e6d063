"""The sim's per-step path as it was before the one-state fast paths (issue 22), kept verbatim
as the reference the fast paths must equal bit for bit (test/sim/test_sim_fast_path.py,
test/model/test_fast_paths.py). Copied from commit 95ba07c:

* :class:`OldPlant`: ``heli_model.plant.Plant.step`` and ``Plant.reading`` (saturate, then
  ``rk4_step``'s one-state path, then ``quantize``), the rest inherited;
* :func:`old_body_rates`, :func:`old_specific_force`, :func:`old_measure`: ``heli_model.imu``'s
  array path (``ImuModel.measure`` with ``truth``);
* :func:`old_sample_to_cdr`: ``heli_common.wire.imu_msg.sample_to_cdr``;
* :class:`OldSampleEncoder`: ``heli_sim_node.outputs.SampleEncoder``.

The functions they call that the fast paths do not replace (``saturate``, ``rk4_step``,
``quantize``, ``dynamics``, ``encode_*``) are the library's own.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from heli_common.contract import graph
from heli_common.wire.cdr import encode_clock, encode_imu, encode_joint_state
from heli_model.imu import ImuModel, ImuSample
from heli_model.model import dynamics, quantize, rk4_step, saturate
from heli_model.plant import Plant
from heli_sim_node.outputs import SampleBytes


class OldPlant(Plant):
    """:class:`Plant` with the old ``step`` and ``reading``."""

    def step(self, u: Sequence[float], w: Sequence[float] | None = None) -> np.ndarray:
        if len(u) != 2 or not (math.isfinite(u[0]) and math.isfinite(u[1])):
            msg = f'voltages must be two finite numbers, got {list(u)}'
            raise ValueError(msg)
        if w is not None:
            if len(w) != 2 or not (math.isfinite(w[0]) and math.isfinite(w[1])):
                msg = f'torques must be two finite numbers, got {list(w)}'
                raise ValueError(msg)
            if w[0] == 0.0 and w[1] == 0.0:
                w = None
        applied = saturate(self.params, u)
        if self.end_stops is None:
            self.x = rk4_step(self.params, self.x, applied, self.dt, w=w, substeps=self.substeps)
        else:
            h = self.dt / self.substeps
            x = self.x
            for _ in range(self.substeps):
                x = self.end_stops.apply(rk4_step(self.params, x, applied, h, w=w))
            self.x = x
        self.k += 1
        self.applied = applied
        return applied

    def reading(self) -> np.ndarray:
        return quantize(self.x[:2], self.counts_per_rev)


def old_body_rates(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    th, thd, psd = x[..., 0], x[..., 2], x[..., 3]
    return np.stack([-psd * np.sin(th), thd, psd * np.cos(th)], axis=-1)


def old_body_angular_acceleration(x, acc) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    acc = np.asarray(acc, dtype=float)
    th, thd, psd = x[..., 0], x[..., 2], x[..., 3]
    thdd, psdd = acc[..., 0], acc[..., 1]
    s, c = np.sin(th), np.cos(th)
    return np.stack([-psdd * s - psd * thd * c, thdd, psdd * c - psd * thd * s], axis=-1)


def old_specific_force(x, g: float, lever_arm=None, acc=None) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    th = x[..., 0]
    f = np.stack([g * np.sin(th), np.zeros_like(th), -g * np.cos(th)], axis=-1)
    if lever_arm is None or not np.any(lever_arm):
        return f
    rho = np.asarray(lever_arm, dtype=float)
    w = old_body_rates(x)
    wdot = old_body_angular_acceleration(x, acc) if acc is not None else np.zeros_like(w)
    return f + np.cross(wdot, rho) + np.cross(w, np.cross(w, rho))


def old_measure(model: ImuModel, x, acc=None) -> ImuSample:
    """``ImuModel.measure`` (with ``truth``) as it was; draws from ``model.rng``."""
    p = model.params
    arm = p.lever_arm if p.centripetal else None
    true = ImuSample(old_body_rates(x), old_specific_force(x, p.g, arm, acc))
    shape = true.gyro.shape
    gyro = true.gyro + p.gyro_bias + p.gyro_noise * model.rng.standard_normal(shape)
    accel = true.accel + p.accel_bias + p.accel_noise * model.rng.standard_normal(shape)
    return ImuSample(gyro, accel)


def _diagonal(variances) -> tuple[float, ...]:
    v = [float(x) for x in variances]
    return (v[0], 0.0, 0.0, 0.0, v[1], 0.0, 0.0, 0.0, v[2])


_NO_ORIENTATION = ((0.0, 0.0, 0.0, 1.0), (-1.0,) + (0.0,) * 8)


def old_sample_to_cdr(
    model: ImuModel, stamp_ns: int, x, acc=None, frame_id: str = 'heli_body_frd'
) -> bytes:
    g, a = (np.asarray(v, dtype=float).reshape(3) for v in old_measure(model, x, acc))
    p = model.params
    return encode_imu(
        stamp_ns,
        frame_id,
        *_NO_ORIENTATION,
        g.tolist(),
        _diagonal(p.gyro_noise**2),
        a.tolist(),
        _diagonal(p.accel_noise**2),
    )


class OldSampleEncoder:
    """``SampleEncoder`` as it was (with :func:`old_sample_to_cdr`)."""

    def __init__(self, imu: ImuModel | None, clock: bool) -> None:
        self.imu = imu
        self.clock = clock
        self._imu_bytes: bytes | None = None
        self._imu_ns = -1

    def encode(self, s, with_imu: bool) -> SampleBytes:
        t_ns = s.t_ns
        imu = None
        if with_imu and self.imu is not None:
            if self._imu_bytes is None or self._imu_ns != t_ns:
                acc = (
                    dynamics(s.params, s.x, s.applied)[2:] if self.imu.needs_acceleration else None
                )
                self._imu_bytes, self._imu_ns = old_sample_to_cdr(self.imu, t_ns, s.x, acc), t_ns
            imu = self._imu_bytes
        reading, x, u = s.reading, s.x, s.applied
        return SampleBytes(
            encode_clock(t_ns) if self.clock else None,
            imu,
            encode_joint_state(t_ns, graph.JOINT_NAMES, (float(reading[0]), float(reading[1]))),
            encode_joint_state(
                t_ns,
                graph.JOINT_NAMES,
                (float(x[0]), float(x[1])),
                (float(x[2]), float(x[3])),
                (float(u[0]), float(u[1])),
            ),
        )
