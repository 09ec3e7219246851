# ruff: noqa: I001 - "launch" here is the ROS package, not this repository's launch/ folder
"""Start plant_simulator, trajectory and controller with one parameter file (a ROS install).

    ros2 launch arnnedvsc_ros dmr_circle.launch.py [mode:=realtime|lockstep]
        [config:=/path/preset.yaml] [namespace:=robot1] [bag:=true]

mode sets timing.mode on every node and use_sim_time on the nodes that follow /clock
(the plant is the clock in lock-step). In real time timing.compute_delay is 1 (the driver
applies the command computed from Y(k) from the next tick) unless the preset sets it (0:
the paper's idealised timing); as ``arnnedvsc run`` does. bag:=true also starts the
package's ``recorder`` (a rosbag2 bag with mcap storage that also stores the run's
parameters; docs/bags.md) in the same namespace, into arnnedvsc_<date>-<time> (or the
preset's ``recorder.output``).
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "arnnedvsc_ros"


def _nodes(context, *_args, **_kwargs):
    mode = LaunchConfiguration("mode").perform(context)
    if mode not in ("realtime", "lockstep"):
        raise RuntimeError(f"mode must be realtime or lockstep, not {mode!r}")
    config = LaunchConfiguration("config").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context)
    sim_time = mode == "lockstep"
    actions = []
    common = {"timing.mode": mode}
    if mode == "realtime" and not _preset_sets(config, "timing.compute_delay"):
        common["timing.compute_delay"] = 1
        actions.append(LogInfo(msg="timing.compute_delay: 1 (real time: the command computed "
                                   "from Y(k) acts from the next tick; set it to 0 in the "
                                   "preset for the paper's idealised timing)"))
    for executable in ("plant_simulator", "trajectory", "controller"):
        overrides = dict(common)
        if executable != "plant_simulator":
            overrides["use_sim_time"] = sim_time
        actions.append(Node(package=PACKAGE, executable=executable, name=executable,
                            namespace=namespace, parameters=[config, overrides],
                            output="screen", emulate_tty=True))
    if LaunchConfiguration("bag").perform(context).lower() in ("true", "1", "yes"):
        actions.append(Node(package=PACKAGE, executable="recorder", name="recorder",
                            namespace=namespace,
                            parameters=[config, {"use_sim_time": sim_time}], output="screen",
                            emulate_tty=True))
    return actions


def _preset_sets(config: str, name: str) -> bool:
    """Does the preset give ``name`` (for any node)?"""
    from arnnedvsc_ros import params

    return name in params.read_preset(config)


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
