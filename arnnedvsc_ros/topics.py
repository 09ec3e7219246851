"""The wire format every layer shares: topic names, message labels, stamps, wheel conversion.

Pure Python and numpy, below ``bag/``, ``analysis/`` and ``nodes/`` alike: the recorder,
the offline bag writer and the analysis must agree with the nodes on these, and none of
them may import a node module to learn them (``nodes/wire.py`` re-exports them for the
nodes).
"""

from __future__ import annotations

import math

import numpy as np

# Relative names: a namespace (-r __ns:=/robot1) or a remap moves them; /clock and
# /diagnostics are global by ROS convention.
WHEEL_STATES = "wheel_states"
MOTOR_VOLTAGES = "motor_voltages"
REFERENCE = "reference"
REFERENCE_PATH = "reference_path"
ODOM = "odom"  # wheel odometry (nav_msgs/Odometry, REP-105), as diff_drive_controller's
# the simulator's true pose; before the wire version "rep103" it was published on ODOM
GROUND_TRUTH = "ground_truth/odom"
# the robot's velocity command (geometry_msgs/TwistStamped, or Twist when set)
CMD_VEL = "cmd_vel"
# ros2_control's joint_state_broadcaster and forward_command_controller (global names there)
JOINT_STATES = "joint_states"
TF = "/tf"
CONTROLLER_STATE = "controller/state"
EPOCH = "plant/epoch"
# latched, once: the plant's run is over (stamp = its epoch); every node then ends
PLANT_FINISHED = "plant/finished"
# real time: the stamp of the plant's newest sample, every REFERENCE_BURST samples; the
# trajectory keeps ahead of this, not of wall time (a plant that lags cannot be starved)
SAMPLE_CLOCK = "plant/sample_clock"
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"

# The wire's wheel order (REP-103: the robot's left, then its right) and its version, stored
# in every bag's arnnedvsc record (``WIRE_KEY``). A bag without it is from before: its
# wheel_states and motor_voltages are in the paper's order (``PAPER_JOINTS``, the paper's
# "left" wheel first, which is the robot's right) and its ``odom`` is the true pose.
WIRE_KEY, WIRE_VERSION = "wire", "rep103"
PAPER_JOINTS = ("wheel_left_joint", "wheel_right_joint")  # the names those bags carry
JOINTS = ("left_wheel_joint", "right_wheel_joint")  # left_wheel_names/right_wheel_names
ODOM_FRAME, BASE_FRAME = "odom", "base_link"

# controller/state: sensor_msgs/JointState with name = these labels, position = the values.
STATE_LABELS = (
    "s1", "s2", "s_norm", "sigma", "xi", "learning", "w1", "w2", "w3", "w4",
    "u_l", "u_r", "u_eq_l", "u_eq_r", "u_sw_l", "u_sw_r", "saturated", "compute_us",
    "y_v", "y_omega", "yd_v", "yd_omega", "held",
    # the law's own estimate of Y (the robot loop's filtered [v, w]); NaN for a law without one
    "y_est_v", "y_est_omega",
)
STATE_INDEX = {name: i for i, name in enumerate(STATE_LABELS)}

# motor_voltages carries the stamp of the wheel_states message it answers in
# layout.dim[0].label ("answers=<ns>"): lock-step matching and latency. A command without it
# (ros2 topic pub, a teleop) is still a valid command.
ANSWER_PREFIX = "answers="


def wheel_rates(y: np.ndarray, wheel_radius: float, wheel_separation: float
                ) -> tuple[float, float]:
    """[v, w] -> (left, right) wheel rates [rad/s], REP-103: the robot's right wheel is the
    outer one of a positive (counter-clockwise) turn, left = (v - L w/2)/r."""
    v, w = float(y[0]), float(y[1])
    half = 0.5 * wheel_separation
    return (v - half * w) / wheel_radius, (v + half * w) / wheel_radius


def body_rates(left: float, right: float, wheel_radius: float, wheel_separation: float
               ) -> np.ndarray:
    """(left, right) wheel rates (REP-103) -> [v, w]: v = r (l + r)/2, w = r (r - l)/L."""
    return np.array([wheel_radius * (left + right) * 0.5,
                     wheel_radius * (right - left) / wheel_separation])


def paper_order(pair):
    """The one conversion between the wire and core/: core/ (the paper, dmr.py) numbers the
    wheels so that its "left" wheel (index 0, the outer one of a positive turn) is the
    robot's right; the wire (REP-103) puts the robot's left first. Swapping the two is its
    own inverse, so this turns a wire pair into core's order and a core pair into the wire's.
    Works on a pair, a sequence or an (n, 2) array (the last axis)."""
    if isinstance(pair, np.ndarray):
        return pair[..., ::-1].copy()
    a, b = pair
    return type(pair)((b, a)) if isinstance(pair, tuple | list) else (b, a)


wire_order = paper_order  # the same swap, named for the direction it is used in


def sample_stamp_ns(epoch_ns: int, k: int, h: float) -> int:
    """The stamp of sample k: epoch + k h, in integer nanoseconds (one formula, every node)."""
    return int(epoch_ns) + round(k * h * 1e9)


def split_ns(ns: int) -> tuple[int, int]:
    """Integer nanoseconds -> (sec, nanosec) of a builtin_interfaces/Time."""
    return ns // 1_000_000_000, ns % 1_000_000_000


def answer_label(ns: int) -> str:
    """The motor_voltages label saying which state (stamp ``ns``) a command answers."""
    return f"{ANSWER_PREFIX}{ns}"


def parse_answer(label: str) -> int | None:
    """The answered stamp of a motor_voltages label, or None if it carries none."""
    if label.startswith(ANSWER_PREFIX):
        try:
            return int(label[len(ANSWER_PREFIX):])
        except ValueError:
            return None
    return None


def yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by theta about z."""
    return 0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta)


def quaternion_yaw(z: float, w: float) -> float:
    """The yaw of a rotation about z given by its quaternion's (z, w)."""
    return 2.0 * math.atan2(z, w)
