"""The few fields the controller needs from a serialized ``nav_msgs/Odometry``, read in place.

rclpy's conversion of a whole Odometry (two strings, two poses with 6x6 covariances) into
Python objects costs ~250 us on this machine (load 8); the reference arrives at 400 Hz and
the controller needs only its stamp and two rates. Read from the CDR bytes (XCDR1, the
encoding ROS 2 uses): the 4-byte encapsulation header, then the body, each primitive aligned
to its size relative to the body's start. ~4 us. Big-endian or short data: None (the caller
deserializes the ordinary way).
"""

from __future__ import annotations

import struct

_LE = (b"\x00\x01", b"\x00\x03")  # CDR_LE, PL_CDR_LE
_HEAD = struct.Struct("<iII")  # header.stamp.sec, .nanosec, len(header.frame_id)
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_POSE_DOUBLES = 7 + 36  # pose.pose (position, orientation) + pose.covariance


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
    return sec * 1_000_000_000 + nsec, v, w
