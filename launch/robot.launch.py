# ruff: noqa: I001 - "launch" here is the ROS package, not this repository's launch/ folder
"""Hardware mode on a real robot (a ROS install; docs/real-robot.md): the controller, the
wheel odometry and the command watchdog, without the simulator or the trajectory node.

    ros2 launch arnnedvsc_ros robot.launch.py [config:=/path/preset.yaml]
        [robot_config:=/path/robot.yaml] [namespace:=robot1] [cmd_vel:=/cmd_vel]
        [watchdog:=true] [odometry:=true]

``config`` is the law's preset (default config/dmr_robot.yaml, the robot-ready controller),
``robot_config`` the robot's side (default config/robot_hardware.yaml: cmd_vel as the
reference, the hardware's rate, joint names, command topic and scaling, limits, odometry);
its values win. The nodes read /joint_states and write the forward_command_controller's
/<controller>/commands; ``cmd_vel`` remaps the velocity input (Nav2: /cmd_vel, or the
velocity_smoother's output). Every node runs until stopped (no epoch, no sim.duration). A
node that exits non-zero ends the launch; each gets ARNNEDVSC_PARENT_PID, so none outlives
ros2 launch.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "arnnedvsc_ros"


class NodeFailedError(RuntimeError):
    """Raised from the exit handler: launch then shuts down and returns non-zero."""


def _nodes(context, *_args, **_kwargs):
    from arnnedvsc_ros.nodes.lifecycle import parent_env

    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    files = [arg("config"), arg("robot_config")]
    env = parent_env()
    on = {name: arg(name).lower() in ("true", "1", "yes") for name in ("watchdog", "odometry")}
    procs = [Node(package=PACKAGE, executable="robot_controller", name="robot_controller",
                  namespace=arg("namespace"), parameters=files,
                  remappings=[("cmd_vel", arg("cmd_vel"))], output="screen",
                  emulate_tty=True, additional_env=env)]
    for executable in ("odometry", "command_watchdog"):
        if on["watchdog" if executable == "command_watchdog" else "odometry"]:
            procs.append(Node(package=PACKAGE, executable=executable, name=executable,
                              namespace=arg("namespace"), parameters=files, output="screen",
                              emulate_tty=True, additional_env=env))
    actions = list(procs)
    for proc in procs:
        actions.append(RegisterEventHandler(OnProcessExit(target_action=proc,
                                                          on_exit=_on_exit)))
    return actions


def _on_exit(event, context):
    if context.is_shutdown or event.returncode == 0:
        return None
    raise NodeFailedError(f"{event.action.name} exited with {event.returncode}")


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory(PACKAGE)
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=os.path.join(share, "config",
                                                                   "dmr_robot.yaml"),
                              description="the law's ros__parameters preset"),
        DeclareLaunchArgument("robot_config",
                              default_value=os.path.join(share, "config",
                                                         "robot_hardware.yaml"),
                              description="the robot's side: joints, topics, limits, rate"),
        DeclareLaunchArgument("namespace", default_value="", description="the nodes' namespace"),
        DeclareLaunchArgument("cmd_vel", default_value="cmd_vel",
                              description="the velocity command topic (remap)"),
        DeclareLaunchArgument("watchdog", default_value="true",
                              description="start command_watchdog (0 when commands stop)"),
        DeclareLaunchArgument("odometry", default_value="true",
                              description="start odometry (odom + TF odom -> base_link)"),
        OpaqueFunction(function=_nodes),
    ])
