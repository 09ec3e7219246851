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
ODOM = "odom"
CONTROLLER_STATE = "controller/state"
EPOCH = "plant/epoch"
# latched, once: the plant's run is over (stamp = its epoch); every node then ends
PLANT_FINISHED = "plant/finished"
# real time: the stamp of the plant's newest sample, every REFERENCE_BURST samples; the
# trajectory keeps ahead of this, not of wall time (a plant that lags cannot be starved)
SAMPLE_CLOCK = "plant/sample_clock"
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"

JOINTS = ("wheel_left_joint", "wheel_right_joint")
ODOM_FRAME, BASE_FRAME = "odom", "base_link"

# controller/state: sensor_msgs/JointState with name = these labels, position = the values.
STATE_LABELS = (
    "s1", "s2", "s_norm", "sigma", "xi", "learning", "w1", "w2", "w3", "w4",
    "u_l", "u_r", "u_eq_l", "u_eq_r", "u_sw_l", "u_sw_r", "saturated", "compute_us",
    "y_v", "y_omega", "yd_v", "yd_omega", "held",
)
STATE_INDEX = {name: i for i, name in enumerate(STATE_LABELS)}

# motor_voltages carries the stamp of the wheel_states message it answers in
# layout.dim[0].label ("answers=<ns>"): lock-step matching and latency. A command without it
# (ros2 topic pub, a teleop) is still a valid command.
ANSWER_PREFIX = "answers="


def wheel_rates(y: np.ndarray, wheel_radius: float, wheel_separation: float
                ) -> tuple[float, float]:
    """[v, w] -> (left, right) wheel rates [rad/s] in the paper's convention (dmr.py): the
    left wheel is the outer one of a positive turn, left = (v + L w/2)/r."""
    v, w = float(y[0]), float(y[1])
    half = 0.5 * wheel_separation
    return (v + half * w) / wheel_radius, (v - half * w) / wheel_radius


def body_rates(left: float, right: float, wheel_radius: float, wheel_separation: float
               ) -> np.ndarray:
    """(left, right) wheel rates -> [v, w]: v = r (l + r)/2, w = r (l - r)/L."""
    return np.array([wheel_radius * (left + right) * 0.5,
                     wheel_radius * (left - right) / wheel_separation])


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
