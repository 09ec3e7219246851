"""The ROS nodes (thin rclpy shells over core/).

A node process (its command line carries ``--ros-args``, as ``arnnedvsc run``, ros2 launch
and the installed executables give it) ends at once, exit 0, on a signal that arrives while
it is still importing rclpy and the rest (``lifecycle.exit_on_signals``); from rclpy's start
on, ``base.run_node`` handles signals. SIGUSR1 writes the threads' stacks to the log
(``lifecycle.stacks_on_request``).
"""

import sys

if "--ros-args" in sys.argv:
    from arnnedvsc_ros.nodes import lifecycle

    lifecycle.exit_on_signals()
    lifecycle.stacks_on_request()
