"""One step of the wheel-velocity PI baseline, compiled: the one source of
:meth:`PIController.step` and of the fast driver (the law is documented in core/loops/baseline.py).

``pp`` is the :class:`PiParams`, ``z`` the :class:`PiState` (stepped in place); ``out`` is
the law's record (core/law/law_kernel.py ``ControlOut``, n = 2): u, u_eq (the unclipped
command), s (the rate error), s_norm and saturated.

The pose loop and the velocity estimator are the robot loop's (core/loops/robot_loop_kernel.py),
from the same functions: the pose is the odometry of the measured rates, the desired pose
that of the reference rates (trapezoid), Kanayama's correction is added to the reference
rates the PI tracks, and the PI's feedback is the measured [v, w] through the first-order
estimator.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.law.control_out import ControlOut, clear_out
from arnnedvsc_ros.core.loops.pose_loop import kanayama_of, odometry_of, pose_error_of


class PiParams(NamedTuple):
    """The PI's gains and options (core/loops/baseline.py)."""

    kp: float
    ki: float
    kaw: float  # the back-calculation gain
    anti_windup: int  # the index in baseline.ANTI_WINDUP
    feedforward: int  # the index in baseline.FEEDFORWARD
    u_max: float
    h: float
    w: np.ndarray  # (2, 2) the wheel rates of [v, w]
    emf: np.ndarray  # (2,) K_b N, the back-EMF feed-forward per wheel
    pose: bool  # Kanayama's pose loop on
    k_x: float
    k_y: float
    k_theta: float
    a_e: float  # the estimator's 1 - exp(-h / tau_e) (1: none)


class PiState(NamedTuple):
    """The integrators, the velocity estimate and the pose loop's odometry."""

    integrator: np.ndarray  # (2,)
    yf: np.ndarray  # (2,) the estimate of [v, w]
    has_yf: np.ndarray  # (1,) 1.0 once the estimate has started
    pose: np.ndarray  # (3,) the odometry pose of the measured rates
    pose_d: np.ndarray  # (3,) that of the reference rates
    yd_prev: np.ndarray  # (2,) the last reference rates
    has_yd_prev: np.ndarray  # (1,) 1.0 once there is one


def pi_state() -> PiState:
    """A zero :class:`PiState`."""
    return PiState(np.zeros(2), np.zeros(2), np.zeros(1), np.zeros(3), np.zeros(3),
                   np.zeros(2), np.zeros(1))


@njit
def pi_step(pp: PiParams, z: PiState, y: np.ndarray, yd: np.ndarray, out: ControlOut) -> None:
    """``y`` = Y(k) measured, ``yd[i]`` = Y_d(k+i); ``z`` is updated in place."""
    clear_out(out)
    kp, ki, umax, h = pp.kp, pp.ki, pp.u_max, pp.h
    # the outer loop's correction of the reference rates (Kanayama at the current sample)
    sh0 = 0.0
    sh1 = 0.0
    if pp.pose:
        pose, pose_d, yd_prev = z.pose, z.pose_d, z.yd_prev
        if z.has_yd_prev[0] != 0.0:  # the period [k-1, k] just ended
            pose[0], pose[1], pose[2] = odometry_of(pose[0], pose[1], pose[2], y[0], y[1], h)
            pose_d[0], pose_d[1], pose_d[2] = odometry_of(
                pose_d[0], pose_d[1], pose_d[2], 0.5 * (yd_prev[0] + yd[0, 0]),
                0.5 * (yd_prev[1] + yd[0, 1]), h)
        yd_prev[0], yd_prev[1], z.has_yd_prev[0] = yd[0, 0], yd[0, 1], 1.0
        ex, ey, eth = pose_error_of(pose[0], pose[1], pose[2], pose_d[0], pose_d[1], pose_d[2])
        v, w = kanayama_of(yd[0, 0], yd[0, 1], ex, ey, eth, pp.k_x, pp.k_y, pp.k_theta)
        sh0, sh1 = v - yd[0, 0], w - yd[0, 1]
    # the velocity estimate the PI feeds back (a_e = 1: the measurement itself)
    y0, y1 = y[0], y[1]
    if pp.a_e < 1.0:
        yf = z.yf
        if z.has_yf[0] == 0.0:
            yf[0], yf[1], z.has_yf[0] = y0, y1, 1.0
        else:
            yf[0] += pp.a_e * (y0 - yf[0])
            yf[1] += pp.a_e * (y1 - yf[1])
        y0, y1 = yf[0], yf[1]
    err0, err1 = yd[0, 0] + sh0 - y0, yd[0, 1] + sh1 - y1
    w00, w01, w10, w11 = pp.w[0, 0], pp.w[0, 1], pp.w[1, 0], pp.w[1, 1]
    e0, e1 = w00 * err0 + w01 * err1, w10 * err0 + w11 * err1
    a = 1 if yd.shape[0] > 1 else 0  # U(k) acts over the coming period: Y_d(k+1)
    ff0 = 0.0
    ff1 = 0.0
    if pp.feedforward == 0:
        r0, r1 = yd[a, 0] + sh0, yd[a, 1] + sh1
        ff0 = pp.emf[0] * (w00 * r0 + w01 * r1)
        ff1 = pp.emf[1] * (w10 * r0 + w11 * r1)
    zi = z.integrator
    for i in range(2):
        e = e0 if i == 0 else e1
        raw = (ff0 if i == 0 else ff1) + kp * e + zi[i]
        u = min(max(raw, -umax), umax)
        if pp.anti_windup == 0:
            zi[i] = zi[i] + h * (ki * e + pp.kaw * (u - raw))
        elif pp.anti_windup == 1:
            # integrate a channel unless it is saturated and the error pushes further in
            if not (u != raw and np.sign(e) == np.sign(raw)):
                zi[i] = zi[i] + h * ki * e
            else:
                zi[i] = zi[i] + 0.0
        else:
            zi[i] = zi[i] + h * ki * e
        out.u[0, i], out.u_eq[0, i] = u, raw
        if u != raw:
            out.saturated[0] = 1.0
    out.s[0, 0], out.s[0, 1] = err0, err1
    out.s_norm[0] = math.sqrt(err0 * err0 + err1 * err1)
