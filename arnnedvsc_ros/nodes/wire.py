"""What the nodes agree on, without rclpy: topic names, the wheel conversion, message labels.

Kept free of rclpy so the runner, the tests and the analysis can use it too.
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

# The reference is sent this many samples ahead of the state it is for: the law needs
# Y_d(k..k+p+1) (p + 1 = 2 for the DMR, 3 with timing.compute_delay 1); the rest is slack
# for a trajectory process that does not get the CPU for a while (100 ms here).
REFERENCE_LEAD = 40
# ... published in bursts of this many samples (one wake-up of trajectory and controller per
# burst instead of per sample)
REFERENCE_BURST = 10
# transient-local history of the reference: a late subscriber still gets the samples ahead
REFERENCE_DEPTH = 64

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
    return ns // 1_000_000_000, ns % 1_000_000_000


def answer_label(ns: int) -> str:
    return f"{ANSWER_PREFIX}{ns}"


def parse_answer(label: str) -> int | None:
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
    return 2.0 * math.atan2(z, w)


def percentile_ms(samples_s, q: float) -> float:
    """q-th percentile of seconds, in ms (nan if empty)."""
    a = np.asarray(samples_s, dtype=float)
    return float(np.percentile(a, q) * 1e3) if a.size else math.nan
