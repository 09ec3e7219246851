"""What the odometry node publishes (nodes/odometry.py's builders): diff_drive_controller's
frame prefix rule, the covariance diagonals in the 6x6 row-major matrices, and a TF whose
transform is the odometry's pose."""

import math

import pytest
from ros_helpers import needs_ros

from arnnedvsc_ros import params
from arnnedvsc_ros.core.loops.wheel_odometry import WheelGeometry, WheelOdometry

pytestmark = needs_ros


def test_frame_prefix_follows_the_namespace_or_the_given_prefix():
    from arnnedvsc_ros.nodes.odometry import frame_ids

    v = params.defaults()
    assert frame_ids(v, "/") == ("odom", "base_link")
    assert frame_ids(v, "/robot1") == ("robot1/odom", "robot1/base_link")
    assert frame_ids({**v, "odometry.tf_frame_prefix": "r2/"}, "/robot1") == ("r2/odom",
                                                                               "r2/base_link")
    assert frame_ids({**v, "odometry.tf_frame_prefix_enable": False}, "/robot1") == (
        "odom", "base_link")


def test_message_and_transform_carry_the_pose_and_the_covariance():
    from arnnedvsc_ros.nodes.odometry import odometry_message, transform_of

    odo = WheelOdometry(WheelGeometry(0.1, 0.5))
    odo.update_rates(2.0, 4.0, 1.5)  # an arc to the left
    m = odometry_message(odo, _zero_stamp(),
                         ("odom", "base_link"), [1, 2, 3, 4, 5, 6], [6, 5, 4, 3, 2, 1])
    assert (m.pose.pose.position.x, m.pose.pose.position.y) == pytest.approx((odo.x, odo.y))
    q = m.pose.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(odo.heading)
    assert [m.pose.covariance[7 * i] for i in range(6)] == [1, 2, 3, 4, 5, 6]
    assert sum(m.pose.covariance) == 21 and sum(m.twist.covariance) == 21
    t = transform_of(m)
    assert (t.header.frame_id, t.child_frame_id) == ("odom", "base_link")
    assert (t.transform.translation.x, t.transform.translation.y) == pytest.approx(
        (odo.x, odo.y))
    assert (t.transform.rotation.z, t.transform.rotation.w) == (q.z, q.w)


def _zero_stamp():
    from builtin_interfaces.msg import Time

    return Time()
