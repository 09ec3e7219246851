"""The loop's messages as serialized bytes, written and read in place (no rclpy message objects).

rclpy's conversion of a message into Python objects and back is most of a node's Python time
per sample at 400 Hz: a whole Odometry (two strings, two poses with 6x6 covariances) cost
~250 us to decode on this machine (load 8), and building one for each reference sample was
half the trajectory node's CPU (cProfile of a real-time run). The wire stays the same: these
are the bytes rclpy would send (XCDR1, the encoding ROS 2 uses: the 4-byte encapsulation
header, then the body, each primitive aligned to its size relative to the body's start);
``test/test_cdr.py`` checks them against rclpy's own serialization. A publisher takes them
as they are (``Publisher.publish(bytes)``); a raw subscription hands them over. Big-endian or
malformed data: the readers give None (the caller deserializes the ordinary way).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

_LE = (b"\x00\x01", b"\x00\x03")  # CDR_LE, PL_CDR_LE
_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR_LE, no options
_HEAD = struct.Struct("<iII")  # header.stamp.sec, .nanosec, len(header.frame_id)
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_F64X2 = struct.Struct("<2d")
_POSE_DOUBLES = 7 + 36  # pose.pose (position, orientation) + pose.covariance
_NS = 1_000_000_000


class _Writer:
    """An XCDR1 little-endian body being written (offsets relative to the body)."""

    def __init__(self) -> None:
        self.body = bytearray()

    def align(self, n: int) -> None:
        self.body.extend(bytes(-len(self.body) % n))

    def u32(self, v: int) -> int:
        self.align(4)
        at = len(self.body)
        self.body.extend(_U32.pack(v))
        return at

    def string(self, s: str) -> None:
        data = s.encode()
        self.u32(len(data) + 1)
        self.body.extend(data + b"\x00")

    def doubles(self, values: Sequence[float]) -> int:
        """Fixed-size doubles (no count); returns the offset of the first."""
        self.align(8)
        at = len(self.body)
        self.body.extend(struct.pack(f"<{len(values)}d", *values))
        return at

    def double_seq(self, values: Sequence[float]) -> int:
        self.u32(len(values))
        return self.doubles(values) if values else len(self.body)

    def header(self, frame_id: str) -> None:
        self.body.extend(bytes(8))  # the stamp: written per message at offset 0
        self.string(frame_id)

    def bytes(self) -> bytes:
        return _ENCAPSULATION + bytes(self.body)


class JointStateBytes:
    """sensor_msgs/JointState with fixed names and fixed lengths of position, velocity and
    effort: one template, each message only its stamp and values written."""

    def __init__(self, names: Sequence[str], n_position: int, n_velocity: int = 0,
                 n_effort: int = 0, frame_id: str = "") -> None:
        w = _Writer()
        w.header(frame_id)
        w.u32(len(names))
        for n in names:
            w.string(n)
        offs = [w.double_seq([0.0] * n) + 4 for n in (n_position, n_velocity, n_effort)]
        self.template = w.bytes()
        self._parts = [(struct.Struct(f"<{n}d"), off) for n, off in
                       zip((n_position, n_velocity, n_effort), offs, strict=True) if n]

    def pack(self, stamp_ns: int, *values: Sequence[float]) -> bytes:
        """The message stamped ``stamp_ns`` with position, velocity, effort = ``values``
        (as many as are not empty)."""
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, 4, stamp_ns // _NS, stamp_ns % _NS)
        for (fmt, off), vals in zip(self._parts, values, strict=True):
            fmt.pack_into(buf, off, *vals)
        return bytes(buf)


class OdometryBytes:
    """nav_msgs/Odometry with fixed frames, covariances zero: stamp, planar pose and [v, w]."""

    def __init__(self, frame_id: str, child_frame_id: str) -> None:
        w = _Writer()
        w.header(frame_id)
        w.string(child_frame_id)
        self._pose = w.doubles([0.0] * _POSE_DOUBLES) + 4
        self._twist = w.doubles([0.0] * (6 + 36)) + 4
        self.template = w.bytes()

    def pack(self, stamp_ns: int, x: float, y: float, qz: float, qw: float, v: float,
             w: float) -> bytes:
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, 4, stamp_ns // _NS, stamp_ns % _NS)
        _F64X2.pack_into(buf, self._pose, x, y)  # position.x, .y
        _F64X2.pack_into(buf, self._pose + 40, qz, qw)  # orientation.z, .w
        _F64.pack_into(buf, self._twist, v)  # twist.linear.x
        _F64.pack_into(buf, self._twist + 40, w)  # twist.angular.z
        return bytes(buf)


def float64_multi_array(label: str, data: Sequence[float]) -> bytes:
    """std_msgs/Float64MultiArray with one dimension (``label``, size = stride = len(data)),
    data_offset 0."""
    text = label.encode()
    n = len(data)
    o = 8 + len(text) + 1  # dim count, label length, label and its NUL
    pad4 = -o % 4
    o += pad4 + 16  # size, stride, data_offset, the data's count
    pad8 = -o % 8 if n else 0
    return b"".join((_ENCAPSULATION, _U32.pack(1), _U32.pack(len(text) + 1), text, b"\x00",
                     bytes(pad4), struct.pack("<4I", n, n, 0, n), bytes(pad8),
                     struct.pack(f"<{n}d", *data)))


# --- reading ----------------------------------------------------------------------------------

def odometry_rates(raw: bytes) -> tuple[int, float, float] | None:
    """(header stamp in ns, twist.twist.linear.x, twist.twist.angular.z) of a serialized
    Odometry, or None if it is not little-endian CDR or is too short."""
    if len(raw) < 16 or raw[:2] not in _LE:
        return None
    try:
        sec, nsec, n = _HEAD.unpack_from(raw, 4)
        o = (12 + n + 3) & ~3  # child_frame_id's length, 4-aligned (body offsets)
        (m,) = _U32.unpack_from(raw, 4 + o)
        o = ((o + 4 + m + 7) & ~7) + 8 * _POSE_DOUBLES  # twist.twist.linear.x (8-aligned)
        (v,) = _F64.unpack_from(raw, 4 + o)
        (w,) = _F64.unpack_from(raw, 4 + o + 40)  # angular.z: 5 doubles on
    except struct.error:
        return None
    return sec * _NS + nsec, v, w


class _Reader:
    """An XCDR1 little-endian body being read; struct.error past the end."""

    def __init__(self, raw: bytes) -> None:
        self.raw, self.o = raw, 0  # o: body offset

    def u32(self) -> int:
        self.o = (self.o + 3) & ~3
        (v,) = _U32.unpack_from(self.raw, 4 + self.o)
        self.o += 4
        return v

    def string(self) -> str:
        n = self.u32()
        if n < 1 or 4 + self.o + n > len(self.raw):
            raise struct.error("string past the end")
        s = self.raw[4 + self.o:4 + self.o + n - 1].decode()
        self.o += n
        return s

    def double_seq(self) -> tuple[float, ...]:
        n = self.u32()
        if not n:
            return ()
        self.o = (self.o + 7) & ~7
        vals = struct.unpack_from(f"<{n}d", self.raw, 4 + self.o)
        self.o += 8 * n
        return vals


def joint_state(raw: bytes) -> tuple[int, list[str], tuple[float, ...]] | None:
    """(stamp ns, name, velocity) of a serialized JointState; None if it is not little-endian
    CDR or is malformed."""
    if len(raw) < 16 or raw[:2] not in _LE:
        return None
    try:
        sec, nsec = _STAMP.unpack_from(raw, 4)
        r = _Reader(raw)
        r.o = 8
        r.string()  # frame_id
        names = [r.string() for _ in range(r.u32())]
        r.double_seq()  # position
        velocity = r.double_seq()
    except (struct.error, UnicodeDecodeError):
        return None
    return sec * _NS + nsec, names, velocity


class JointStateReader:
    """:func:`joint_state` with a fast path for the layout :class:`JointStateBytes` writes for
    ``names`` with ``n`` positions, rates and efforts (the plant's wheel_states): the bytes
    from the frame id to the rates compared with its template at once, the rates read at
    their fixed offset (~1 us, against ~6 for the field-by-field read). Anything else (other
    names, lengths, padding): :func:`joint_state`."""

    def __init__(self, names: Sequence[str], n: int = 2) -> None:
        writer = JointStateBytes(names, n, n, n)
        t = writer.template
        self._vel = writer._parts[1][1]
        self._head = t[12:self._vel]  # frame id, names, positions' count, its values' room
        self._pos, self._pos_end = writer._parts[0][1], writer._parts[0][1] + 8 * n
        self._len = len(t)
        self._names = list(names)
        self._fmt = struct.Struct(f"<{n}d")

    def read(self, raw: bytes) -> tuple[int, list[str], tuple[float, ...]] | None:
        if len(raw) == self._len and raw[:2] == b"\x00\x01":
            head = self._head
            pos, end = self._pos - 12, self._pos_end - 12
            got = raw[12:self._vel]
            # all but the positions' values (free) must match the template
            if got[:pos] == head[:pos] and got[end:] == head[end:]:
                sec, nsec = _STAMP.unpack_from(raw, 4)
                return sec * _NS + nsec, self._names, self._fmt.unpack_from(raw, self._vel)
        return joint_state(raw)


def multi_array(raw: bytes) -> tuple[list[str], tuple[float, ...]] | None:
    """(the labels of layout.dim, data) of a serialized Float64MultiArray; None if it is not
    little-endian CDR or is malformed."""
    if len(raw) < 8 or raw[:2] not in _LE:
        return None
    try:
        r = _Reader(raw)
        labels = []
        for _ in range(r.u32()):
            labels.append(r.string())
            r.u32()  # size
            r.u32()  # stride
        r.u32()  # data_offset
        data = r.double_seq()
    except (struct.error, UnicodeDecodeError):
        return None
    return labels, data
