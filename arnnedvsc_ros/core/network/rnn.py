"""The recurrent network (16)-(18) that learns the lumped uncertainty, and its laws (17)-(21).

Shapes (n outputs, m neurons, x of length 2n+1): W1 (m, n), W2 (2n+1, m), W3 (m, m), W4 (2,),
so that the paper's W1^T is n x m, W2^T is m x (2n+1) and W3^T is m x m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arnnedvsc_ros.core.network import rnn_kernel as rk


@dataclass
class LearningRates:
    """gamma_i > 0, 0 < eta_i < 1 (i = 1..4), kappa >= 0 of (17)-(21)."""

    gamma: np.ndarray
    eta: np.ndarray
    kappa: float


@dataclass
class LearningStep:
    """The terms of one step, kept so that (27) Psi and the update use the same values
    (views into ``buf``, the kernel's step buffer, core/network/rnn_kernel.py)."""

    phi: np.ndarray       # Phi_hat(k)
    phi_prev: np.ndarray  # Phi_hat(k-1)
    dphi: np.ndarray      # diagonal of Phi_hat'
    zeta: np.ndarray
    v: np.ndarray         # Phi_hat' W1 S(k-d): S^T W1^T Phi_hat' as a vector
    x: np.ndarray
    s: np.ndarray
    s_norm: float
    Gamma: np.ndarray
    delta_hat: np.ndarray  # Delta2_hat = W1^T Phi_hat
    w2x: np.ndarray        # W2^T x(k)
    w3p: np.ndarray        # W3^T Phi_hat(k-1)
    pp2: float             # ||Phi_hat(k-1)||^2
    buf: np.ndarray | None = None


class RNN:
    """Delta2 ~ W1^T Phi(W2^T x(k) + W3^T Phi(k-1))   (16), phi_i(s) = tanh(rho s)   (18).

    The equations run in the compiled kernels of core/network/rnn_kernel.py, which update the weight
    arrays in place. ``rates`` is read through a copy made when it is assigned: replace it
    (``rnn.rates = new_rates``) rather than editing its arrays in place.
    """

    def __init__(self, n: int, m: int, rates: LearningRates, rho: float = 1.0,
                 w2_init_scale: float = 0.1, seed: int = 0,
                 w3_bound_fraction: float = 0.95) -> None:
        self.n, self.m = n, m
        self._rp = rk.RnnRates(np.zeros(4), np.zeros(4), 0.0, 0.0, 0.0)
        self.rho = rho
        self.rates = rates
        self.w3_bound = w3_bound_fraction * math.sqrt(m)
        rng = np.random.default_rng(seed)
        # W2(0) must not be 0: with Phi == 0 nothing ever learns (equations.md section 4).
        self._w2_init = rng.normal(0.0, w2_init_scale, size=(2 * n + 1, m))
        self.reset()

    @property
    def rates(self) -> LearningRates:
        return self._rates

    @rates.setter
    def rates(self, rates: LearningRates) -> None:
        self._rates = rates
        self._rp = self._rp._replace(gamma=np.array(rates.gamma, float).reshape(4),
                                     eta=np.array(rates.eta, float).reshape(4),
                                     kappa=float(rates.kappa))

    @property
    def rho(self) -> float:
        return self._rp.rho

    @rho.setter
    def rho(self, rho: float) -> None:
        self._rp = self._rp._replace(rho=float(rho))

    @property
    def w3_bound(self) -> float:
        return self._rp.w3_bound

    @w3_bound.setter
    def w3_bound(self, bound: float) -> None:
        self._rp = self._rp._replace(w3_bound=float(bound))

    def kernel_rates(self) -> rk.RnnRates:
        """The rates as the kernels read them."""
        return self._rp

    def reset(self) -> None:
        n, m = self.n, self.m
        self.W1 = np.zeros((m, n))
        self.W2 = self._w2_init.copy()
        self.W3 = np.zeros((m, m))
        self.W4 = np.zeros(2)
        self.phi_prev = np.zeros(m)

    def norms(self) -> np.ndarray:
        """Frobenius norms ||W1||, ||W2||, ||W3||, ||W4||."""
        out = np.zeros(4)
        rk.rnn_norms(self.W1, self.W2, self.W3, self.W4, out, 0)
        return out

    def step_of(self, buf: np.ndarray, s: np.ndarray, s_norm: float) -> LearningStep:
        """A :class:`LearningStep` over a kernel step buffer."""
        m, n = self.m, self.n
        ox, od, op = rk.offsets(m, n)
        blk = [buf[i * m:(i + 1) * m] for i in range(7)]
        pp2 = float(buf[op])
        return LearningStep(phi=blk[rk.PHI], phi_prev=blk[rk.PHI_PREV], dphi=blk[rk.DPHI],
                            zeta=blk[rk.ZETA], v=blk[rk.VV], x=buf[ox:od], s=s,
                            s_norm=s_norm, Gamma=np.array((1.0, math.sqrt(pp2))),
                            delta_hat=buf[od:od + n], w2x=blk[rk.W2X], w3p=blk[rk.W3P],
                            pp2=pp2, buf=buf)

    def forward(self, x: np.ndarray, s: np.ndarray, s_norm: float) -> LearningStep:
        """Phi_hat(k), Phi_hat', Delta2_hat and zeta (17) for input x(k) and S(k-d):

        Phi_hat = Phi(W2^T x + W3^T Phi_hat(k-1)), Phi_hat' = diag(rho (1 - phi_i^2)),
        zeta = Phi_hat - Phi_hat' W2^T x - 2 Phi_hat' W3^T Phi_hat(k-1), Gamma = [1, ||Phi(k-1)||].
        """
        s = np.asarray(s, float)
        buf = np.zeros(rk.step_size(self.m, self.n))
        rk.rnn_forward(self.W1, self.W2, self.W3, self.phi_prev, self.rho,
                       np.asarray(x, float), s, buf)
        return self.step_of(buf, s, float(s_norm))

    def psi(self, st: LearningStep) -> np.ndarray:
        """Psi(k) of (27):

        [L1^T/2 - eta1 W1^T] zeta + W1^T Phi'[L2^T/2 - eta2 W2^T] x
        + W1^T Phi'[L3^T - 2 eta3 W3^T] Phi(k-1) + gamma4 S Gamma^T Gamma / 4
        + (1 - eta4) S W4^T Gamma / ||S||,
        with L1 = gamma1 zeta S^T/2, L2 = gamma2 x S^T W1^T Phi'/2,
        L3 = gamma3 Phi(k-1) S^T W1^T Phi'.

        With v = Phi' W1 S the L-terms reduce to scalars times S or v: L1^T zeta / 2 =
        gamma1 ||zeta||^2 S / 4, L2^T x / 2 = gamma2 ||x||^2 v / 4, L3^T Phi(k-1) =
        gamma3 ||Phi(k-1)||^2 v, so
        Psi = W1^T [Phi' (c_v v - eta2 W2^T x - 2 eta3 W3^T Phi(k-1)) - eta1 zeta] + c_s S.
        """
        out = np.zeros(self.n)
        rk.rnn_psi(self.W1, self.W4, self._rp, st.buf, st.s, st.s_norm, out)
        return out

    def update(self, st: LearningStep) -> None:
        """W_i(k+1) = W_i + Lambda_i - eta_i W_i (i = 1, 2, 4) and the projected W3 law (19)-(21):

        Lambda1 = gamma1 zeta S^T/2, Lambda2 = gamma2 x v^T/2, Lambda3 = gamma3 Phi(k-1) v^T,
        Lambda4 = gamma4 ||S|| Gamma/2 (v = Phi' W1 S), W3(k+1) = (1 - eta3 - P_r) W3 + Lambda3.

        Projection (20) as printed: P_r = tr{(L3 - eta3 W3)^T W3} / (kappa + ||W3||^2) when
        ||W3|| >= bound and the trace is positive. (fix) In discrete time that term only removes
        the radial part of the increment, so the norm can still creep past the bound by the
        tangential part; a final radial clamp keeps ||W3||_F <= 0.99 sqrt(m) < sqrt(m), which is
        what the proof needs. The print's bound sqrt(m) is lowered to ``w3_bound`` so the clamp
        is rarely active.
        """
        rk.rnn_update(self.W1, self.W2, self.W3, self.W4, self._rp, st.buf, st.s, st.s_norm)

    def update_innovation(self, st: LearningStep, err: np.ndarray) -> None:
        """Robot preset (``robot.learning_law: innovation``): one normalised gradient step that
        moves the estimate Delta2_hat = W1^T Phi_hat of step ``st`` by ``err`` (S units), the
        observed model error (not in the paper; docs/design-notes.md):

            g = 1 / (1 + ||Phi||^2 + ||x||^2),   b = Phi' W1 err
            W1 <- (1 - eta1) W1 + gamma1 g Phi err^T
            W2 <- (1 - eta2) W2 + gamma2 g x b^T
            W3 <- (1 - eta3) W3 + gamma3 g Phi(k-1) b^T,   ||W3||_F <= 0.99 sqrt(m)

        i.e. the gradient of -err^T Delta2_hat through the output layer and, truncated at one
        step, the hidden layer (b is the error back-propagated to the pre-activations).
        """
        rk.rnn_update_innovation(self.W1, self.W2, self.W3, self._rp, st.buf,
                                 np.asarray(err, float))

    def advance(self, st: LearningStep) -> None:
        """Keep Phi_hat(k) as the next step's Phi_hat(k-1) (the recurrence, learning or not)."""
        self.phi_prev = st.phi.copy()
