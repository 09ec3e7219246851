"""The robot-ready loop around the paper's law: velocity estimator, internal-model feedback
and its model correction, innovation learning and the outer pose loop (all beyond the paper;
docs/design-notes.md).

Why. The paper's equivalent control (7)/(22) inverts the nominal model over d = 2 samples, in
which a volt moves v by only ~4e-5 m/s: every m/s of measurement noise or of model error
becomes ~2e4 V. Closed around the measured Y it bangs between the supply limits under encoder
noise or a 30 % friction error. Closed around a model it is smooth, and the model error can
then be fed back through a low-pass filter: internal-model control (IMC; Morari & Zafiriou,
"Robust Process Control", 1989):

    Yhat(k+1) = F1bar(Xhat(k+1)) + F2bar U(k+1-d) + delta_hat(k+1)     (the law's own prediction
                                                                         plus the learned part)
    eps(k)    = Yf(k) - Yhat_f(k)                                        (model error)
    eps_F     = F(z) eps,  F = (a / (1 - (1-a) z^-1))^2,  a = 1 - exp(-h / tau)
    the law   = ARNNEDVSC on Yhat, tracking Y_d + F(z) [c - eps]   (c: the pose correction)

With F(1) = 1 any constant model error is removed without a steady-state error, and the
network, trained on the one-step model error (``rnn_update_innovation``), carries the model
error so that eps, and with it the feedback, stays small. ``Yf`` is the measured Y through a
first-order low-pass (the velocity estimator for encoder rates; tau_e = 0 passes Y through)
and ``Yhat_f`` the model's output through the same low-pass, so that the estimator's lag
cancels in eps (against Yhat itself a ramp of slope s left tau_e s in eps, and the feedback
put it into the output).

Learning rate under noise (``robot.learning_noise_level`` s): each channel's step is scaled
by 1 / (1 + (v / s^2)^2), v the running mean of (e(k) - e(k-1))^2 / 2 over
``NOISE_TIME_CONSTANT``. For white noise of variance q that is q; for a bias, a drift or a
step (a model error, a disturbance) it is ~0, so the network learns those at the full rate
and encoder noise hardly at all (the square makes the fall steep: 1/2 at v = s^2, 1 % at
10 s^2). v is never taken below the sample's own (e(k) - e(k-1))^2 / 2, so a lone jump (the
first encoder count after the robot stood still, or a step of a disturbance) is not learnt
at the full rate in the sample it appears; a step is learnt from the next sample on. v
starts as the plain mean of the samples seen (until the window is full), and nothing is
learnt before ``robot_loop_kernel.WARM_UP`` samples: from v = 0 any start looks clean.

Model correction (``robot.model_correction_*``): run open loop, the model keeps any offset
from the robot's state that an event it does not know made (the breakaway from stick, a
wheel slip) until its own mechanical modes let it decay, and F's lag on that slow change of
eps goes into the output. So each sample the part of eps faster than the slow time constant,
times b = 1 - exp(-h / tau_c), is moved into the model (its output, the law's Y history)
and, with it, into F's states: the target moves with the model, so the move does not act
on the command (``robot_loop_kernel.correct_model``). The slow part stays with F, whose
F(1) = 1 then still removes a constant model error.

The outer loop (``pose_loop``): the pose is the odometry of the measured rates (each
measured rate is the period's mean rate, as an encoder-derived one is), the desired pose the
odometry of the reference rates (trapezoid) from the same start, so the error needs no
absolute frame; Kanayama's law turns it into a correction c of the reference rates, which
passes through F with the model error (without the model, c is added unfiltered).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arnnedvsc_ros.core import robot_loop_kernel as rk
from arnnedvsc_ros.core.dvsc import DVSC, ControlOutput, SingularInputGainError
from arnnedvsc_ros.core.law_kernel import SINGULAR
from arnnedvsc_ros.core.pose_loop import (
    KanayamaGains,
    bounded_correction,
    kanayama,
    odometry_step,
    pose_error,
)

# [s] the window of the running mean of the one-step error's squared sample-to-sample change,
# which sets the learning rate (long against the 2.5 ms of encoder noise, short against a
# floor change)
NOISE_TIME_CONSTANT = 0.2


@dataclass(frozen=True)
class RobotLoopConfig:
    """The ``robot.*`` and ``pose_loop.*`` parameters."""

    h: float
    feedback: str = "measured"          # measured | model
    filter_time_constant: float = 0.1   # s, IMC filter
    estimator_time_constant: float = 0.0  # s, 0: none
    learn: bool = False                 # innovation learning (needs an ARNNEDVSC law)
    learn_when_saturated: bool = True
    # no learning on a channel whose measured rate is inside this band (the stick band:
    # there the true friction is set-valued and the one-step error says nothing the network
    # could carry); (0, 0): learn everywhere
    learning_dead_band: tuple[float, float] = (0.0, 0.0)
    # the learning's own low-pass, applied alike to the measured Y and to the inputs: it
    # commutes with the model's linear part, so it removes encoder noise without biasing the
    # one-step error (a filter on Y alone lags Y against U and teaches a spurious input term)
    learning_filter_time_constant: float = 0.1
    # per channel s: the learning step is scaled by 1 / (1 + (v / s^2)^2) (0: unscaled)
    learning_noise_level: tuple[float, float] = (0.0, 0.0)
    # s: the model's state is pulled to the robot's by the part of the model error faster
    # than model_correction_slow_time_constant, at this time constant (0: an open-loop model)
    model_correction_time_constant: float = 0.0
    model_correction_slow_time_constant: float = 0.1
    pose: KanayamaGains | None = None   # None: no outer loop
    # m/s: the pose loop's correction keeps each wheel's speed within this (0: unbounded);
    # half_track = L / 2 turns (v, w) into wheel speeds
    wheel_speed_limit: float = 0.0
    half_track: float = 0.0


class RobotLoop:
    """A controller (``step(y, yd)``) wrapping a DVSC/ARNNEDVSC ``law``; the step is the
    compiled ``robot_loop_kernel.robot_step`` over this object's arrays."""

    def __init__(self, law: DVSC, cfg: RobotLoopConfig) -> None:
        if cfg.feedback not in ("measured", "model"):
            raise ValueError(f"robot.feedback must be measured|model, not {cfg.feedback!r}")
        if cfg.feedback == "model" and law.preview < 1:
            raise ValueError("robot.feedback model needs the causal mode (a one-step prediction)")
        if law.n != 2 or not law.model_compiled:
            raise ValueError("the robot loop needs a compiled nominal model with n = 2")
        self.law, self.cfg = law, cfg
        self.compute_delay = law.compute_delay
        cp = np.zeros(rk.CONFIG_SIZE)
        cp[rk.C_H] = cfg.h
        cp[rk.C_MODEL_FEEDBACK] = cfg.feedback == "model"
        cp[rk.C_A_F] = 1.0 - math.exp(-cfg.h / cfg.filter_time_constant)
        cp[rk.C_A_E] = 1.0 - math.exp(-cfg.h / cfg.estimator_time_constant) \
            if cfg.estimator_time_constant > 0.0 else 1.0
        cp[rk.C_A_L] = 1.0 - math.exp(-cfg.h / cfg.learning_filter_time_constant)
        cp[rk.C_LEARN], cp[rk.C_LEARN_SAT] = cfg.learn, cfg.learn_when_saturated
        cp[rk.C_BAND:rk.C_BAND + 2] = cfg.learning_dead_band
        cp[rk.C_NOISE:rk.C_NOISE + 2] = cfg.learning_noise_level
        cp[rk.C_A_V] = 1.0 - math.exp(-cfg.h / NOISE_TIME_CONSTANT)
        if cfg.feedback == "model" and cfg.model_correction_time_constant > 0.0:
            cp[rk.C_A_C] = 1.0 - math.exp(-cfg.h / cfg.model_correction_time_constant)
            cp[rk.C_A_S] = 1.0 - math.exp(-cfg.h / cfg.model_correction_slow_time_constant)
        if cfg.pose is not None:
            cp[rk.C_POSE] = 1.0
            cp[rk.C_K:rk.C_K + 3] = (cfg.pose.k_x, cfg.pose.k_y, cfg.pose.k_theta)
            cp[rk.C_HALF_TRACK], cp[rk.C_WHEEL_MAX] = cfg.half_track, cfg.wheel_speed_limit
        cp[rk.C_T1:rk.C_T1 + 2] = np.asarray(law.gains.t1, float)
        self._cp = cp
        self.reset()

    # The law's tunables (gains, beta_tilde, ns1, ns2, bias, rnn, model) are the wrapped law's:
    # a node's live parameter change reads and sets them through the wrapper.
    _FORWARDED = frozenset({"gains", "beta_tilde", "ns1", "ns2", "bias", "rnn", "model"})

    def __getattr__(self, name: str):
        if name in RobotLoop._FORWARDED:
            return getattr(self.law, name)
        raise AttributeError(name)

    def __setattr__(self, name: str, value) -> None:
        if name in RobotLoop._FORWARDED:
            setattr(self.law, name, value)
        else:
            object.__setattr__(self, name, value)

    def sample_offsets(self) -> int:
        return self.law.sample_offsets()

    def reset(self) -> None:
        self.law.reset()
        p, m = self.law.preview, self.law.model
        lst = self.law.network().step
        self._rs = np.zeros(rk.STATE_SIZE)
        self._comps = np.zeros((p + 1, 2))
        self._steps = np.zeros((p + 1, lst.shape[0]))
        self._valid = np.zeros(p + 1)
        self._sat = np.zeros(p + 1)
        self._hist = np.zeros((m.ny + 1, 2))
        self._uhist = np.zeros((m.nu + 1, 2))
        self._scr = (np.zeros((p + 2, 2)), np.zeros((4, 2)), np.zeros((2, 2)))
        self._coasted = False  # coast() ran since the last step: the estimator is current

    def restart(self, y: np.ndarray, u: np.ndarray | None = None,
                pose_d_from_pose: bool = False, yd0: np.ndarray | None = None) -> np.ndarray:
        """Continue from the measured state after a hold (a stall, a command timeout): the
        law's histories at the measured ``y`` and ``u`` (``DVSC.restart``; None: the steady
        input of ``y``), the
        model, the estimator and the learning filters at ``y``, no model error, F at rest,
        no pending learning step; the network's weights and the odometry pose stay. With
        ``pose_d_from_pose`` the desired pose starts at the robot's (a new command). ``y`` is
        taken through the velocity estimator where :meth:`coast` ran it since the last step
        (a raw encoder rate is a count's worth of noise: from it the model started 0.2 m/s
        off, and the first answers saturated). Returns the pose loop's correction c0 of the
        reference rates ``yd0`` at the restart, which F then holds (its states at c0, not 0,
        so it does not rise through F as a step; a caller blends the reference from
        Y - c0)."""
        rs = self._rs
        if self._coasted and rs[rk.HAS_YF] != 0.0:
            y = rs[rk.YF:rk.YF + 2].copy()
        self._coasted = False
        self.law.restart(y, u)
        y0, y1 = float(y[0]), float(y[1])
        pose, pose_d = rs[rk.POSE:rk.POSE + 3].copy(), rs[rk.POSE_D:rk.POSE_D + 3].copy()
        yd_prev = rs[rk.YD_PREV:rk.HAS_YD_PREV + 1].copy()
        evar = rs[rk.EVAR:rk.EVAR + 2].copy()
        rs[:] = 0.0
        rs[rk.POSE:rk.POSE + 3] = pose
        rs[rk.POSE_D:rk.POSE_D + 3] = pose if pose_d_from_pose else pose_d
        if not pose_d_from_pose:
            rs[rk.YD_PREV:rk.HAS_YD_PREV + 1] = yd_prev
        rs[rk.EVAR:rk.EVAR + 2] = evar
        rs[rk.YF], rs[rk.YF + 1], rs[rk.HAS_YF] = y0, y1, 1.0
        rs[rk.YHAT], rs[rk.YHAT + 1], rs[rk.HAS_YHAT] = y0, y1, 2.0
        rs[rk.YHATF], rs[rk.YHATF + 1] = y0, y1
        c0 = np.zeros(2) if yd0 is None else self.pose_correction(yd0)
        if self.cfg.feedback == "model":
            rs[rk.Z1:rk.Z1 + 2] = c0
            rs[rk.Z2:rk.Z2 + 2] = c0
        self._valid[:] = 0.0
        self._comps[:] = 0.0
        self._hist[:] = 0.0
        self._uhist[:] = 0.0
        return c0

    def pose_correction(self, yd0: np.ndarray) -> np.ndarray:
        """The pose loop's (bounded) correction of the reference rates ``yd0`` at the current
        poses, as ``robot_step`` makes it (zeros without a pose loop)."""
        g = self.cfg.pose
        if g is None:
            return np.zeros(2)
        vr, wr = float(yd0[0]), float(yd0[1])
        v, w = kanayama(vr, wr, pose_error(self.pose, self.pose_d), g)
        return np.array(bounded_correction(vr, wr, v - vr, w - wr, self.cfg.half_track,
                                           self.cfg.wheel_speed_limit))

    def coast(self, y: np.ndarray, yd0: np.ndarray) -> None:
        """A sample the law does not step (the robot held): the odometry pose advances by the
        measured ``y``, the desired pose by the reference rates ``yd0`` (as ``robot_step``),
        the velocity estimator by ``y``."""
        rs, h = self._rs, self.cfg.h
        a_e = self._cp[rk.C_A_E]
        self._coasted = True
        if rs[rk.HAS_YF] == 0.0:
            rs[rk.YF:rk.YF + 2], rs[rk.HAS_YF] = y[:2], 1.0
        else:
            rs[rk.YF:rk.YF + 2] += a_e * (np.asarray(y[:2], float) - rs[rk.YF:rk.YF + 2])
        if rs[rk.HAS_YD_PREV] != 0.0:
            rs[rk.POSE:rk.POSE + 3] = odometry_step(rs[rk.POSE:rk.POSE + 3], y[0], y[1], h)
        self.coast_path(yd0)

    def path_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(desired pose, the reference rates it was last advanced by): for :meth:`set_path`."""
        rs = self._rs
        return rs[rk.POSE_D:rk.POSE_D + 3].copy(), rs[rk.YD_PREV:rk.HAS_YD_PREV + 1].copy()

    def set_path(self, state: tuple[np.ndarray, np.ndarray], yd0: np.ndarray) -> None:
        """The desired pose advanced from ``state`` (``path_state`` before a step) by the path's
        own rates ``yd0``: a step whose rows were blended (``hold_recovery.StartBlend``) leaves
        the desired pose on the path."""
        pose_d, prev = state
        rs = self._rs
        rs[rk.POSE_D:rk.POSE_D + 3] = pose_d
        rs[rk.YD_PREV:rk.HAS_YD_PREV + 1] = prev
        self.coast_path(yd0)

    def coast_path(self, yd0: np.ndarray) -> None:
        """The desired pose advanced by the reference rates ``yd0`` (trapezoid, as
        ``robot_step``)."""
        rs = self._rs
        if rs[rk.HAS_YD_PREV] != 0.0:
            rs[rk.POSE_D:rk.POSE_D + 3] = odometry_step(
                rs[rk.POSE_D:rk.POSE_D + 3], 0.5 * (rs[rk.YD_PREV] + yd0[0]),
                0.5 * (rs[rk.YD_PREV + 1] + yd0[1]), self.cfg.h)
        rs[rk.YD_PREV], rs[rk.YD_PREV + 1], rs[rk.HAS_YD_PREV] = yd0[0], yd0[1], 1.0

    def kernel_args(self) -> tuple:
        """The arguments of ``robot_step`` before (y, yd, out, law), in its order."""
        return (self._cp, self._rs, self._comps, self._steps, self._valid, self._sat,
                self._hist, self._uhist, self._scr)

    @staticmethod
    def dummy_kernel_args() -> tuple:
        """Placeholders of :meth:`kernel_args`' types (for a driver running no robot loop)."""
        z1, z2 = np.zeros(1), np.zeros((1, 1))
        return (z1, z1, z2, z2, z1, z1, z2, z2, (z2, z2, z2))

    # -- the trace values (odometry poses, model error, learned correction) -------------------
    @property
    def pose(self) -> tuple[float, float, float]:
        return tuple(self._rs[rk.POSE:rk.POSE + 3].tolist())

    @property
    def pose_d(self) -> tuple[float, float, float]:
        return tuple(self._rs[rk.POSE_D:rk.POSE_D + 3].tolist())

    @property
    def estimate(self) -> np.ndarray:
        """Yf(k), the velocity estimator's [v, w] (the law's input under measured feedback);
        NaN before the first sample."""
        if self._rs[rk.HAS_YF] == 0.0:
            return np.full(2, np.nan)
        return self._rs[rk.YF:rk.YF + 2].copy()

    @property
    def model_error(self) -> np.ndarray:
        """eps(k) = Yf(k) - Yhat_f(k)."""
        return self._rs[rk.MODEL_ERROR:rk.MODEL_ERROR + 2].copy()

    @property
    def delta_hat(self) -> np.ndarray:
        """The learned correction in Y units, for Yhat(k+1)."""
        return self._rs[rk.DELTA_HAT:rk.DELTA_HAT + 2].copy()

    # -- the loop --------------------------------------------------------------------------------
    def step(self, y: np.ndarray, yd: np.ndarray) -> ControlOutput:
        """``y`` = the measured Y(k); ``yd[i]`` = Y_d(k+i), i = 0..p+1."""
        law = self.law
        self._coasted = False
        status = rk.robot_step(*self.kernel_args(), np.asarray(y, dtype=float),
                               np.asarray(yd, dtype=float), law.out_record(), law.law())
        if status == SINGULAR:
            raise SingularInputGainError("T1 F2bar(X) is singular; F2bar must be nonsingular "
                                         "for every X")
        law.k += 1
        return law.last_output()
