"""One step of the robot loop around the law, compiled: the one source of
:meth:`RobotLoop.step` and of the fast driver. The loop (velocity estimator, internal-model
feedback through F, innovation learning, Kanayama's pose loop) is documented in
core/robot_loop.py.

``cp`` holds the configuration (indices below), ``rs`` the scalar state (indices below); the
ring buffers are ``comps`` (p+1, 2), the compensations sigma Delta2_hat by the step that made
them, oldest first; ``steps`` (p+1, L) their network step buffers with ``valid`` (p+1,) and
``sat`` (p+1,) whether that step saturated; ``hist`` (ny+1, 2) and ``uhist`` (nu+1, 2) the
learning-filtered Y and U, newest first; ``scr`` = (a (p+2, 2), vectors (4, 2), (2, 2))
scratch. ``law`` is the law kernel's records (``DVSC.law()``), ``out`` the law's output
record (core/law_kernel.py).
"""

from __future__ import annotations

import numpy as np

from arnnedvsc_ros.core import law_kernel as lk
from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.law_kernel import shift_in
from arnnedvsc_ros.core.plants.nominal_kernel import model_eval
from arnnedvsc_ros.core.pose_loop import (
    bounded_correction,
    kanayama_of,
    odometry_of,
    pose_error_of,
)
from arnnedvsc_ros.core.rnn_kernel import offsets, rnn_update_innovation

# cp indices
(C_H, C_MODEL_FEEDBACK, C_A_F, C_A_E, C_A_L, C_LEARN, C_LEARN_SAT, C_BAND, C_POSE, C_K,
 C_T1, C_NOISE, C_A_V, C_A_C, C_A_S, C_HALF_TRACK, C_WHEEL_MAX) = (
    0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 13, 15, 17, 18, 19, 20, 21)
CONFIG_SIZE = 22
# rs indices
(YF, HAS_YF, YHAT, HAS_YHAT, Z1, Z2, POSE, POSE_D, YD_PREV, HAS_YD_PREV, YL, HAS_YL, UL,
 HAS_UL, MODEL_ERROR, DELTA_HAT, NHIST, YHATF, EVAR, EPREV, NVAR, EPS_SLOW) = (
    0, 2, 3, 5, 6, 8, 10, 13, 16, 18, 19, 21, 22, 24, 25, 27, 29, 30, 32, 34, 36, 37)
STATE_SIZE = 39
WARM_UP = 20.0  # samples of the one-step error seen before the noise scale lets learning in


@njit
def robot_step(cp: np.ndarray, rs: np.ndarray, comps: np.ndarray, steps: np.ndarray,
               valid: np.ndarray, sat: np.ndarray, hist: np.ndarray, uhist: np.ndarray,
               scr: tuple, y: np.ndarray, yd: np.ndarray, out: lk.ControlOut,
               law: lk.Law) -> int:
    """``y`` = the measured Y(k); ``yd[i]`` = Y_d(k+i), i = 0..p+1; returns the law's status."""
    model, yh, uh = law.model, law.state.y_hist, law.state.u_hist
    ny, nu, net = law.params.ny, law.params.nu, law.net
    h = cp[C_H]
    ydm, vec, f2 = scr
    yf, yhat, f1, err = vec[0], vec[1], vec[2], vec[3]
    if rs[HAS_YD_PREV] != 0.0:  # the period [k-1, k] just ended
        rs[POSE], rs[POSE + 1], rs[POSE + 2] = odometry_of(rs[POSE], rs[POSE + 1], rs[POSE + 2],
                                                           y[0], y[1], h)
        rs[POSE_D], rs[POSE_D + 1], rs[POSE_D + 2] = odometry_of(
            rs[POSE_D], rs[POSE_D + 1], rs[POSE_D + 2], 0.5 * (rs[YD_PREV] + yd[0, 0]),
            0.5 * (rs[YD_PREV + 1] + yd[0, 1]), h)
    rs[YD_PREV], rs[YD_PREV + 1], rs[HAS_YD_PREV] = yd[0, 0], yd[0, 1], 1.0
    # the outer loop's correction of the reference rates (Kanayama at the current sample)
    sh0 = 0.0
    sh1 = 0.0
    if cp[C_POSE] != 0.0:
        ex, ey, eth = pose_error_of(rs[POSE], rs[POSE + 1], rs[POSE + 2], rs[POSE_D],
                                    rs[POSE_D + 1], rs[POSE_D + 2])
        v, w = kanayama_of(yd[0, 0], yd[0, 1], ex, ey, eth, cp[C_K], cp[C_K + 1], cp[C_K + 2])
        sh0, sh1 = bounded_correction(yd[0, 0], yd[0, 1], v - yd[0, 0], w - yd[0, 1],
                                      cp[C_HALF_TRACK], cp[C_WHEEL_MAX])
    if rs[HAS_YF] == 0.0:
        rs[YF], rs[YF + 1], rs[HAS_YF] = y[0], y[1], 1.0
    else:
        a_e = cp[C_A_E]
        rs[YF] = rs[YF] + a_e * (y[0] - rs[YF])
        rs[YF + 1] = rs[YF + 1] + a_e * (y[1] - rs[YF + 1])
    yf[0], yf[1] = rs[YF], rs[YF + 1]
    for j in range(yd.shape[0]):
        ydm[j, 0], ydm[j, 1] = yd[j, 0], yd[j, 1]
    if cp[C_MODEL_FEEDBACK] == 0.0:  # measured feedback: the law on the estimate
        ydm[:, 0] += sh0
        ydm[:, 1] += sh1
        return lk.law_step(law, yf, ydm, out)
    if rs[HAS_YHAT] == 0.0:
        # the model starts where the law's history does (at rest on the DMR), not at the
        # first measurement: a noisy first sample would kick the model's -a0 mode and the
        # inputs would alternate for the first ~0.1 s (7 V steps with encoder noise)
        rs[YHAT], rs[YHAT + 1], rs[HAS_YHAT] = yh[0, 0], yh[0, 1], 1.0
    yhat[0], yhat[1] = rs[YHAT], rs[YHAT + 1]
    # the model's output through the estimator's own low-pass: compared with the estimate, the
    # estimator's lag cancels (eps = F_e (Y - Yhat)); against Yhat itself a ramp of slope s
    # left a standing error tau_e s that the feedback then put into the output
    if rs[HAS_YHAT] == 1.0:
        rs[YHATF], rs[YHATF + 1], rs[HAS_YHAT] = yhat[0], yhat[1], 2.0
    else:
        rs[YHATF] += cp[C_A_E] * (yhat[0] - rs[YHATF])
        rs[YHATF + 1] += cp[C_A_E] * (yhat[1] - rs[YHATF + 1])
    eps0, eps1 = yf[0] - rs[YHATF], yf[1] - rs[YHATF + 1]
    rs[MODEL_ERROR], rs[MODEL_ERROR + 1] = eps0, eps1
    # F on the pose correction and the model error alike
    a = cp[C_A_F]
    x0, x1 = sh0 - eps0, sh1 - eps1
    rs[Z1] += a * (x0 - rs[Z1])
    rs[Z1 + 1] += a * (x1 - rs[Z1 + 1])
    rs[Z2] += a * (rs[Z1] - rs[Z2])
    rs[Z2 + 1] += a * (rs[Z1 + 1] - rs[Z2 + 1])
    learn = cp[C_LEARN] != 0.0
    p = law.params.preview
    if learn:
        a_l = cp[C_A_L]
        if rs[HAS_YL] == 0.0:
            rs[YL], rs[YL + 1], rs[HAS_YL] = y[0], y[1], 1.0
        else:
            rs[YL] = rs[YL] + a_l * (y[0] - rs[YL])
            rs[YL + 1] = rs[YL + 1] + a_l * (y[1] - rs[YL + 1])
        ua0, ua1 = uh[p, 0], uh[p, 1]  # U(k-d)
        if rs[HAS_UL] == 0.0:
            rs[UL], rs[UL + 1], rs[HAS_UL] = ua0, ua1, 1.0
        else:
            rs[UL] = rs[UL] + a_l * (ua0 - rs[UL])
            rs[UL + 1] = rs[UL + 1] + a_l * (ua1 - rs[UL + 1])
        shift_in(hist, rs[YL:YL + 2])
        shift_in(uhist, rs[UL:UL + 2])
        rs[NHIST] = min(rs[NHIST] + 1.0, float(hist.shape[0]))
        # the estimate of the output k was made at step k - p - 1: learn its one-step error
        if valid[0] != 0.0 and (cp[C_LEARN_SAT] != 0.0 or sat[0] == 0.0):
            e0 = 0.0
            e1 = 0.0
            if rs[NHIST] > ny and rs[NHIST] > nu:
                model_eval(model, hist[1:ny + 1], uhist[1:nu + 1], f1, f2)
                e0 = hist[0, 0] - (f1[0] + (f2[0, 0] * uhist[0, 0] + f2[0, 1] * uhist[0, 1])) \
                    - rs[DELTA_HAT]
                e1 = hist[0, 1] - (f1[1] + (f2[1, 0] * uhist[0, 0] + f2[1, 1] * uhist[0, 1])) \
                    - rs[DELTA_HAT + 1]
            # the rate falls where the one-step error is noise: each channel's step is scaled
            # by 1 / (1 + (v / s^2)^2), v the running mean of (e(k) - e(k-1))^2 / 2, which is
            # the variance of white noise but ~0 for a bias or a step, so a model error or a
            # disturbance is learned at the full rate (robot.learning_noise_level s; 0: off)
            a_v = cp[C_A_V]
            d0, d1 = e0 - rs[EPREV], e1 - rs[EPREV + 1]
            rs[EPREV], rs[EPREV + 1] = e0, e1
            rs[NVAR] += 1.0
            a_n = max(a_v, 1.0 / rs[NVAR])  # the plain mean until the window is full
            rs[EVAR] += a_n * (0.5 * d0 * d0 - rs[EVAR])
            rs[EVAR + 1] += a_n * (0.5 * d1 * d1 - rs[EVAR + 1])
            q0 = 1.0
            q1 = 1.0
            s0, s1 = cp[C_NOISE] ** 2, cp[C_NOISE + 1] ** 2
            # v is also never below this sample's own d^2 / 2: the first encoder count after a
            # still spell (a 0.049 m/s jump, v ~ 0 before it) is not learnt at the full rate
            if s0 > 0.0:
                r0 = max(rs[EVAR], 0.5 * d0 * d0) / s0
                q0 = 1.0 / (1.0 + r0 * r0)
            if s1 > 0.0:
                r1 = max(rs[EVAR + 1], 0.5 * d1 * d1) / s1
                q1 = 1.0 / (1.0 + r1 * r1)
            # no learning before v has seen one window of samples (from 0 it would call any
            # start "clean": at rest under encoder noise the first 20 samples taught a bias
            # that the model then integrated into a drift, and the law banged +-24 V)
            if (s0 > 0.0 or s1 > 0.0) and rs[NVAR] < WARM_UP:
                q0 = 0.0
                q1 = 0.0
            err[0], err[1] = -cp[C_T1] * e0 * q0, -cp[C_T1 + 1] * e1 * q1
            if not abs(y[0]) > cp[C_BAND]:
                err[0] *= 0.0
            if not abs(y[1]) > cp[C_BAND + 1]:
                err[1] *= 0.0
            rnn_update_innovation(net.w1, net.w2, net.w3, net.rates, steps[0], err)
    ydm[:, 0] += rs[Z2]
    ydm[:, 1] += rs[Z2 + 1]
    status = lk.law_step(law, yhat, ydm, out)
    if status != 0:
        return status
    lst = net.step
    if learn:
        for j in range(p):
            for i in range(steps.shape[1]):
                steps[j, i] = steps[j + 1, i]
            valid[j] = valid[j + 1]
            sat[j] = sat[j + 1]
            comps[j, 0], comps[j, 1] = comps[j + 1, 0], comps[j + 1, 1]
        for i in range(steps.shape[1]):
            steps[p, i] = lst[i]
        valid[p] = 1.0
        sat[p] = out.saturated[0]
        c0 = 0.0
        c1 = 0.0
        if out.learning[0] != 0.0:
            od = offsets(net.w1.shape[0], 2)[1]  # sigma Delta2_hat, the law's compensation
            c0, c1 = out.sigma[0] * lst[od], out.sigma[0] * lst[od + 1]
        comps[p, 0], comps[p, 1] = c0, c1
    # Yhat(k+1): the law's prediction plus the learned part for k+1 (made at step k - p)
    rs[DELTA_HAT] = -comps[0, 0] / cp[C_T1]
    rs[DELTA_HAT + 1] = -comps[0, 1] / cp[C_T1 + 1]
    rs[YHAT] = out.y_pred[0, 0] + rs[DELTA_HAT]
    rs[YHAT + 1] = out.y_pred[0, 1] + rs[DELTA_HAT + 1]
    if cp[C_A_C] > 0.0:
        correct_model(cp[C_A_C], cp[C_A_S], rs, yh)
    return 0


@njit
def correct_model(b: float, a_s: float, rs: np.ndarray, yh: np.ndarray) -> None:
    """Move the fast part of the model error into the model (robot.model_correction_*).

    Per channel, with eps the model error and eps_s its low-pass (coefficient ``a_s``):
    D = b (eps - eps_s) is added to the model's output Yhat, to its low-passed twin, to the
    law's Y history and to both states of F. Target and model move together, so the law's
    error Y_d + F[c - eps] - Yhat, and with it the command, is not changed by the move; the
    next eps is D smaller. So the model's state follows the robot's through an event the
    model does not know (a wheel slip, a breakaway), where an open-loop model's offset
    decays only at the model's own mechanical rate and F's lag on that slow change puts it
    into the output. The slow part eps_s is left to F, whose F(1) = 1 keeps removing a
    constant model error without a steady-state error (moving all of eps would leave
    b / a_F of it).
    """
    for c in range(2):
        e = rs[MODEL_ERROR + c]
        rs[EPS_SLOW + c] += a_s * (e - rs[EPS_SLOW + c])
        d = b * (e - rs[EPS_SLOW + c])
        rs[YHAT + c] += d
        rs[YHATF + c] += d
        rs[Z1 + c] += d
        rs[Z2 + c] += d
        for j in range(yh.shape[0]):
            yh[j, c] += d
