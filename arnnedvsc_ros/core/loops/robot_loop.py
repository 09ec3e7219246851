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

The learned part in the law's preview (``robot.learned_preview``): the law aims U(k+p+1-d)
from its preview of Yhat(k+1..k+p); without delta_hat in it the law steers a model delta_hat
away from the one it predicts, and a constant learnt correction leaves a steady error (issue
17). With it the preview carries delta_hat(k+j) and Yhat(k+1) is that preview.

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

from arnnedvsc_ros.core.law.dvsc import DVSC, ControlOutput, SingularInputGainError
from arnnedvsc_ros.core.law.law_kernel import SINGULAR
from arnnedvsc_ros.core.loops import robot_loop_kernel as rk
from arnnedvsc_ros.core.loops.pose_loop import (
    KanayamaGains,
    bounded_correction,
    kanayama,
    odometry_step,
    pose_error,
)
from arnnedvsc_ros.core.loops.velocity_observer import (
    ObserverState,
    observer_gains,
    observer_state,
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
    # lowpass: Yf the measurement through the low-pass above; observer: the model-based
    # position-velocity observer's estimate (core/loops/velocity_observer.py)
    velocity_estimator: str = "lowpass"
    observer_time_constant: float = 0.01  # s, both poles of the observer's error
    # the rates the learning's one-step error is computed on: measured | observer | truth
    # (the simulated robot's true rates, offline only: the most any estimate could give)
    learning_source: str = "measured"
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
    # the law's preview of the model's next outputs carries their learned parts (issue 17)
    learned_preview: bool = False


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
        if cfg.velocity_estimator not in ("lowpass", "observer"):
            raise ValueError("robot.velocity_estimator must be lowpass|observer, not "
                             f"{cfg.velocity_estimator!r}")
        sources = {"measured": rk.LEARN_MEASURED, "observer": rk.LEARN_OBSERVER,
                   "truth": rk.LEARN_TRUTH}
        if cfg.learning_source not in sources:
            raise ValueError("robot.learning_source must be measured|observer|truth, not "
                             f"{cfg.learning_source!r}")
        obs_control = cfg.velocity_estimator == "observer"
        l1, l2 = observer_gains(cfg.h, cfg.observer_time_constant)
        self.law, self.cfg = law, cfg
        self.compute_delay = law.compute_delay
        h = cfg.h
        model_fb = cfg.feedback == "model"
        correct = model_fb and cfg.model_correction_time_constant > 0.0
        pose = cfg.pose
        self.robot_params = rk.RobotParams(
            h=float(h), model_feedback=model_fb,
            a_f=1.0 - math.exp(-h / cfg.filter_time_constant),
            a_e=1.0 - math.exp(-h / cfg.estimator_time_constant)
            if cfg.estimator_time_constant > 0.0 and not obs_control else 1.0,
            a_l=1.0 - math.exp(-h / cfg.learning_filter_time_constant),
            learn=bool(cfg.learn), learn_sat=bool(cfg.learn_when_saturated),
            band=np.array(cfg.learning_dead_band, float).reshape(2),
            pose=pose is not None,
            k=np.zeros(3) if pose is None else np.array([pose.k_x, pose.k_y, pose.k_theta], float),
            t1=np.array(law.gains.t1, float).reshape(2),
            noise=np.array(cfg.learning_noise_level, float).reshape(2),
            a_v=1.0 - math.exp(-h / NOISE_TIME_CONSTANT),
            a_c=1.0 - math.exp(-h / cfg.model_correction_time_constant) if correct else 0.0,
            a_s=1.0 - math.exp(-h / cfg.model_correction_slow_time_constant) if correct
            else 0.0,
            half_track=float(cfg.half_track) if pose is not None else 0.0,
            wheel_max=float(cfg.wheel_speed_limit) if pose is not None else 0.0,
            observe=obs_control or cfg.learning_source == "observer",
            observer_control=obs_control, learn_source=sources[cfg.learning_source],
            l1=l1, l2=l2, learned_preview=bool(cfg.learned_preview))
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
        self.loop_state = rk.loop_state()
        self.learning_queue = rk.LearningQueue(
            np.zeros((p + 1, 2)), np.zeros((p + 1, lst.shape[0])), np.zeros(p + 1),
            np.zeros(p + 1), np.zeros((m.ny + 1, 2)), np.zeros((m.nu + 1, 2)))
        self._scr = rk.LoopScratch(np.zeros((p + 2, 2)), np.zeros((4, 2)), np.zeros((2, 2)),
                                   np.full(2, np.nan), np.zeros((p, 2)))
        self.observer_state = observer_state(m.ny, m.nu)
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
        rs = self.loop_state
        if self._coasted and rs.has_yf[0] != 0.0:
            y = rs.yf.copy()
        self._coasted = False
        self.law.restart(y, u)
        y0, y1 = float(y[0]), float(y[1])
        pose, pose_d = rs.pose.copy(), rs.pose_d.copy()
        yd_prev, has_yd_prev = rs.yd_prev.copy(), rs.has_yd_prev.copy()
        evar = rs.evar.copy()
        for field in rs:
            field[:] = 0.0
        rs.pose[:] = pose
        rs.pose_d[:] = pose if pose_d_from_pose else pose_d
        if not pose_d_from_pose:
            rs.yd_prev[:], rs.has_yd_prev[:] = yd_prev, has_yd_prev
        rs.evar[:] = evar
        rs.yf[:], rs.has_yf[0] = (y0, y1), 1.0
        rs.yhat[:], rs.has_yhat[0] = (y0, y1), 2.0
        rs.yhatf[:] = (y0, y1)
        c0 = np.zeros(2) if yd0 is None else self.pose_correction(yd0)
        if self.cfg.feedback == "model":
            rs.z1[:] = c0
            rs.z2[:] = c0
        self.observer_state.has[0] = 0.0  # restarts at the next measurement
        lq = self.learning_queue
        lq.valid[:] = 0.0
        lq.comps[:] = 0.0
        lq.hist[:] = 0.0
        lq.uhist[:] = 0.0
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
        rs, h = self.loop_state, self.cfg.h
        a_e = self.robot_params.a_e
        self._coasted = True
        if rs.has_yf[0] == 0.0:
            rs.yf[:], rs.has_yf[0] = y[:2], 1.0
        else:
            rs.yf[:] += a_e * (np.asarray(y[:2], float) - rs.yf)
        if rs.has_yd_prev[0] != 0.0:
            rs.pose[:] = odometry_step(rs.pose, y[0], y[1], h)
        self.coast_path(yd0)

    def path_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(desired pose, the reference rates it was last advanced by): for :meth:`set_path`."""
        rs = self.loop_state
        return rs.pose_d.copy(), np.append(rs.yd_prev, rs.has_yd_prev)

    def set_path(self, state: tuple[np.ndarray, np.ndarray], yd0: np.ndarray) -> None:
        """The desired pose advanced from ``state`` (``path_state`` before a step) by the path's
        own rates ``yd0``: a step whose rows were blended (``hold_recovery.StartBlend``) leaves
        the desired pose on the path."""
        pose_d, prev = state
        rs = self.loop_state
        rs.pose_d[:] = pose_d
        rs.yd_prev[:], rs.has_yd_prev[0] = prev[:2], prev[2]
        self.coast_path(yd0)

    def coast_path(self, yd0: np.ndarray) -> None:
        """The desired pose advanced by the reference rates ``yd0`` (trapezoid, as
        ``robot_step``)."""
        rs = self.loop_state
        if rs.has_yd_prev[0] != 0.0:
            rs.pose_d[:] = odometry_step(rs.pose_d, 0.5 * (rs.yd_prev[0] + yd0[0]),
                                         0.5 * (rs.yd_prev[1] + yd0[1]), self.cfg.h)
        rs.yd_prev[0], rs.yd_prev[1], rs.has_yd_prev[0] = yd0[0], yd0[1], 1.0

    def records(self) -> tuple[rk.RobotParams, rk.LoopState, rk.LearningQueue,
                               rk.LoopScratch, ObserverState]:
        """The records ``robot_step`` reads before (y, yd, out, law), in its order."""
        return (self.robot_params, self.loop_state, self.learning_queue, self._scr,
                self.observer_state)

    def set_truth(self, y_true: np.ndarray) -> None:
        """The robot's true Y(k) for the next step (an offline driver's; read only with
        robot.learning_source truth)."""
        self._scr.y_true[:] = y_true[:2]

    @staticmethod
    def dummy_records() -> tuple:
        """Placeholders of :meth:`records`' types (for a driver running no robot loop)."""
        z1, z2 = np.zeros(1), np.zeros((1, 1))
        params = rk.RobotParams(0.0, False, 0.0, 0.0, 0.0, False, False, z1, False, z1, z1, z1,
                                0.0, 0.0, 0.0, 0.0, 0.0, False, False, 0, 0.0, 0.0, False)
        return (params, rk.loop_state(), rk.LearningQueue(z2, z2, z1, z1, z2, z2),
                rk.LoopScratch(z2, z2, z2, z1, z2), observer_state(1, 1))

    # -- the trace values (odometry poses, model error, learned correction) -------------------
    @property
    def pose(self) -> tuple[float, float, float]:
        return tuple(self.loop_state.pose.tolist())

    @property
    def pose_d(self) -> tuple[float, float, float]:
        return tuple(self.loop_state.pose_d.tolist())

    @property
    def estimate(self) -> np.ndarray:
        """Yf(k), the velocity estimator's [v, w] (the law's input under measured feedback);
        NaN before the first sample."""
        if self.loop_state.has_yf[0] == 0.0:
            return np.full(2, np.nan)
        return self.loop_state.yf.copy()

    @property
    def model_error(self) -> np.ndarray:
        """eps(k) = Yf(k) - Yhat_f(k)."""
        return self.loop_state.model_error.copy()

    @property
    def delta_hat(self) -> np.ndarray:
        """The learned correction in Y units, for Yhat(k+1)."""
        return self.loop_state.delta_hat.copy()

    # -- the loop --------------------------------------------------------------------------------
    def step(self, y: np.ndarray, yd: np.ndarray) -> ControlOutput:
        """``y`` = the measured Y(k); ``yd[i]`` = Y_d(k+i), i = 0..p+1."""
        law = self.law
        self._coasted = False
        status = rk.robot_step(*self.records(), np.asarray(y, dtype=float),
                               np.asarray(yd, dtype=float), law.out_record(), law.law())
        if status == SINGULAR:
            raise SingularInputGainError("T1 F2bar(X) is singular; F2bar must be nonsingular "
                                         "for every X")
        law.k += 1
        return law.last_output()
