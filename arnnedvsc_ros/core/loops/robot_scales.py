"""The robot's own scales, and the loop's robot-specific gains derived from them.

The robot preset's gains were tuned on the paper's DMR; on another robot they are off by the
ratio of its speeds and sizes (a friction band four times a small robot's top speed). Each
such gain is therefore written as a dimensionless number times a scale of the robot
(``robot.gains: derived``, docs/design-notes.md "Gains that scale with the robot"):

    top wheel rate   w_nl    = V / (K_b N)                    (no-load, the supply V)
    top speed        v_max   = r w_nl                         [m/s]
    top yaw rate     w_max   = 2 v_max / L                    [rad/s]
    rate quantum     q_v     = r / h,   q_w = 2 r / (L h)     [m/s, rad/s] (one wheel radian
                                                               per sample: encoder noise on
                                                               a rate grows with it)

    robot.friction_band          = f_rel * dmr.stick_band                 (per channel)
    robot.input_scale            = [a_v v_max, a_w w_max, a_u V, a_u V]
    arnn.gamma                   = [g1, g2 / v_max^2, g3 / v_max^2, g4]
    robot.learning_noise_level   = [n_v q_v, n_w q_w]
    pose_loop.k_x                = k_x_rel v_max / L                      [1/s]
    pose_loop.k_y                = k_y_rel / L^2                          [1/m^2]
    pose_loop.k_theta            = k_theta_rel / L                        [1/m]

Why these. The network's inputs [v, w, U_l, U_r] are divided by the input scale, so it sees
O(1) numbers on any robot when the scale follows the top speeds and the supply. Its output
and the error it learns are in the robot's own units: gamma1 moves the estimate by a fixed
fraction of the error (dimensionless), while gamma2 and gamma3 multiply error x weight
products, (m/s)^2, into dimensionless hidden weights. The friction band replaces the model's
jump at rest by a line, and the jump's width is the stick band. Kanayama's gains have units
1/s, 1/m^2, 1/m: the along-track one a rate (speed over size), the others a size. The noise
level compares the one-step model error's variance with s^2, and an encoder's noise on a rate
is its count quantum times r / h (fixed counts per revolution and sample time).

On the paper's constants (V = 24, K_b = 0.03, N = 30, r = 0.08, L = 0.25, h = 0.0025) the
preset's relative numbers give the tuned gains of config/dmr_robot.yaml exactly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

# derived setting -> the relative parameter it is computed from (robot.gains derived)
DERIVED: dict[str, str] = {
    "robot.friction_band": "robot.friction_band_per_stick_band",
    "robot.input_scale": "robot.input_scale_relative",
    "arnn.gamma": "arnn.gamma_relative",
    "robot.learning_noise_level": "robot.learning_noise_level_relative",
    "pose_loop.k_x": "pose_loop.k_x_relative",
    "pose_loop.k_y": "pose_loop.k_y_relative",
    "pose_loop.k_theta": "pose_loop.k_theta_relative",
}

# the constants the scales read (for a clear error and for --check)
CONSTANTS = ("controller.voltage_limit", "dmr.back_emf", "dmr.gear_ratio", "dmr.wheel_radius",
             "dmr.wheel_separation", "dmr.stick_band", "sample_time")


class RobotScales(NamedTuple):
    """The robot's speeds and sizes the derived gains are measured in."""

    supply: float          # V [V]: the controller's voltage limit
    top_speed: float       # v_max = r V / (K_b N) [m/s], mean of the two wheels
    top_yaw_rate: float    # w_max = 2 v_max / L [rad/s]
    track: float           # L [m]
    rate_quantum_v: float  # r / h [m/s]
    rate_quantum_w: float  # 2 r / (L h) [rad/s]
    stick_band: tuple[float, float]  # [m/s, rad/s]


def robot_scales(supply: float, back_emf: Sequence[float], gear_ratio: Sequence[float],
                 wheel_radius: float, wheel_separation: float,
                 stick_band: Sequence[float], sample_time: float) -> RobotScales:
    """The scales of a robot from its constants (module docstring: the formulas)."""
    w_nl = 0.5 * sum(supply / (kb * n) for kb, n in zip(back_emf, gear_ratio, strict=True))
    v_max = wheel_radius * w_nl
    q_v = wheel_radius / sample_time
    return RobotScales(supply=supply, top_speed=v_max, top_yaw_rate=2.0 * v_max / wheel_separation,
                       track=wheel_separation, rate_quantum_v=q_v,
                       rate_quantum_w=2.0 * q_v / wheel_separation,
                       stick_band=(float(stick_band[0]), float(stick_band[1])))


def derived_gains(s: RobotScales, rel: Mapping[str, Any]) -> dict[str, Any]:
    """The robot-specific settings (keys of :data:`DERIVED`) from the relative ones
    (``rel``, keyed by the relative names) on the robot of scales ``s``."""
    fb = rel["robot.friction_band_per_stick_band"]
    a = rel["robot.input_scale_relative"]
    g = rel["arnn.gamma_relative"]
    n = rel["robot.learning_noise_level_relative"]
    v2 = s.top_speed ** 2
    return {
        "robot.friction_band": [fb[0] * s.stick_band[0], fb[1] * s.stick_band[1]],
        "robot.input_scale": [a[0] * s.top_speed, a[1] * s.top_yaw_rate, a[2] * s.supply,
                              a[3] * s.supply],
        "arnn.gamma": [g[0], g[1] / v2, g[2] / v2, g[3]],
        "robot.learning_noise_level": [n[0] * s.rate_quantum_v, n[1] * s.rate_quantum_w],
        "pose_loop.k_x": rel["pose_loop.k_x_relative"] * (s.top_speed / s.track),
        "pose_loop.k_y": rel["pose_loop.k_y_relative"] / s.track ** 2,
        "pose_loop.k_theta": rel["pose_loop.k_theta_relative"] / s.track,
    }
