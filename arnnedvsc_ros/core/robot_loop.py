"""The robot-ready loop around the paper's law: velocity estimator, internal-model feedback,
innovation learning and the outer pose loop (all beyond the paper; docs/design-notes.md).

Why. The paper's equivalent control (7)/(22) inverts the nominal model over d = 2 samples, in
which a volt moves v by only ~4e-5 m/s: every m/s of measurement noise or of model error
becomes ~2e4 V. Closed around the measured Y it bangs between the supply limits under encoder
noise or a 30 % friction error. Closed around a model it is smooth, and the model error can
then be fed back through a low-pass filter: internal-model control (IMC; Morari & Zafiriou,
"Robust Process Control", 1989):

    Yhat(k+1) = F1bar(Xhat(k+1)) + F2bar U(k+1-d) + delta_hat(k+1)     (the law's own prediction
                                                                         plus the learned part)
    eps(k)    = Yf(k) - Yhat(k)                                          (model error)
    eps_F     = F(z) eps,  F = (a / (1 - (1-a) z^-1))^2,  a = 1 - exp(-h / tau)
    the law   = ARNNEDVSC on Yhat, tracking Y_d + F(z) [c - eps]   (c: the pose correction)

With F(1) = 1 any constant model error is removed without a steady-state error, and the
network, trained on eps (``RNN.update_innovation``), carries the model error so that eps, and
with it the feedback, stays small. ``Yf`` is the measured Y through a first-order low-pass
(the velocity estimator for encoder rates; tau_e = 0 passes Y through).

The outer loop (``pose_loop``): the pose is the odometry of the measured rates (each
measured rate is the period's mean rate, as an encoder-derived one is), the desired pose the
odometry of the reference rates (trapezoid) from the same start, so the error needs no
absolute frame; Kanayama's law turns it into a correction c of the reference rates, which
passes through F with the model error (without the model, c is added unfiltered).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from arnnedvsc_ros.core.dvsc import DVSC, ControlOutput
from arnnedvsc_ros.core.pose_loop import KanayamaGains, kanayama, odometry_step, pose_error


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
    pose: KanayamaGains | None = None   # None: no outer loop


class RobotLoop:
    """A controller (``step(y, yd)``) wrapping a DVSC/ARNNEDVSC ``law``."""

    def __init__(self, law: DVSC, cfg: RobotLoopConfig) -> None:
        if cfg.feedback not in ("measured", "model"):
            raise ValueError(f"robot.feedback must be measured|model, not {cfg.feedback!r}")
        if cfg.feedback == "model" and law.preview < 1:
            raise ValueError("robot.feedback model needs the causal mode (a one-step prediction)")
        self.law, self.cfg = law, cfg
        self.compute_delay = law.compute_delay
        self._a_f = 1.0 - math.exp(-cfg.h / cfg.filter_time_constant)
        self._a_e = 1.0 - math.exp(-cfg.h / cfg.estimator_time_constant) \
            if cfg.estimator_time_constant > 0.0 else 1.0
        self._t1 = np.asarray(law.gains.t1, float)
        self._a_l = 1.0 - math.exp(-cfg.h / cfg.learning_filter_time_constant)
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
        p = self.law.preview
        self._yf: np.ndarray | None = None
        self._yhat: np.ndarray | None = None
        self._z1 = np.zeros(2)
        self._z2 = np.zeros(2)
        # compensations sigma Delta2_hat (S units) by the step that made them: the one made
        # at step j is for the output at j + p + 1
        self._comps: deque[np.ndarray] = deque([np.zeros(2)] * (p + 1), maxlen=p + 1)
        self._steps: deque = deque([None] * (p + 1), maxlen=p + 1)
        self._sat: deque[bool] = deque([False] * (p + 1), maxlen=p + 1)
        self.pose = (0.0, 0.0, 0.0)
        self.pose_d = (0.0, 0.0, 0.0)
        self._yd_prev: np.ndarray | None = None
        m = self.law.model
        # L Y(k), ..., L Y(k-ny) and L U(k-d), ..., L U(k-d-nu), L the learning's low-pass:
        # the measured history the one-step error needs
        self._hist: deque[np.ndarray] = deque(maxlen=m.ny + 1)
        self._uhist: deque[np.ndarray] = deque(maxlen=m.nu + 1)
        self._yl: np.ndarray | None = None
        self._ul: np.ndarray | None = None
        self.model_error = np.zeros(2)     # eps(k), for the trace
        self.delta_hat = np.zeros(2)       # the learned correction in Y units, for Yhat(k+1)

    def _one_step_error(self) -> np.ndarray:
        """e(k) = Y(k) - [F1bar(X(k)) + F2bar U(k-d) + delta_hat(k)]: the nominal model's
        one-step error on the measured history, less the part already learned (series-parallel
        identification: the target the network learns)."""
        m = self.law.model
        if len(self._hist) <= m.ny or len(self._uhist) <= m.nu:
            return np.zeros(2)
        hist, uh = list(self._hist), list(self._uhist)
        f1, f2 = m.evaluate(np.array(hist[1:m.ny + 1]), np.array(uh[1:m.nu + 1]))
        # self.delta_hat is still the correction for output k (set at step k - 1)
        return hist[0] - (f1 + f2 @ uh[0]) - self.delta_hat

    # -- the loop --------------------------------------------------------------------------------
    def step(self, y: np.ndarray, yd: np.ndarray) -> ControlOutput:
        """``y`` = the measured Y(k); ``yd[i]`` = Y_d(k+i), i = 0..p+1."""
        cfg, h = self.cfg, self.cfg.h
        y = np.asarray(y, dtype=float)
        yd = np.array(yd, dtype=float)
        if self._yd_prev is not None:  # the period [k-1, k] just ended
            self.pose = odometry_step(self.pose, float(y[0]), float(y[1]), h)
            self.pose_d = odometry_step(self.pose_d, 0.5 * float(self._yd_prev[0] + yd[0, 0]),
                                        0.5 * float(self._yd_prev[1] + yd[0, 1]), h)
        self._yd_prev = yd[0].copy()
        # the outer loop's correction of the reference rates (Kanayama at the current sample)
        shift = np.zeros(2)
        if cfg.pose is not None:
            err = pose_error(self.pose, self.pose_d)
            v, w = kanayama(float(yd[0, 0]), float(yd[0, 1]), err, cfg.pose)
            shift = np.array((v - yd[0, 0], w - yd[0, 1]))
        self._yf = y.copy() if self._yf is None else self._yf + self._a_e * (y - self._yf)
        if cfg.feedback == "measured":
            return self.law.step(self._yf, yd + shift)
        yhat = self._yf.copy() if self._yhat is None else self._yhat
        eps = self._yf - yhat
        self.model_error = eps
        # F on the pose correction and the model error alike: the law tracks what it is
        # given within d samples, so neither may jump (the encoder-quantised heading would)
        a, x = self._a_f, shift - eps
        self._z1 += a * (x - self._z1)
        self._z2 += a * (self._z1 - self._z2)
        if cfg.learn:
            u_act = np.asarray(self.law.inputs()[self.law.preview])  # U(k-d)
            a_l = self._a_l
            self._yl = y.copy() if self._yl is None else self._yl + a_l * (y - self._yl)
            self._ul = u_act.copy() if self._ul is None else self._ul + a_l * (u_act - self._ul)
            self._hist.appendleft(self._yl.copy())
            self._uhist.appendleft(self._ul.copy())
        if cfg.learn:
            st = self._steps[0]  # the estimate of the output k: made at step k - p - 1
            if st is not None and (cfg.learn_when_saturated or not self._sat[0]):
                err = -self._t1 * self._one_step_error()
                band = cfg.learning_dead_band
                err[0] *= abs(y[0]) > band[0]
                err[1] *= abs(y[1]) > band[1]
                self.law.rnn.update_innovation(st, err)
        out = self.law.step(yhat, yd + self._z2)
        if cfg.learn:
            self._steps.append(self.law.last_learning_step)
            comp = np.zeros(2)
            if out.learning:
                comp = out.sigma * self.law.last_learning_step.delta_hat
            self._comps.append(comp)
            self._sat.append(bool(out.saturated))
        # Yhat(k+1): the law's prediction plus the learned part for k+1 (made at step k - p)
        self.delta_hat = -self._comps[0] / self._t1
        self._yhat = out.y_pred + self.delta_hat
        return out
