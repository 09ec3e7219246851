"""The simulated robot's true pose as nav_msgs/Odometry (``ground_truth/odom``): one builder
for the plant simulator and the fake robot."""

from __future__ import annotations

from nav_msgs.msg import Odometry

from arnnedvsc_ros.nodes import wire


def truth_odometry(plant, stamp) -> Odometry:
    """The plant's true pose and [v, w] (frames odom -> base_link), stamped ``stamp``."""
    o = Odometry()
    o.header.stamp = stamp
    o.header.frame_id, o.child_frame_id = wire.ODOM_FRAME, wire.BASE_FRAME
    o.pose.pose.position.x, o.pose.pose.position.y = plant.x, plant.y
    q = wire.yaw_quaternion(plant.theta)
    o.pose.pose.orientation.z, o.pose.pose.orientation.w = q[2], q[3]
    o.twist.twist.linear.x, o.twist.twist.angular.z = plant.v, plant.w
    return o
