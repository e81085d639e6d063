"""Serialized (CDR) form of the loop's messages, for raw publishers and subscriptions.

Building a rosidl Python message and converting it to C costs more per hop than the rest of a
node's work (``benchmarks/results.md``); the lockstep loop moves seven messages per control step.
The nodes publish and take the loop topics as bytes instead, encoded and decoded here with
``struct``: JointState, MotorVoltages, ControllerState, sensor_msgs/Imu and rosgraph_msgs/Clock, in
the little-endian XCDR1 layout rmw_fastrtps uses (4-byte encapsulation header, then primitives
aligned to their size from the start of the body). ``test/workspace/test_cdr.py`` checks every
codec against ``rclpy.serialization`` both ways. No rclpy import here.

The ``*_layout`` functions give the byte offsets of one message's fields, for readers that
decode many messages of one layout at once as NumPy columns (the bag reader, heli_score).
"""

from __future__ import annotations

import math
import struct
from typing import NamedTuple, Sequence

from heli_common.contract.errors import MalformedMessage
from heli_common.contract.graph import CONTROLLER_STATE_PAIRS

__all__ = [
    'JointStateData',
    'MotorVoltagesData',
    'decode_joint_state',
    'encode_joint_state',
    'decode_motor_voltages',
    'encode_motor_voltages',
    'encode_controller_state',
    'encode_clock',
    'Layout',
    'joint_state_layout',
    'motor_voltages_layout',
    'controller_state_layout',
    'ImuData',
    'decode_imu',
    'encode_imu',
]

_ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR_LE, options 0
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_F64_PAIR = struct.Struct('<2d')
_PAIRS = struct.Struct('<22d?7xd')  # the pairs, saturated, padding, measurement_age
#: MotorVoltages with an empty frame_id: encapsulation, stamp, string length 1 and its NUL,
#: padding to 8, pitch, yaw
_NO_FRAME = b'\x01\x00\x00\x00\x00'
_MV_NO_FRAME = struct.Struct('<4xiI5x3x2d')
_MV_SIZE = _MV_NO_FRAME.size


class JointStateData(NamedTuple):
    """A decoded sensor_msgs/JointState (sequences as tuples)."""

    stamp_ns: int
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class ImuData(NamedTuple):
    """A decoded sensor_msgs/Imu (vectors and row-major 3x3 covariances as tuples)."""

    stamp_ns: int
    frame_id: str
    orientation: tuple[float, ...]  # quaternion x, y, z, w
    orientation_covariance: tuple[float, ...]
    angular_velocity: tuple[float, ...]  # rad/s
    angular_velocity_covariance: tuple[float, ...]
    linear_acceleration: tuple[float, ...]  # m/s²
    linear_acceleration_covariance: tuple[float, ...]


#: sensor_msgs/Imu after the header: 4 + 9 + 3 + 9 + 3 + 9 float64
#: (quaternion, vectors, covariances)
_IMU = struct.Struct('<37d')
_IMU_SPLIT = (4, 9, 3, 9, 3, 9)


class MotorVoltagesData(NamedTuple):
    """A decoded heli_interfaces/MotorVoltages (volts)."""

    stamp_ns: int
    frame_id: str
    pitch: float
    yaw: float


#: float64 arrays by length (the loop's are 2 long: one Struct each, not one per message)
_DOUBLES: dict[int, struct.Struct] = {}


def _doubles(count: int) -> struct.Struct:
    fmt = _DOUBLES.get(count)
    if fmt is None:
        fmt = struct.Struct(f'<{count}d')
        if len(_DOUBLES) < 64:
            _DOUBLES[count] = fmt
    return fmt


def _pad(n: int, align: int) -> int:
    return -n % align


def _string(text: str, at: int) -> bytes:
    """CDR string at body offset ``at`` (aligned to 4 first): length with NUL, bytes, NUL."""
    raw = text.encode()
    return b'\x00' * _pad(at, 4) + _U32.pack(len(raw) + 1) + raw + b'\x00'


def _header(stamp_ns: int, frame_id: str) -> bytes:
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return _STAMP.pack(sec, nsec) + _string(frame_id, 8)


class _Reader:
    """Sequential CDR reader over one message body; every overrun is a MalformedMessage."""

    __slots__ = ('b', 'o')

    def __init__(self, data: bytes) -> None:
        if len(data) < 12 or data[:2] != b'\x00\x01':
            raise MalformedMessage('not a little-endian CDR message')
        self.b = memoryview(data)[4:]
        self.o = 0

    def _take(self, fmt: struct.Struct, align: int):
        self.o += _pad(self.o, align)
        try:
            out = fmt.unpack_from(self.b, self.o)
        except struct.error as err:
            raise MalformedMessage(f'truncated message ({err})') from None
        self.o += fmt.size
        return out

    def u32(self) -> int:
        return self._take(_U32, 4)[0]

    def align(self, align: int) -> int:
        """Skip the padding before a primitive of size ``align``; the body offset after it."""
        self.o += _pad(self.o, align)
        return self.o

    def skip(self, nbytes: int) -> None:
        if self.o + nbytes > len(self.b):
            raise MalformedMessage('truncated message')
        self.o += nbytes

    def string(self) -> str:
        n = self.u32()
        end = self.o + n
        if n == 0 or end > len(self.b):
            raise MalformedMessage('bad string length')
        try:
            text = bytes(self.b[self.o : end - 1]).decode()
        except UnicodeDecodeError as err:
            raise MalformedMessage(f'string is not UTF-8 ({err})') from None
        self.o = end
        return text

    def doubles(self, count: int | None = None) -> tuple[float, ...]:
        if count is None:
            count = self.u32()
        if count == 0:
            return ()
        if count > len(self.b):
            raise MalformedMessage('bad sequence length')
        return self._take(_doubles(count), 8)

    def header(self) -> tuple[int, str]:
        sec, nsec = self._take(_STAMP, 4)
        return sec * 1_000_000_000 + nsec, self.string()

    def header_stamp(self) -> int:
        """The header's stamp, ns, leaving the offset as it is (a caller that knows the
        frame_id's bytes skips them itself)."""
        sec, nsec = _STAMP.unpack_from(self.b, 0)
        return sec * 1_000_000_000 + nsec


#: the frame_id and joint names of the JointState last decoded, as the bytes of the body after
#: the stamp (a decoder that meets the same bytes again skips parsing the strings: the loop's
#: messages all carry the same ones), with what they say
_JS_SEEN: tuple[bytes, str, tuple[str, ...]] | None = None
#: the same for encoding, by (frame_id, names); bounded, the loop uses one or two
_JS_HEADS: dict[tuple[str, tuple[str, ...]], bytes] = {}


def decode_joint_state(data: bytes) -> JointStateData:
    """sensor_msgs/JointState from its serialized form.

    Raises:
        MalformedMessage: not CDR little-endian, truncated, or inconsistent lengths.
    """
    global _JS_SEEN
    r = _Reader(data)
    seen = _JS_SEEN
    if seen is not None and data[12 : 12 + len(seen[0])] == seen[0]:  # right after the stamp
        head, frame_id, names = seen
        stamp_ns = r.header_stamp()
        r.o = 8 + len(head)
    else:
        stamp_ns, frame_id = r.header()
        count = r.u32()
        if count > len(r.b):
            raise MalformedMessage('bad name count')
        names = tuple(r.string() for _ in range(count))
        _JS_SEEN = (bytes(r.b[8 : r.o]), frame_id, names)
    return JointStateData(stamp_ns, frame_id, names, r.doubles(), r.doubles(), r.doubles())


def _js_head(frame_id: str, name: Sequence[str]) -> bytes:
    """A JointState body's frame_id and names, after the stamp (at body offset 8)."""
    key = (frame_id, name if isinstance(name, tuple) else tuple(name))
    head = _JS_HEADS.get(key)
    if head is None:
        body = bytearray(8) + _string(frame_id, 8)
        body += b'\x00' * _pad(len(body), 4) + _U32.pack(len(name))
        for n in name:
            body += _string(n, len(body))
        head = bytes(body[8:])
        if len(_JS_HEADS) < 64:
            _JS_HEADS[key] = head
    return head


def encode_joint_state(
    stamp_ns: int,
    name: Sequence[str],
    position: Sequence[float],
    velocity: Sequence[float] = (),
    effort: Sequence[float] = (),
    frame_id: str = '',
) -> bytes:
    """Serialized sensor_msgs/JointState."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    body = bytearray(_STAMP.pack(sec, nsec) + _js_head(frame_id, name))
    for seq in (position, velocity, effort):
        body += b'\x00' * _pad(len(body), 4) + _U32.pack(len(seq))
        if seq:
            body += b'\x00' * _pad(len(body), 8) + _doubles(len(seq)).pack(*seq)
    return _ENCAPSULATION + bytes(body)


def decode_motor_voltages(data: bytes) -> MotorVoltagesData:
    """heli_interfaces/MotorVoltages from its serialized form (values unchecked: may be NaN).

    Raises:
        MalformedMessage: not CDR little-endian or truncated.
    """
    if len(data) == _MV_SIZE and data[12:17] == _NO_FRAME and data[:2] == b'\x00\x01':
        # the loop's: an empty frame_id, so the voltages are at a fixed offset
        sec, nsec, pitch, yaw = _MV_NO_FRAME.unpack(data)
        return MotorVoltagesData(sec * 1_000_000_000 + nsec, '', pitch, yaw)
    r = _Reader(data)
    stamp_ns, frame_id = r.header()
    pitch, yaw = r._take(_F64_PAIR, 8)
    return MotorVoltagesData(stamp_ns, frame_id, pitch, yaw)


def encode_motor_voltages(stamp_ns: int, pitch: float, yaw: float, frame_id: str = '') -> bytes:
    """Serialized heli_interfaces/MotorVoltages."""
    head = _header(stamp_ns, frame_id)
    return _ENCAPSULATION + head + b'\x00' * _pad(len(head), 8) + _F64_PAIR.pack(pitch, yaw)


def _state_head(frame_id: str, law: str) -> bytes:
    """A ControllerState body's frame_id and law, after the stamp, padded to its pairs."""
    key = (frame_id, law)
    head = _CS_HEADS.get(key)
    if head is None:
        body = _header(0, frame_id)
        body += _string(law, len(body))
        head = bytes(body[8:]) + b'\x00' * _pad(len(body), 8)
        if len(_CS_HEADS) < 64:
            _CS_HEADS[key] = head
    return head


#: ControllerState heads by (frame_id, law): the loop sends one or two
_CS_HEADS: dict[tuple[str, str], bytes] = {}


def encode_controller_state(
    stamp_ns: int,
    frame_id: str,
    law: str,
    pairs: Sequence[Sequence[float]],
    saturated: bool,
    measurement_age: float = math.nan,
) -> bytes:
    """Serialized heli_interfaces/ControllerState.

    ``pairs`` in :data:`heli_common.contract.graph.CONTROLLER_STATE_PAIRS` order, each two
    numbers (a tuple, or an array whose ``tolist`` gives them).

    Raises:
        struct.error: not 11 pairs of two numbers.
    """
    flat: list = []
    for p in pairs:  # an array's two values in one call
        tolist = getattr(p, 'tolist', None)
        flat += tolist() if tolist is not None else p
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return (
        _ENCAPSULATION
        + _STAMP.pack(sec, nsec)
        + _state_head(frame_id, law)
        + _PAIRS.pack(*flat, bool(saturated), float(measurement_age))
    )


def decode_imu(data: bytes) -> ImuData:
    """sensor_msgs/Imu from its serialized form (values unchecked: may be NaN).

    Raises:
        MalformedMessage: not CDR little-endian or truncated.
    """
    r = _Reader(data)
    stamp_ns, frame_id = r.header()
    values = r._take(_IMU, 8)
    parts, i = [], 0
    for n in _IMU_SPLIT:
        parts.append(values[i : i + n])
        i += n
    return ImuData(stamp_ns, frame_id, *parts)


def encode_imu(
    stamp_ns: int,
    frame_id: str,
    orientation: Sequence[float],
    orientation_covariance: Sequence[float],
    angular_velocity: Sequence[float],
    angular_velocity_covariance: Sequence[float],
    linear_acceleration: Sequence[float],
    linear_acceleration_covariance: Sequence[float],
) -> bytes:
    """Serialized sensor_msgs/Imu (orientation as a quaternion x, y, z, w)."""
    head = _header(stamp_ns, frame_id)
    return (
        _ENCAPSULATION
        + head
        + b'\x00' * _pad(len(head), 8)
        + _IMU.pack(
            *orientation,
            *orientation_covariance,
            *angular_velocity,
            *angular_velocity_covariance,
            *linear_acceleration,
            *linear_acceleration_covariance,
        )
    )


def encode_clock(stamp_ns: int) -> bytes:
    """Serialized rosgraph_msgs/Clock."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return _ENCAPSULATION + _STAMP.pack(sec, nsec)


class Layout(NamedTuple):
    """Where one serialized message keeps its fields (offsets into the body, after the
    4-byte encapsulation header).

    ``fields``: name -> (offset, count) of float64 values; ``keys``: (offset, nbytes) ranges
    that another message must share byte for byte to have the same layout (string and
    sequence lengths, joint names); ``names``: JointState joint names; ``law``:
    ControllerState law.
    """

    fields: dict[str, tuple[int, int]]
    keys: tuple[tuple[int, int], ...]
    names: tuple[str, ...] = ()
    law: str = ''


def _layout_header(r: _Reader, keys: list) -> None:
    r._take(_STAMP, 4)
    keys.append((r.align(4), 4))  # frame_id length (its text may differ)
    r.string()


def joint_state_layout(data: bytes) -> Layout:
    """:class:`Layout` of a serialized sensor_msgs/JointState.

    Raises:
        MalformedMessage: not CDR little-endian or truncated.
    """
    r, keys = _Reader(data), []
    _layout_header(r, keys)
    keys.append((r.align(4), 4))
    count = r.u32()
    names = []
    for _ in range(count):
        at = r.align(4)
        n = _U32.unpack_from(r.b, at)[0] if at + 4 <= len(r.b) else 0
        keys.append((at, 4 + n))
        names.append(r.string())
    fields = {}
    for name in ('position', 'velocity', 'effort'):
        keys.append((r.align(4), 4))
        c = r.u32()
        if c:
            r.align(8)
        fields[name] = (r.o, c)
        r.skip(8 * c)
    return Layout(fields, tuple(keys), tuple(names))


def motor_voltages_layout(data: bytes) -> Layout:
    """:class:`Layout` of a serialized heli_interfaces/MotorVoltages.

    Raises:
        MalformedMessage: not CDR little-endian or truncated.
    """
    r, keys = _Reader(data), []
    _layout_header(r, keys)
    o = r.align(8)
    return Layout({'pitch': (o, 1), 'yaw': (o + 8, 1)}, tuple(keys))


def controller_state_layout(data: bytes) -> Layout:
    """:class:`Layout` of a serialized heli_interfaces/ControllerState.

    Raises:
        MalformedMessage: not CDR little-endian, truncated, or shorter than this definition
            (e.g. a bag written with an older ControllerState without ``setpoint``).
    """
    r, keys = _Reader(data), []
    _layout_header(r, keys)
    keys.append((r.align(4), 4))  # law length
    law = r.string()
    o = r.align(8)
    fields = {}
    for name in CONTROLLER_STATE_PAIRS:
        fields[name] = (o, 2)
        o += 16
    if len(r.b) < o + 1:  # not even the ``saturated`` byte after the pairs
        raise MalformedMessage('controller_state layout differs from heli_interfaces')
    return Layout(fields, tuple(keys), law=law)
