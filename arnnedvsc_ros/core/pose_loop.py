"""The outer kinematic loop of the robot preset: odometry and the Kanayama tracking law.

Kanayama, Kimura, Miyazaki & Noguchi, "A stable tracking control method for an autonomous
mobile robot", ICRA 1990. With the pose error in the robot frame

    e_x =  cos(th) (x_d - x) + sin(th) (y_d - y)
    e_y = -sin(th) (x_d - x) + cos(th) (y_d - y)
    e_th = th_d - th

the commanded rates are

    v = v_r cos(e_th) + k_x e_x,    w = w_r + v_r (k_y e_y + k_th sin(e_th)),

asymptotically stable for k_x, k_y, k_th > 0 and v_r > 0 (their Lyapunov function
V = (e_x^2 + e_y^2)/2 + (1 - cos e_th)/k_y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class KanayamaGains:
    k_x: float
    k_y: float
    k_theta: float


def odometry_step(pose: tuple[float, float, float], v: float, w: float, h: float
                  ) -> tuple[float, float, float]:
    """Advance (x, y, th) by rates (v, w) held over h (midpoint heading: exact to O(h^3))."""
    x, y, th = pose
    mid = th + 0.5 * w * h
    return (x + v * h * math.cos(mid), y + v * h * math.sin(mid), th + w * h)


def pose_error(pose: tuple[float, float, float], pose_d: tuple[float, float, float]
               ) -> tuple[float, float, float]:
    """(e_x, e_y, e_th) of the desired pose in the robot frame, e_th wrapped to (-pi, pi]."""
    x, y, th = pose
    dx, dy = pose_d[0] - x, pose_d[1] - y
    c, s = math.cos(th), math.sin(th)
    e_th = math.remainder(pose_d[2] - th, 2.0 * math.pi)
    return (c * dx + s * dy, -s * dx + c * dy, e_th)


def kanayama(v_r: float, w_r: float, err: tuple[float, float, float], g: KanayamaGains
             ) -> tuple[float, float]:
    """The commanded (v, w) for reference rates (v_r, w_r) and pose error ``err``."""
    e_x, e_y, e_th = err
    return (v_r * math.cos(e_th) + g.k_x * e_x,
            w_r + v_r * (g.k_y * e_y + g.k_theta * math.sin(e_th)))
