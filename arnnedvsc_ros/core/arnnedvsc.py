"""ARNNEDVSC (22)-(27): DVSC whose equivalent control adds the RNN's estimate of Delta2."""

from __future__ import annotations

import numpy as np

from arnnedvsc_ros.core.dvsc import DVSC, Gains
from arnnedvsc_ros.core.plants.base import NominalModel
from arnnedvsc_ros.core.rnn import RNN, LearningStep


def sigma_blend(s_norm: float, ns1: float, ns2: float) -> float:
    """sigma(||S||) = 1 below n_s2, 0 above n_s1, and (n_s1 - ||S||)/(n_s1 - n_s2) between.

    (fix) The print's (||S|| - n_s2)/(n_s1 - n_s2) jumps at both ends; this one is continuous.
    """
    if s_norm < ns2:
        return 1.0
    if s_norm > ns1:
        return 0.0
    return (ns1 - s_norm) / (ns1 - ns2)


class ARNNEDVSC(DVSC):
    """U_eq = (T1 F2bar)^-1 [Q + sigma (Delta2_hat + Psi)], U_sw with beta_tilde   (22)-(26).

    Learning runs while sigma > 0 (the switching mechanism decides "whether learning is
    executed"); frozen while sigma = 0.
    """

    def __init__(self, model: NominalModel, gains: Gains, rnn: RNN, beta_tilde: float,
                 ns1: float, ns2: float, mode: str = "causal", bias: float = 1.0,
                 initial_output: np.ndarray | None = None, compute_delay: int = 0,
                 learning_law: str = "paper", input_scale: np.ndarray | None = None,
                 input_hold: float = 0.0, surface_decay: float = 1.0,
                 switching_scale: float = 1.0) -> None:
        if learning_law not in ("paper", "innovation"):
            raise ValueError(f"robot.learning_law must be paper|innovation, not {learning_law!r}")
        self.learning_law = learning_law
        # x / input_scale (None: the paper's raw x); the bias b is never scaled
        self._x_scale = None if input_scale is None else \
            np.append(1.0 / np.asarray(input_scale, float), 1.0)
        self.last_learning_step: LearningStep | None = None
        self.rnn = rnn
        self.beta_tilde = beta_tilde
        self.ns1, self.ns2 = ns1, ns2
        self.bias = bias
        super().__init__(model, gains, mode=mode, initial_output=initial_output,
                         compute_delay=compute_delay, input_hold=input_hold,
                         surface_decay=surface_decay, switching_scale=switching_scale)

    def reset(self) -> None:
        super().reset()
        self.rnn.reset()

    def _beta(self) -> float:
        return self.beta_tilde

    def _compensation(self, X_y: list[list[float]], X_u: list[list[float]],
                      s_ref: list[float], s_norm: float
                      ) -> tuple[list[float] | None, tuple]:
        """sigma (Delta2_hat + Psi) of (22), learning while sigma > 0; the RNN always advances."""
        # x(k') = [Y(k'-1); U(k'-d-1); b]: the newest rows of the regressor X(k').
        x = np.array([*X_y[0], *X_u[0], self.bias])
        if self._x_scale is not None:
            x = x * self._x_scale
        st = self.rnn.forward(x, np.array(s_ref), s_norm)
        sigma = sigma_blend(s_norm, self.ns1, self.ns2)
        comp = None
        learning = sigma > 0.0
        if self.learning_law == "innovation":
            # the estimate compensates (Psi belongs to the paper's laws); the update comes
            # later, from the model error this estimate is judged by (RobotLoop)
            self.last_learning_step = st
            if learning:
                comp = (sigma * st.delta_hat).tolist()
            self.rnn.advance(st)
            return comp, (sigma, learning, self.rnn.norms())
        if learning:
            comp = (sigma * (st.delta_hat + self.rnn.psi(st))).tolist()
            self.rnn.update(st)
        self.rnn.advance(st)
        return comp, (sigma, learning, self.rnn.norms())
