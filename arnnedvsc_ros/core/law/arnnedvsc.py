"""ARNNEDVSC (22)-(27): DVSC whose equivalent control adds the RNN's estimate of Delta2."""

from __future__ import annotations

import numpy as np

from arnnedvsc_ros.core.law import switching_gain as sg
from arnnedvsc_ros.core.law.dvsc import DVSC, Gains
from arnnedvsc_ros.core.network.rnn import RNN, LearningStep
from arnnedvsc_ros.core.network.rnn_kernel import Network, step_size
from arnnedvsc_ros.core.plants.base import NominalModel


def sigma_blend(s_norm: float, ns1: float, ns2: float) -> float:
    """sigma(||S||) = 1 below n_s2, 0 above n_s1, and (n_s1 - ||S||)/(n_s1 - n_s2) between.

    (fix) The print's (||S|| - n_s2)/(n_s1 - n_s2) jumps at both ends; this one is continuous.
    """
    return float(sg.sigma_of(float(s_norm), float(ns1), float(ns2)))


class ARNNEDVSC(DVSC):
    """U_eq = (T1 F2bar)^-1 [Q + sigma (Delta2_hat + Psi)], U_sw with beta_tilde   (22)-(26).

    Learning runs while sigma > 0 (the switching mechanism decides "whether learning is
    executed"); frozen while sigma = 0. ``beta_tilde``, ``ns1``, ``ns2``, ``bias`` and
    ``rnn`` may be replaced live.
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
        self._xs = None if input_scale is None else \
            np.append(1.0 / np.asarray(input_scale, float), 1.0)
        self._scalars = {"beta_tilde": float(beta_tilde), "ns1": float(ns1), "ns2": float(ns2),
                         "bias": float(bias)}
        self.rnn = rnn
        super().__init__(model, gains, mode=mode, initial_output=initial_output,
                         compute_delay=compute_delay, input_hold=input_hold,
                         surface_decay=surface_decay, switching_scale=switching_scale)

    def _get(name: str):  # noqa: N805 - a property factory for the live-settable scalars
        def fget(self) -> float:
            return self._scalars[name]

        def fset(self, value: float) -> None:
            self._scalars[name] = float(value)
            if hasattr(self, "_gains"):
                self._pack()
        return property(fget, fset)

    beta_tilde = _get("beta_tilde")
    ns1 = _get("ns1")
    ns2 = _get("ns2")
    bias = _get("bias")
    del _get

    @property
    def rnn(self) -> RNN:
        return self._rnn

    @rnn.setter
    def rnn(self, rnn: RNN) -> None:
        self._rnn = rnn
        self._lst = np.zeros(step_size(rnn.m, rnn.n))

    def _param_fields(self) -> dict:
        sc = self._scalars
        return {**super()._param_fields(), "arnn": True, "beta_tilde": sc["beta_tilde"],
                "ns1": sc["ns1"], "ns2": sc["ns2"], "bias": sc["bias"],
                "scaled_input": self._xs is not None,
                "innovation": self.learning_law == "innovation"}

    def reset(self) -> None:
        super().reset()
        self.rnn.reset()

    def _beta(self) -> float:
        return self.beta_tilde

    def _x_scale(self) -> np.ndarray:
        return self._xs if self._xs is not None else np.ones(2 * self.n + 1)

    def network(self) -> Network:
        r = self.rnn
        return Network(r.W1, r.W2, r.W3, r.W4, r.phi_prev, r.kernel_rates(), self._lst)

    @property
    def last_learning_step(self) -> LearningStep:
        """The network's terms of the last step (the innovation law learns from them later)."""
        # S(k'-d) is not kept in the buffer (the innovation law does not read it)
        return self.rnn.step_of(self._lst.copy(), np.zeros(self.n), float("nan"))
