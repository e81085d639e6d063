"""The bytes the sim publishes for one sample of :class:`.loop.SimLoop` (no rclpy).

Serialized directly with :mod:`heli_common.wire.cdr`: the loop's hot path builds no rosidl
message. Order of one sample: ``/clock`` (lockstep), ``/heli/imu_raw`` (before the encoders, so
a consumer pairing by stamp has it first), ``/heli/joint_states``, ``/heli/ground_truth``.
"""

from __future__ import annotations

from typing import NamedTuple

from heli_common.contract import graph
from heli_common.wire.cdr import encode_clock, encode_joint_state
from heli_common.wire.imu_msg import sample_to_cdr
from heli_model.imu import ImuModel
from heli_model.model import dynamics
from heli_sim_node.loop import Sample

__all__ = ['SampleBytes', 'SampleEncoder']


class SampleBytes(NamedTuple):
    """One sample's messages, serialized; ``None`` where that topic is not published."""

    clock: bytes | None
    imu: bytes | None
    joint_states: bytes
    ground_truth: bytes


class SampleEncoder:
    """Serializes samples; keeps the IMU draw of the last stamp, so a re-published sample
    (lockstep's sample 0, before the loop closes) carries the same noise, not a new draw."""

    def __init__(self, imu: ImuModel | None, clock: bool) -> None:
        self.imu = imu
        self.clock = clock
        self._imu_bytes: bytes | None = None
        self._imu_ns = -1

    def encode(self, s: Sample, with_imu: bool) -> SampleBytes:
        """The messages of sample ``s`` (``with_imu``: the IMU is read now; eqs 9-15 give the
        accelerations when the IMU model needs them)."""
        t_ns = s.t_ns
        imu = None
        if with_imu and self.imu is not None:
            if self._imu_bytes is None or self._imu_ns != t_ns:
                acc = (
                    dynamics(s.params, s.x, s.applied)[2:] if self.imu.needs_acceleration else None
                )
                self._imu_bytes, self._imu_ns = sample_to_cdr(self.imu, t_ns, s.x, acc), t_ns
            imu = self._imu_bytes
        # one .tolist() per array: the same Python floats as float() of each element
        th, ps, thd, psd = s.x.tolist()
        names = graph.JOINT_NAMES
        return SampleBytes(
            encode_clock(t_ns) if self.clock else None,
            imu,
            encode_joint_state(t_ns, names, tuple(s.reading.tolist())),
            encode_joint_state(t_ns, names, (th, ps), (thd, psd), tuple(s.applied.tolist())),
        )
