"""One step of the robot loop around the law, compiled: the one source of
:meth:`RobotLoop.step` and of the fast driver. The loop (velocity estimator, internal-model
feedback through F, innovation learning, Kanayama's pose loop) is documented in
core/loops/robot_loop.py.

The kernel reads :class:`RobotParams` (the configuration) and steps :class:`LoopState` (the
estimator, the model, F, the pose loop and the learning's filters) and :class:`LearningQueue`
(the steps whose one-step error is not measured yet) in place; ``law`` is the law kernel's
records (``DVSC.law()``), ``out`` the law's output record (core/law/law_kernel.py).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.law import control_out as co
from arnnedvsc_ros.core.law import law_kernel as lk
from arnnedvsc_ros.core.law.law_kernel import shift_in
from arnnedvsc_ros.core.loops.pose_loop import (
    bounded_correction,
    kanayama_of,
    odometry_of,
    pose_error_of,
)
from arnnedvsc_ros.core.loops.velocity_observer import ObserverState, observe
from arnnedvsc_ros.core.network.rnn_kernel import offsets, rnn_update_innovation
from arnnedvsc_ros.core.plants.nominal_kernel import model_eval


class RobotParams(NamedTuple):
    """The loop's configuration (core/loops/robot_loop.py ``RobotLoopConfig``, as rates)."""

    h: float
    model_feedback: bool  # robot.feedback model (else measured)
    a_f: float  # F's 1 - exp(-h / tau_F)
    a_e: float  # the estimator's (1: none)
    a_l: float  # the learning filter's
    learn: bool
    learn_sat: bool  # learn from steps that saturated
    band: np.ndarray  # (2,) the learning's dead band
    pose: bool  # Kanayama's pose loop on
    k: np.ndarray  # (3,) k_x, k_y, k_theta
    t1: np.ndarray  # (2,) the law's T1
    noise: np.ndarray  # (2,) robot.learning_noise_level s
    a_v: float  # the noise variance's running mean
    a_c: float  # the model correction's (0: off)
    a_s: float  # its slow part's
    half_track: float
    wheel_max: float  # the pose correction's wheel-speed bound (0: none)
    observe: bool  # run the velocity observer (core/loops/velocity_observer.py)
    observer_control: bool  # robot.velocity_estimator observer: Yf is its estimate
    learn_source: int  # robot.learning_source: LEARN_MEASURED | LEARN_OBSERVER | LEARN_TRUTH
    l1: float  # the observer's gains
    l2: float
    learned_preview: bool  # robot.learned_preview: the law's preview carries delta_hat


class LoopState(NamedTuple):
    """The loop's state; a ``has_*`` flag is 1.0 once its value has started."""

    yf: np.ndarray  # (2,) the velocity estimate Yf
    has_yf: np.ndarray  # (1,)
    yhat: np.ndarray  # (2,) the model's Yhat(k)
    has_yhat: np.ndarray  # (1,) 0, 1 (started), 2 (its low-pass started too)
    z1: np.ndarray  # (2,) F's first state
    z2: np.ndarray  # (2,) F's output
    pose: np.ndarray  # (3,) the odometry pose of the measured rates
    pose_d: np.ndarray  # (3,) that of the reference rates
    yd_prev: np.ndarray  # (2,) the last reference rates
    has_yd_prev: np.ndarray  # (1,)
    yl: np.ndarray  # (2,) the learning-filtered Y
    has_yl: np.ndarray  # (1,)
    ul: np.ndarray  # (2,) the learning-filtered U(k-d)
    has_ul: np.ndarray  # (1,)
    model_error: np.ndarray  # (2,) eps = Yf - Yhat_f
    delta_hat: np.ndarray  # (2,) the learned correction for Yhat(k+1)
    nhist: np.ndarray  # (1,) the filled rows of the learning histories
    yhatf: np.ndarray  # (2,) Yhat through the estimator's low-pass
    evar: np.ndarray  # (2,) the one-step error's noise variance v
    eprev: np.ndarray  # (2,) the last one-step error
    nvar: np.ndarray  # (1,) samples seen by v
    eps_slow: np.ndarray  # (2,) eps's slow part


def loop_state() -> LoopState:
    """A zero :class:`LoopState` (the sizes its fields' comments give)."""
    size = {"has_yf": 1, "has_yhat": 1, "has_yd_prev": 1, "has_yl": 1, "has_ul": 1,
            "nhist": 1, "nvar": 1, "pose": 3, "pose_d": 3}
    return LoopState(*(np.zeros(size.get(name, 2)) for name in LoopState._fields))


class LearningQueue(NamedTuple):
    """The innovation law's pending steps and histories."""

    comps: np.ndarray  # (p+1, 2) sigma Delta2_hat by the step that made it, oldest first
    steps: np.ndarray  # (p+1, L) those steps' network buffers
    valid: np.ndarray  # (p+1,) 1.0 where a step is pending
    sat: np.ndarray  # (p+1,) 1.0 where that step saturated
    hist: np.ndarray  # (ny+1, 2) the learning-filtered Y, newest first
    uhist: np.ndarray  # (nu+1, 2) the learning-filtered U, newest first


class LoopScratch(NamedTuple):
    """Work arrays, and the true rates of this step (an offline driver's, for
    robot.learning_source truth)."""

    ydm: np.ndarray  # (p+2, 2) the law's reference rows
    vec: np.ndarray  # (4, 2)
    f2: np.ndarray  # (2, 2)
    y_true: np.ndarray  # (2,) the robot's true Y(k)
    dy: np.ndarray  # (p, 2) the learned parts of the model's Yhat(k+1..k+p)


# robot.learning_source: what the learning's one-step error is computed on
LEARN_MEASURED, LEARN_OBSERVER, LEARN_TRUTH = 0, 1, 2


WARM_UP = 20.0  # samples of the one-step error seen before the noise scale lets learning in


@njit
def robot_step(cp: RobotParams, rs: LoopState, lq: LearningQueue, scr: LoopScratch,
               ob: ObserverState, y: np.ndarray, yd: np.ndarray, out: co.ControlOut,
               law: lk.Law) -> int:
    """``y`` = the measured Y(k); ``yd[i]`` = Y_d(k+i), i = 0..p+1; returns the law's status.

    The parts, in order: the poses and the outer loop's correction (:func:`pose_correction`),
    the estimate (:func:`estimate_of`), the model error through F (:func:`model_error`), the
    network's one-step learning (:func:`learn_one_step`), the law, the learning queue
    (:func:`queue_step`) and the model's next output.
    """
    yh = law.state.y_hist
    ydm, vec, f2, y_true, dy = scr
    yf, yhat, f1, err = vec[0], vec[1], vec[2], vec[3]
    sh0, sh1 = pose_correction(cp, rs, y, yd)
    if cp.observe:
        observe(ob, law.model, cp.h, cp.l1, cp.l2, y, law.state.u_hist[law.params.preview])
    estimate_of(cp, rs, ob.v if cp.observer_control else y, yf)
    for j in range(yd.shape[0]):
        ydm[j, 0], ydm[j, 1] = yd[j, 0], yd[j, 1]
    if not cp.model_feedback:  # measured feedback: the law on the estimate
        ydm[:, 0] += sh0
        ydm[:, 1] += sh1
        return lk.law_step(law, yf, ydm, out)
    model_error(cp, rs, yh, yf, yhat, sh0, sh1)
    learn = cp.learn
    if learn:
        y_learn = y
        if cp.learn_source == LEARN_OBSERVER:
            y_learn = ob.v
        elif cp.learn_source == LEARN_TRUTH:
            y_learn = y_true
        learn_one_step(cp, rs, lq, law, y_learn, f1, f2, err)
    ydm[:, 0] += rs.z2[0]
    ydm[:, 1] += rs.z2[1]
    comps = lq[0]
    if cp.learned_preview:
        # the law's preview of Yhat(k+j) carries the part learned for k+j (made at step
        # k+j-p-1, comps[j]), as the model's output will: without it the law aims from a
        # preview delta_hat off the model it steers, and that offset reaches Y (issue 17)
        for j in range(dy.shape[0]):
            dy[j, 0] = -comps[j + 1, 0] / cp.t1[0]
            dy[j, 1] = -comps[j + 1, 1] / cp.t1[1]
    status = lk.law_step_learned(law, yhat, ydm, out, dy, cp.learned_preview)
    if status != 0:
        return status
    if learn:
        queue_step(lq, law, out)
    # Yhat(k+1): the law's prediction plus the learned part for k+1 (made at step k - p),
    # already in the prediction with robot.learned_preview
    rs.delta_hat[0] = -comps[0, 0] / cp.t1[0]
    rs.delta_hat[1] = -comps[0, 1] / cp.t1[1]
    if cp.learned_preview:
        rs.yhat[0], rs.yhat[1] = out.y_pred[0, 0], out.y_pred[0, 1]
    else:
        rs.yhat[0] = out.y_pred[0, 0] + rs.delta_hat[0]
        rs.yhat[1] = out.y_pred[0, 1] + rs.delta_hat[1]
    if cp.a_c > 0.0:
        correct_model(cp.a_c, cp.a_s, rs, yh)
    return 0


@njit
def pose_correction(cp: RobotParams, rs: LoopState, y: np.ndarray, yd: np.ndarray
                    ) -> tuple[float, float]:
    """The measured and desired poses advanced over [k-1, k] (odometry), and the outer loop's
    correction of the reference rates (Kanayama at the current sample; 0 without the pose
    loop)."""
    h = cp.h
    if rs.has_yd_prev[0] != 0.0:  # the period [k-1, k] just ended
        rs.pose[0], rs.pose[1], rs.pose[2] = odometry_of(rs.pose[0], rs.pose[1], rs.pose[2],
                                                           y[0], y[1], h)
        rs.pose_d[0], rs.pose_d[1], rs.pose_d[2] = odometry_of(
            rs.pose_d[0], rs.pose_d[1], rs.pose_d[2], 0.5 * (rs.yd_prev[0] + yd[0, 0]),
            0.5 * (rs.yd_prev[1] + yd[0, 1]), h)
    rs.yd_prev[0], rs.yd_prev[1], rs.has_yd_prev[0] = yd[0, 0], yd[0, 1], 1.0
    # the outer loop's correction of the reference rates (Kanayama at the current sample)
    sh0 = 0.0
    sh1 = 0.0
    if cp.pose:
        ex, ey, eth = pose_error_of(rs.pose[0], rs.pose[1], rs.pose[2], rs.pose_d[0],
                                    rs.pose_d[1], rs.pose_d[2])
        v, w = kanayama_of(yd[0, 0], yd[0, 1], ex, ey, eth, cp.k[0], cp.k[1], cp.k[2])
        sh0, sh1 = bounded_correction(yd[0, 0], yd[0, 1], v - yd[0, 0], w - yd[0, 1],
                                      cp.half_track, cp.wheel_max)
    return sh0, sh1


@njit
def estimate_of(cp: RobotParams, rs: LoopState, y: np.ndarray, yf: np.ndarray) -> None:
    """The estimate F_e Y (the first-order low-pass of ``y``: the measurement, or the
    observer's estimate with a_e = 1) into ``yf``."""
    if rs.has_yf[0] == 0.0:
        rs.yf[0], rs.yf[1], rs.has_yf[0] = y[0], y[1], 1.0
    else:
        a_e = cp.a_e
        rs.yf[0] = rs.yf[0] + a_e * (y[0] - rs.yf[0])
        rs.yf[1] = rs.yf[1] + a_e * (y[1] - rs.yf[1])
    yf[0], yf[1] = rs.yf[0], rs.yf[1]


@njit
def model_error(cp: RobotParams, rs: LoopState, yh: np.ndarray, yf: np.ndarray,
                yhat: np.ndarray, sh0: float, sh1: float) -> None:
    """The model's output Yhat into ``yhat``, the model error eps = F_e (Y - Yhat), and F
    (the two low-pass states z1, z2) on the pose correction minus eps."""
    if rs.has_yhat[0] == 0.0:
        # the model starts where the law's history does (at rest on the DMR), not at the
        # first measurement: a noisy first sample would kick the model's -a0 mode and the
        # inputs would alternate for the first ~0.1 s (7 V steps with encoder noise)
        rs.yhat[0], rs.yhat[1], rs.has_yhat[0] = yh[0, 0], yh[0, 1], 1.0
    yhat[0], yhat[1] = rs.yhat[0], rs.yhat[1]
    # the model's output through the estimator's own low-pass: compared with the estimate, the
    # estimator's lag cancels (eps = F_e (Y - Yhat)); against Yhat itself a ramp of slope s
    # left a standing error tau_e s that the feedback then put into the output
    if rs.has_yhat[0] == 1.0:
        rs.yhatf[0], rs.yhatf[1], rs.has_yhat[0] = yhat[0], yhat[1], 2.0
    else:
        rs.yhatf[0] += cp.a_e * (yhat[0] - rs.yhatf[0])
        rs.yhatf[1] += cp.a_e * (yhat[1] - rs.yhatf[1])
    eps0, eps1 = yf[0] - rs.yhatf[0], yf[1] - rs.yhatf[1]
    rs.model_error[0], rs.model_error[1] = eps0, eps1
    # F on the pose correction and the model error alike
    a = cp.a_f
    x0, x1 = sh0 - eps0, sh1 - eps1
    rs.z1[0] += a * (x0 - rs.z1[0])
    rs.z1[1] += a * (x1 - rs.z1[1])
    rs.z2[0] += a * (rs.z1[0] - rs.z2[0])
    rs.z2[1] += a * (rs.z1[1] - rs.z2[1])


@njit
def learn_one_step(cp: RobotParams, rs: LoopState, lq: LearningQueue, law: lk.Law,
                   y: np.ndarray, f1: np.ndarray, f2: np.ndarray, err: np.ndarray) -> None:
    """The network learns the one-step error of the estimate made p + 1 steps ago, on the
    low-passed output and input histories, scaled down where that error is noise."""
    model, uh = law.model, law.state.u_hist
    ny, nu, net = law.params.ny, law.params.nu, law.net
    p = law.params.preview
    _comps, steps, valid, sat, hist, uhist = lq
    a_l = cp.a_l
    if rs.has_yl[0] == 0.0:
        rs.yl[0], rs.yl[1], rs.has_yl[0] = y[0], y[1], 1.0
    else:
        rs.yl[0] = rs.yl[0] + a_l * (y[0] - rs.yl[0])
        rs.yl[1] = rs.yl[1] + a_l * (y[1] - rs.yl[1])
    ua0, ua1 = uh[p, 0], uh[p, 1]  # U(k-d)
    if rs.has_ul[0] == 0.0:
        rs.ul[0], rs.ul[1], rs.has_ul[0] = ua0, ua1, 1.0
    else:
        rs.ul[0] = rs.ul[0] + a_l * (ua0 - rs.ul[0])
        rs.ul[1] = rs.ul[1] + a_l * (ua1 - rs.ul[1])
    shift_in(hist, rs.yl)
    shift_in(uhist, rs.ul)
    rs.nhist[0] = min(rs.nhist[0] + 1.0, float(hist.shape[0]))
    # the estimate of the output k was made at step k - p - 1: learn its one-step error
    if valid[0] != 0.0 and (cp.learn_sat or sat[0] == 0.0):
        e0 = 0.0
        e1 = 0.0
        if rs.nhist[0] > ny and rs.nhist[0] > nu:
            model_eval(model, hist[1:ny + 1], uhist[1:nu + 1], f1, f2)
            e0 = hist[0, 0] - (f1[0] + (f2[0, 0] * uhist[0, 0] + f2[0, 1] * uhist[0, 1])) \
                - rs.delta_hat[0]
            e1 = hist[0, 1] - (f1[1] + (f2[1, 0] * uhist[0, 0] + f2[1, 1] * uhist[0, 1])) \
                - rs.delta_hat[1]
        # the rate falls where the one-step error is noise: each channel's step is scaled
        # by 1 / (1 + (v / s^2)^2), v the running mean of (e(k) - e(k-1))^2 / 2, which is
        # the variance of white noise but ~0 for a bias or a step, so a model error or a
        # disturbance is learned at the full rate (robot.learning_noise_level s; 0: off)
        a_v = cp.a_v
        d0, d1 = e0 - rs.eprev[0], e1 - rs.eprev[1]
        rs.eprev[0], rs.eprev[1] = e0, e1
        rs.nvar[0] += 1.0
        a_n = max(a_v, 1.0 / rs.nvar[0])  # the plain mean until the window is full
        rs.evar[0] += a_n * (0.5 * d0 * d0 - rs.evar[0])
        rs.evar[1] += a_n * (0.5 * d1 * d1 - rs.evar[1])
        q0 = 1.0
        q1 = 1.0
        s0, s1 = cp.noise[0] ** 2, cp.noise[1] ** 2
        # v is also never below this sample's own d^2 / 2: the first encoder count after a
        # still spell (a 0.049 m/s jump, v ~ 0 before it) is not learnt at the full rate
        if s0 > 0.0:
            r0 = max(rs.evar[0], 0.5 * d0 * d0) / s0
            q0 = 1.0 / (1.0 + r0 * r0)
        if s1 > 0.0:
            r1 = max(rs.evar[1], 0.5 * d1 * d1) / s1
            q1 = 1.0 / (1.0 + r1 * r1)
        # no learning before v has seen one window of samples (from 0 it would call any
        # start "clean": at rest under encoder noise the first 20 samples taught a bias
        # that the model then integrated into a drift, and the law banged +-24 V)
        if (s0 > 0.0 or s1 > 0.0) and rs.nvar[0] < WARM_UP:
            q0 = 0.0
            q1 = 0.0
        err[0], err[1] = -cp.t1[0] * e0 * q0, -cp.t1[1] * e1 * q1
        if not abs(y[0]) > cp.band[0]:
            err[0] *= 0.0
        if not abs(y[1]) > cp.band[1]:
            err[1] *= 0.0
        rnn_update_innovation(net.w1, net.w2, net.w3, net.rates, steps[0], err)


@njit
def queue_step(lq: LearningQueue, law: lk.Law, out: co.ControlOut) -> None:
    """The learning queue moves on one step: this step's network step, validity, saturation
    and the law's compensation enter at its end."""
    comps, steps, valid, sat = lq[0], lq[1], lq[2], lq[3]
    net = law.net
    p = law.params.preview
    lst = net.step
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


@njit
def correct_model(b: float, a_s: float, rs: LoopState, yh: np.ndarray) -> None:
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
        e = rs.model_error[c]
        rs.eps_slow[c] += a_s * (e - rs.eps_slow[c])
        d = b * (e - rs.eps_slow[c])
        rs.yhat[c] += d
        rs.yhatf[c] += d
        rs.z1[c] += d
        rs.z2[c] += d
        for j in range(yh.shape[0]):
            yh[j, c] += d
