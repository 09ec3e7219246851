"""One step of the wheel-velocity PI baseline, compiled: the one source of
:meth:`PIController.step` and of the fast driver (the law is documented in core/baseline.py).

``pp`` = (kp, ki, kaw, anti-windup (0 back-calculation, 1 conditional, 2 none), feed-forward
(0 back-EMF, 1 none), u_max, h, W (4, row-major: wheel rates of [v, w]), K_b N (2), the pose
loop on (1) or off (0), its gains (k_x, k_y, k_theta), the estimator's a_e = 1 - exp(-h /
tau_e) (1: none)); ``z`` the integrators and then the loop's state (indices below). ``out``
is the law's record (core/law_kernel.py ``ControlOut``, n = 2): u, u_eq (the unclipped
command), s (the rate error), s_norm and saturated.

The pose loop and the velocity estimator are the robot loop's (core/robot_loop_kernel.py),
from the same functions: the pose is the odometry of the measured rates, the desired pose
that of the reference rates (trapezoid), Kanayama's correction is added to the reference
rates the PI tracks, and the PI's feedback is the measured [v, w] through the first-order
estimator.
"""

from __future__ import annotations

import math

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.law_kernel import ControlOut, clear_out
from arnnedvsc_ros.core.pose_loop import kanayama_of, odometry_of, pose_error_of

(KP, KI, KAW, ANTI_WINDUP, FEEDFORWARD, U_MAX, H, W, EMF, POSE, K, A_E) = (
    0, 1, 2, 3, 4, 5, 6, 7, 11, 13, 14, 17)
PI_SIZE = 18
# z: the integrators (2), the estimate of [v, w] and whether it has started, the odometry
# pose and desired pose (3 each), the last reference rates and whether there is one
(Z_INT, Z_YF, Z_HAS_YF, Z_POSE, Z_POSE_D, Z_YD_PREV, Z_HAS_YD_PREV) = (0, 2, 4, 5, 8, 11, 13)
Z_SIZE = 14


@njit
def pi_step(pp: np.ndarray, z: np.ndarray, y: np.ndarray, yd: np.ndarray,
            out: ControlOut) -> None:
    """``y`` = Y(k) measured, ``yd[i]`` = Y_d(k+i); ``z`` is updated in place."""
    clear_out(out)
    kp, ki, umax, h = pp[KP], pp[KI], pp[U_MAX], pp[H]
    # the outer loop's correction of the reference rates (Kanayama at the current sample)
    sh0 = 0.0
    sh1 = 0.0
    if pp[POSE] != 0.0:
        if z[Z_HAS_YD_PREV] != 0.0:  # the period [k-1, k] just ended
            z[Z_POSE], z[Z_POSE + 1], z[Z_POSE + 2] = odometry_of(
                z[Z_POSE], z[Z_POSE + 1], z[Z_POSE + 2], y[0], y[1], h)
            z[Z_POSE_D], z[Z_POSE_D + 1], z[Z_POSE_D + 2] = odometry_of(
                z[Z_POSE_D], z[Z_POSE_D + 1], z[Z_POSE_D + 2], 0.5 * (z[Z_YD_PREV] + yd[0, 0]),
                0.5 * (z[Z_YD_PREV + 1] + yd[0, 1]), h)
        z[Z_YD_PREV], z[Z_YD_PREV + 1], z[Z_HAS_YD_PREV] = yd[0, 0], yd[0, 1], 1.0
        ex, ey, eth = pose_error_of(z[Z_POSE], z[Z_POSE + 1], z[Z_POSE + 2], z[Z_POSE_D],
                                    z[Z_POSE_D + 1], z[Z_POSE_D + 2])
        v, w = kanayama_of(yd[0, 0], yd[0, 1], ex, ey, eth, pp[K], pp[K + 1], pp[K + 2])
        sh0, sh1 = v - yd[0, 0], w - yd[0, 1]
    # the velocity estimate the PI feeds back (a_e = 1: the measurement itself)
    y0, y1 = y[0], y[1]
    if pp[A_E] < 1.0:
        if z[Z_HAS_YF] == 0.0:
            z[Z_YF], z[Z_YF + 1], z[Z_HAS_YF] = y0, y1, 1.0
        else:
            z[Z_YF] += pp[A_E] * (y0 - z[Z_YF])
            z[Z_YF + 1] += pp[A_E] * (y1 - z[Z_YF + 1])
        y0, y1 = z[Z_YF], z[Z_YF + 1]
    err0, err1 = yd[0, 0] + sh0 - y0, yd[0, 1] + sh1 - y1
    w00, w01, w10, w11 = pp[W], pp[W + 1], pp[W + 2], pp[W + 3]
    e0, e1 = w00 * err0 + w01 * err1, w10 * err0 + w11 * err1
    a = 1 if yd.shape[0] > 1 else 0  # U(k) acts over the coming period: Y_d(k+1)
    ff0 = 0.0
    ff1 = 0.0
    if pp[FEEDFORWARD] == 0.0:
        r0, r1 = yd[a, 0] + sh0, yd[a, 1] + sh1
        ff0 = pp[EMF] * (w00 * r0 + w01 * r1)
        ff1 = pp[EMF + 1] * (w10 * r0 + w11 * r1)
    for i in range(2):
        e = e0 if i == 0 else e1
        raw = (ff0 if i == 0 else ff1) + kp * e + z[i]
        u = min(max(raw, -umax), umax)
        if pp[ANTI_WINDUP] == 0.0:
            z[i] = z[i] + h * (ki * e + pp[KAW] * (u - raw))
        elif pp[ANTI_WINDUP] == 1.0:
            # integrate a channel unless it is saturated and the error pushes further in
            if not (u != raw and np.sign(e) == np.sign(raw)):
                z[i] = z[i] + h * ki * e
            else:
                z[i] = z[i] + 0.0
        else:
            z[i] = z[i] + h * ki * e
        out.u[0, i], out.u_eq[0, i] = u, raw
        if u != raw:
            out.saturated[0] = 1.0
    out.s[0, 0], out.s[0, 1] = err0, err1
    out.s_norm[0] = math.sqrt(err0 * err0 + err1 * err1)
