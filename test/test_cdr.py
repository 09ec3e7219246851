"""The controller's in-place read of a serialized Odometry against rclpy's own decoding."""

from __future__ import annotations

import numpy as np
import pytest

from arnnedvsc_ros.nodes.cdr import odometry_rates


@pytest.mark.parametrize("frame, child", [("", ""), ("odom", "base_link"), ("a", "bc"),
                                          ("abc", "abcdefg"), ("x" * 13, "y" * 31)])
def test_stamp_and_rates_equal_what_rclpy_decodes(frame, child):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message

    rng = np.random.default_rng(len(frame) * 31 + len(child))
    for _ in range(20):
        m = Odometry()
        m.header.frame_id, m.child_frame_id = frame, child
        m.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
        m.header.stamp.nanosec = int(rng.integers(0, 10**9))
        # every field set, so a read at a wrong offset finds a different number
        m.pose.pose.position.x, m.pose.pose.orientation.w = rng.normal(size=2)
        m.pose.covariance = rng.normal(size=36).tolist()
        t = m.twist.twist
        t.linear.x, t.linear.y, t.linear.z = rng.normal(size=3)
        t.angular.x, t.angular.y, t.angular.z = rng.normal(size=3)
        m.twist.covariance = rng.normal(size=36).tolist()
        raw = serialize_message(m)
        back = deserialize_message(raw, Odometry)
        ns = back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec
        assert odometry_rates(raw) == (ns, back.twist.twist.linear.x, back.twist.twist.angular.z)


def test_big_endian_or_short_data_is_left_to_the_ordinary_decoding():
    assert odometry_rates(b"\x00\x00\x00\x00" + bytes(400)) is None  # CDR_BE
    assert odometry_rates(b"\x00\x01\x00\x00" + bytes(8)) is None
    # a string length past the end
    assert odometry_rates(b"\x00\x01\x00\x00" + b"\xff" * 12 + bytes(8)) is None
