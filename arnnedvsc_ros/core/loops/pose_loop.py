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

The correction (v - v_r, w - w_r) is scaled by the largest lambda in [0, 1] that keeps each
wheel's speed v +- w L/2 within what the motors can give (``pose_loop.speed_limit``;
:func:`bounded_correction`): a large pose error is closed along the path at a speed the
robot can reach, never by chasing the desired point at full voltage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arnnedvsc_ros.core.jit import njit


@dataclass(frozen=True)
class KanayamaGains:
    k_x: float
    k_y: float
    k_theta: float


@njit
def odometry_of(x: float, y: float, th: float, v: float, w: float, h: float
                ) -> tuple[float, float, float]:
    """Advance (x, y, th) by rates (v, w) held over h (midpoint heading: exact to O(h^3))."""
    mid = th + 0.5 * w * h
    return (x + v * h * math.cos(mid), y + v * h * math.sin(mid), th + w * h)


@njit
def remainder_2pi(a: float) -> float:
    """``math.remainder(a, 2 pi)``: a wrapped to [-pi, pi], ties to the even multiple
    (CPython's algorithm, which numba does not provide)."""
    y = 2.0 * math.pi
    ax = abs(a)
    m = np.fmod(ax, y)
    c = y - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:
        r = m - 2.0 * np.fmod(0.5 * (ax - m), y)
    return math.copysign(1.0, a) * r


@njit
def pose_error_of(x: float, y: float, th: float, xd: float, yd: float, thd: float
                  ) -> tuple[float, float, float]:
    """(e_x, e_y, e_th) of the desired pose in the robot frame, e_th wrapped to [-pi, pi]."""
    dx, dy = xd - x, yd - y
    c, s = math.cos(th), math.sin(th)
    return (c * dx + s * dy, -s * dx + c * dy, remainder_2pi(thd - th))


@njit
def kanayama_of(v_r: float, w_r: float, e_x: float, e_y: float, e_th: float, k_x: float,
                k_y: float, k_theta: float) -> tuple[float, float]:
    """Kanayama's commanded (v, w) (the module docstring)."""
    return (v_r * math.cos(e_th) + k_x * e_x,
            w_r + v_r * (k_y * e_y + k_theta * math.sin(e_th)))


@njit
def bounded_correction(v_r: float, w_r: float, dv: float, dw: float, half_track: float,
                       wheel_max: float) -> tuple[float, float]:
    """lambda (dv, dw), lambda the largest in [0, 1] with |v_r + lambda dv +- (w_r + lambda dw)
    half_track| <= max(wheel_max, |v_r +- w_r half_track|) for both wheels: the correction
    never drives a wheel beyond ``wheel_max`` [m/s] (nor beyond the reference's own speed,
    where that is higher). wheel_max <= 0: unbounded."""
    if wheel_max <= 0.0:
        return dv, dw
    lam = 1.0
    for sign in (1.0, -1.0):
        a = v_r + sign * half_track * w_r
        b = dv + sign * half_track * dw
        top = max(wheel_max, abs(a))
        if b > 0.0:
            lam = min(lam, (top - a) / b)
        elif b < 0.0:
            lam = min(lam, (-top - a) / b)
    lam = max(lam, 0.0)
    return lam * dv, lam * dw


def odometry_step(pose: tuple[float, float, float], v: float, w: float, h: float
                  ) -> tuple[float, float, float]:
    """Advance (x, y, th) by rates (v, w) held over h (midpoint heading: exact to O(h^3))."""
    x, y, th = odometry_of(float(pose[0]), float(pose[1]), float(pose[2]), float(v),
                           float(w), float(h))
    return (float(x), float(y), float(th))


def pose_error(pose: tuple[float, float, float], pose_d: tuple[float, float, float]
               ) -> tuple[float, float, float]:
    """(e_x, e_y, e_th) of the desired pose in the robot frame, e_th wrapped to (-pi, pi]."""
    ex, ey, eth = pose_error_of(*(float(p) for p in pose), *(float(p) for p in pose_d))
    return (float(ex), float(ey), float(eth))


def kanayama(v_r: float, w_r: float, err: tuple[float, float, float], g: KanayamaGains
             ) -> tuple[float, float]:
    """The commanded (v, w) for reference rates (v_r, w_r) and pose error ``err``."""
    v, w = kanayama_of(float(v_r), float(w_r), *(float(e) for e in err), float(g.k_x),
                       float(g.k_y), float(g.k_theta))
    return (float(v), float(w))
