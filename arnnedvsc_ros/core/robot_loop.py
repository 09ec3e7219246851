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
from arnnedvsc_ros.core.pose_loop import KanayamaGains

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
        lst = self.law.kernel_args()[17]
        self._rs = np.zeros(rk.STATE_SIZE)
        self._comps = np.zeros((p + 1, 2))
        self._steps = np.zeros((p + 1, lst.shape[0]))
        self._valid = np.zeros(p + 1)
        self._sat = np.zeros(p + 1)
        self._hist = np.zeros((m.ny + 1, 2))
        self._uhist = np.zeros((m.nu + 1, 2))
        self._scr = (np.zeros((p + 2, 2)), np.zeros((4, 2)), np.zeros((2, 2)))

    def kernel_args(self) -> tuple:
        """The arguments of ``robot_step`` before (y, yd, out), in its order."""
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
        status = rk.robot_step(*self.kernel_args(), np.asarray(y, dtype=float),
                               np.asarray(yd, dtype=float), law.out_buffer(), *law.kernel_args())
        if status == SINGULAR:
            raise SingularInputGainError("T1 F2bar(X) is singular; F2bar must be nonsingular "
                                         "for every X")
        law.k += 1
        return law.last_output()
