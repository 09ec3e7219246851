"""nodes/cdr.py against rclpy's own serialization: the in-place reads and writes."""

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


# --- the writers and readers of the loop's other messages, against rclpy's own (de)serialization

def _stamp_ns(rng) -> int:
    return int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 10**9))


@pytest.mark.parametrize("names, n_pos, n_vel, n_eff", [
    (["left_wheel_joint", "right_wheel_joint"], 2, 2, 2), (["a"], 1, 0, 0),
    (["wheel_l", "x" * 7, "abc"], 3, 3, 0), ([f"label{i}" for i in range(28)], 28, 0, 0)])
def test_joint_state_bytes_are_what_rclpy_decodes(names, n_pos, n_vel, n_eff):
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from arnnedvsc_ros.nodes.cdr import JointStateBytes, joint_state

    writer = JointStateBytes(names, n_pos, n_vel, n_eff)
    rng = np.random.default_rng(n_pos * 7 + n_vel)
    for _ in range(10):
        ns = _stamp_ns(rng)
        vals = [rng.normal(size=n).tolist() for n in (n_pos, n_vel, n_eff) if n]
        m = deserialize_message(writer.pack(ns, *vals), JointState)
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == ns
        assert list(m.name) == names and m.header.frame_id == ""
        got = [list(m.position), list(m.velocity), list(m.effort)]
        assert [g for g in got if g] == vals
        # the reader on rclpy's own bytes (an independent writer, with a frame id)
        m.header.frame_id = "base_link" * (n_pos % 3)
        assert joint_state(serialize_message(m)) == (ns, names, tuple(m.velocity))


def test_odometry_bytes_are_what_rclpy_decodes():
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from arnnedvsc_ros.nodes.cdr import OdometryBytes

    rng = np.random.default_rng(5)
    for frame, child in (("odom", "base_link"), ("", "b"), ("abcde", "")):
        writer = OdometryBytes(frame, child)
        ns = _stamp_ns(rng)
        x, y, qz, qw, v, w = rng.normal(size=6)
        m = deserialize_message(writer.pack(ns, x, y, qz, qw, v, w), Odometry)
        assert (m.header.frame_id, m.child_frame_id) == (frame, child)
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == ns
        p, t = m.pose.pose, m.twist.twist
        assert [p.position.x, p.position.y, p.position.z] == [x, y, 0.0]
        assert [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] \
            == [0.0, 0.0, qz, qw]
        assert [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z] \
            == [v, 0.0, 0.0, 0.0, 0.0, w]
        assert not any(m.pose.covariance) and not any(m.twist.covariance)


@pytest.mark.parametrize("label", ["", "a", "ab", "abc", "answers=1", "answers=" + "9" * 19])
@pytest.mark.parametrize("data", [[], [1.5], [1.5, -2.5], [0.1, 0.2, 0.3]])
def test_multi_array_bytes_round_trip_through_rclpy(label, data):
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from arnnedvsc_ros.nodes.cdr import float64_multi_array, multi_array

    m = deserialize_message(float64_multi_array(label, data), Float64MultiArray)
    assert [(d.label, d.size, d.stride) for d in m.layout.dim] == [(label, len(data), len(data))]
    assert list(m.data) == data and m.layout.data_offset == 0
    theirs = Float64MultiArray(data=data)
    theirs.layout.dim = [MultiArrayDimension(label=label, size=7, stride=3),
                         MultiArrayDimension(label="second", size=1, stride=1)]
    assert multi_array(serialize_message(theirs)) == ([label, "second"], tuple(data))
    assert multi_array(serialize_message(Float64MultiArray(data=data))) == ([], tuple(data))


def test_the_readers_refuse_short_or_big_endian_data():
    from arnnedvsc_ros.nodes.cdr import joint_state, multi_array

    for read in (joint_state, multi_array):
        assert read(b"\x00\x00\x00\x00" + bytes(64)) is None  # CDR_BE
        assert read(b"\x00\x01\x00\x00" + b"\xff" * 40) is None  # counts past the end


def test_the_fast_joint_state_reader_reads_what_the_field_by_field_one_does():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from arnnedvsc_ros.nodes.cdr import JointStateBytes, JointStateReader, joint_state

    names = ["left_wheel_joint", "right_wheel_joint"]
    reader, writer = JointStateReader(names), JointStateBytes(names, 2, 2, 2)
    rng = np.random.default_rng(9)
    for _ in range(20):
        ns = _stamp_ns(rng)
        pos, vel, eff = (rng.normal(size=2).tolist() for _ in range(3))
        raw = writer.pack(ns, pos, vel, eff)
        assert reader.read(raw) == joint_state(raw) == (ns, names, tuple(vel))
    # other names, order, lengths or a frame id: still read right (the ordinary path)
    for m_names, frame, n in ((names[::-1], "", 2), (["a", "b"], "", 2), (names, "x", 2),
                              ([*names, "c"], "", 3)):
        m = JointState(name=m_names, position=[1.0] * n, velocity=[2.0, 3.0, 4.0][:n],
                       effort=[0.0] * n)
        m.header.frame_id = frame
        assert reader.read(serialize_message(m)) == (0, m_names, tuple(m.velocity))
