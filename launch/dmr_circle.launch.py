# ruff: noqa: I001 - "launch" here is the ROS package, not this repository's launch/ folder
"""Start plant_simulator, trajectory and controller with one parameter file (a ROS install).

    ros2 launch arnnedvsc_ros dmr_circle.launch.py [mode:=realtime|lockstep]
        [config:=/path/preset.yaml] [namespace:=robot1] [bag:=true]

mode sets timing.mode on every node and use_sim_time on the nodes that follow /clock
(the plant is the clock in lock-step). bag:=true also records every topic to MCAP.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.conditions import IfCondition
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
    nodes = []
    for executable in ("plant_simulator", "trajectory", "controller"):
        overrides = {"timing.mode": mode}
        if executable != "plant_simulator":
            overrides["use_sim_time"] = sim_time
        nodes.append(Node(package=PACKAGE, executable=executable, name=executable,
                          namespace=namespace, parameters=[config, overrides],
                          output="screen", emulate_tty=True))
    return nodes


def generate_launch_description() -> LaunchDescription:
    default_config = os.path.join(get_package_share_directory(PACKAGE), "config",
                                  "dmr_circle.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("mode", default_value="realtime",
                              description="realtime (2.5 ms wall timer) or lockstep (/clock)"),
        DeclareLaunchArgument("config", default_value=default_config,
                              description="ros__parameters YAML preset for every node"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the three nodes (two robots: two "
                                          "namespaces; realtime only, /clock is global)"),
        DeclareLaunchArgument("bag", default_value="false",
                              description="also record every topic to an MCAP bag"),
        OpaqueFunction(function=_nodes),
        ExecuteProcess(cmd=["ros2", "bag", "record", "-s", "mcap", "-a"],
                       condition=IfCondition(LaunchConfiguration("bag")), output="screen"),
    ])
