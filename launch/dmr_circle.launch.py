# ruff: noqa: I001 - "launch" here is the ROS package, not this repository's launch/ folder
"""Start plant_simulator, trajectory and controller with one parameter file (a ROS install).

    ros2 launch arnnedvsc_ros dmr_circle.launch.py [mode:=realtime|lockstep]
        [config:=/path/preset.yaml] [namespace:=robot1] [bag:=true]

mode sets timing.mode on every node and use_sim_time on the nodes that follow /clock
(the plant is the clock in lock-step); the per-node settings come from
``arnnedvsc_ros.runner.roles``, as for ``arnnedvsc run``. timing.compute_delay auto (the
default) is resolved by each node: 1 in real time, 0 in lock-step. bag:=true also starts the
package's ``recorder`` (a rosbag2 bag with mcap storage that also stores the run's
parameters; docs/bags.md) in the same namespace, into arnnedvsc_<date>-<time> (or the
preset's ``recorder.output``); the plant then waits for it, so the bag starts at sample 0.

The launch ends with the run: after sim.duration every node ends by itself (exit 0; the
recorder finishes its bag), and the launch shuts down what is left shortly after the plant
ended. A node that exits non-zero (exit 2: it refused the parameters; every node checks the
whole set, so all of them do) ends the whole launch, which then exits non-zero. Each node
gets ARNNEDVSC_PARENT_PID: if ros2 launch itself is killed, the nodes end too.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    OpaqueFunction,
    RegisterEventHandler,
    Shutdown,
    TimerAction,
)
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "arnnedvsc_ros"
END_GRACE_S = 3.0  # after the plant ended: the others end by themselves within this


class NodeFailedError(RuntimeError):
    """Raised from the exit handler: launch then shuts down and returns non-zero."""


def _nodes(context, *_args, **_kwargs):
    from arnnedvsc_ros.nodes.lifecycle import parent_env
    from arnnedvsc_ros.runner.roles import NODES, node_overrides

    mode = LaunchConfiguration("mode").perform(context)
    if mode not in ("realtime", "lockstep"):
        raise RuntimeError(f"mode must be realtime or lockstep, not {mode!r}")
    config = LaunchConfiguration("config").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context)
    bag = LaunchConfiguration("bag").perform(context).lower() in ("true", "1", "yes")
    env = parent_env()  # this process: ros2 launch
    actions = []
    procs = {}
    for executable in NODES:
        overrides = node_overrides(executable, mode, odom_readers=1 if bag else 0)
        procs[executable] = Node(package=PACKAGE, executable=executable, name=executable,
                                 namespace=namespace, parameters=[config, overrides],
                                 output="screen", emulate_tty=True, additional_env=env)
    if bag:
        procs["recorder"] = Node(package=PACKAGE, executable="recorder", name="recorder",
                                 namespace=namespace,
                                 parameters=[config, {"use_sim_time": mode == "lockstep"}],
                                 output="screen", emulate_tty=True, additional_env=env)
    actions += procs.values()
    for name, proc in procs.items():
        actions.append(RegisterEventHandler(OnProcessExit(
            target_action=proc, on_exit=lambda event, ctx, name=name: _on_exit(name, event,
                                                                               ctx))))
    return actions


def _on_exit(name: str, event, context):
    from arnnedvsc_ros.runner.roles import exit_problem

    if context.is_shutdown:
        return None  # Ctrl-C or a failure: launch is stopping everything already
    problem = exit_problem(name, event.returncode)
    if problem is not None:
        raise NodeFailedError(problem)
    if name == "plant_simulator":
        # the run is over: the others end by themselves; whatever is left is stopped
        return [TimerAction(period=END_GRACE_S,
                            actions=[Shutdown(reason="the plant finished its run")])]
    return None


def generate_launch_description() -> LaunchDescription:
    default_config = os.path.join(get_package_share_directory(PACKAGE), "config",
                                  "dmr_robot.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("mode", default_value="realtime",
                              description="realtime (2.5 ms wall timer) or lockstep (/clock)"),
        DeclareLaunchArgument("config", default_value=default_config,
                              description="ros__parameters YAML preset for every node"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the three nodes (two robots: two "
                                          "namespaces; realtime only, /clock is global)"),
        DeclareLaunchArgument("bag", default_value="false",
                              description="also start the package's recorder (MCAP bag with "
                                          "the run's parameters)"),
        OpaqueFunction(function=_nodes),
    ])
