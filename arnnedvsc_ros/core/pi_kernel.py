"""One step of the wheel-velocity PI baseline, compiled: the one source of
:meth:`PIController.step` and of the fast driver (the law is documented in core/baseline.py).

``pp`` = (kp, ki, kaw, anti-windup (0 back-calculation, 1 conditional, 2 none), feed-forward
(0 back-EMF, 1 none), u_max, h, W (4, row-major: wheel rates of [v, w]), K_b N (2)); ``z`` the
integrators. ``out`` has the law kernel's layout (core/law_kernel.py, n = 2).
"""

from __future__ import annotations

import math

import numpy as np

from arnnedvsc_ros.core import law_kernel as lk
from arnnedvsc_ros.core.jit import njit

(KP, KI, KAW, ANTI_WINDUP, FEEDFORWARD, U_MAX, H, W, EMF) = (0, 1, 2, 3, 4, 5, 6, 7, 11)
PI_SIZE = 13


@njit
def pi_step(pp: np.ndarray, z: np.ndarray, y: np.ndarray, yd: np.ndarray,
            out: np.ndarray) -> None:
    """``y`` = Y(k) measured, ``yd[i]`` = Y_d(k+i); ``z`` is updated in place."""
    out[:] = 0.0
    err0, err1 = yd[0, 0] - y[0], yd[0, 1] - y[1]
    w00, w01, w10, w11 = pp[W], pp[W + 1], pp[W + 2], pp[W + 3]
    e0, e1 = w00 * err0 + w01 * err1, w10 * err0 + w11 * err1
    a = 1 if yd.shape[0] > 1 else 0  # U(k) acts over the coming period: Y_d(k+1)
    ff0 = 0.0
    ff1 = 0.0
    if pp[FEEDFORWARD] == 0.0:
        ff0 = pp[EMF] * (w00 * yd[a, 0] + w01 * yd[a, 1])
        ff1 = pp[EMF + 1] * (w10 * yd[a, 0] + w11 * yd[a, 1])
    kp, ki, umax, h = pp[KP], pp[KI], pp[U_MAX], pp[H]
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
        out[2 * lk.U + i], out[2 * lk.U_EQ + i] = u, raw
        if u != raw:
            out[10 + lk.SATURATED] = 1.0
    out[2 * lk.S], out[2 * lk.S + 1] = err0, err1
    out[10 + lk.S_NORM] = math.sqrt(err0 * err0 + err1 * err1)
