"""A trivial rclpy echo node (the transport baseline of the ROS benchmark): every
Float64MultiArray on ``echo_in`` goes straight back on ``echo_out``. Spun by the executor
``ARNNEDVSC_EXECUTOR`` selects, like the nodes (the benchmark runs it with ``default``)."""

from __future__ import annotations

import sys

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from arnnedvsc_ros.nodes.base import COMMAND_QOS, hot, publisher, run_node, subscription


class Echo(Node):
    def __init__(self) -> None:
        super().__init__("echo")
        self.pub = publisher(self, Float64MultiArray, "echo_out", COMMAND_QOS)
        hot(subscription(self, Float64MultiArray, "echo_in", self.pub.publish, COMMAND_QOS))


def main(args=None) -> None:
    sys.exit(run_node(Echo, args))


if __name__ == "__main__":
    main()
