"""What the nodes agree on, without rclpy: the wire format (from :mod:`arnnedvsc_ros.topics`,
re-exported here for the nodes) and the reference's timing.

Kept free of rclpy so the runner and the tests can use it too; ``bag/`` and ``analysis/``
import :mod:`arnnedvsc_ros.topics` directly, never this node module.
"""

from __future__ import annotations

import math

import numpy as np

from arnnedvsc_ros.topics import (  # noqa: F401  (re-exported for the nodes)
    ANSWER_PREFIX,
    BASE_FRAME,
    CLOCK,
    CMD_VEL,
    CONTROLLER_STATE,
    DIAGNOSTICS,
    EPOCH,
    GROUND_TRUTH,
    JOINT_STATES,
    JOINTS,
    MOTOR_VOLTAGES,
    ODOM,
    ODOM_FRAME,
    PAPER_JOINTS,
    PLANT_FINISHED,
    REFERENCE,
    REFERENCE_PATH,
    SAMPLE_CLOCK,
    STATE_INDEX,
    STATE_LABELS,
    TF,
    WHEEL_STATES,
    answer_label,
    body_rates,
    paper_order,
    parse_answer,
    quaternion_yaw,
    sample_stamp_ns,
    split_ns,
    wheel_rates,
    wire_order,
    yaw_quaternion,
)

# The reference is sent this many samples ahead of the state it is for: the law needs
# Y_d(k..k+p+1) (p + 1 = 2 for the DMR, 3 with timing.compute_delay 1); the rest is slack
# for a trajectory process that does not get the CPU for a while (100 ms here).
REFERENCE_LEAD = 40
# ... published in bursts of this many samples (one wake-up of trajectory and controller per
# burst instead of per sample)
REFERENCE_BURST = 10
# transient-local history of the reference: a late subscriber still gets the samples ahead
REFERENCE_DEPTH = 64


def percentile_ms(samples_s, q: float) -> float:
    """q-th percentile of seconds, in ms (nan if empty)."""
    a = np.asarray(samples_s, dtype=float)
    return float(np.percentile(a, q) * 1e3) if a.size else math.nan
