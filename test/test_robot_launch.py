"""launch/robot.launch.py and config/robot_hardware.yaml without launch/launch_ros (not
installed here): the file compiles, declares its arguments, starts the three hardware-mode
executables that setup.py installs, and the two presets together are a valid set."""

import re

from ros_helpers import REPO, launch_file

from arnnedvsc_ros import params


def test_robot_launch_file_structure():
    src, funcs, declared = launch_file("robot.launch.py")
    assert "generate_launch_description" in funcs
    assert declared == {"config", "robot_config", "namespace", "cmd_vel", "watchdog",
                        "odometry"}
    # no simulator, no trajectory; what it starts is installed
    assert "plant_simulator" not in src and '"trajectory"' not in src
    setup = (REPO / "setup.py").read_text()
    for exe in ("robot_controller", "odometry", "command_watchdog"):
        assert f'"{exe}"' in src
        assert re.search(rf'"{exe} = arnnedvsc_ros\.nodes\.{exe}:main"', setup), exe
    for needle in ("OnProcessExit(", "additional_env=env", "parent_env()",
                   '("cmd_vel", arg("cmd_vel"))', "robot_hardware.yaml"):
        assert needle in src, needle


def test_robot_presets_validate_together_and_select_cmd_vel():
    values = params.read_preset(REPO / "config" / "dmr_robot.yaml")
    values.update(params.read_preset(REPO / "config" / "robot_hardware.yaml"))
    v = params.validate(values)
    assert v["reference.source"] == "cmd_vel" and v["sample_time"] == 0.01
    assert set(v["hardware.command_joints"]) == set(v["left_wheel_names"]
                                                    + v["right_wheel_names"])


def test_paper_presets_keep_the_trajectory_reference():
    for name in ("dmr_circle.yaml", "dmr_robot.yaml"):
        assert params.load(REPO / "config" / name)["reference.source"] == "trajectory"
