"""The recurrent network (16)-(18) that learns the lumped uncertainty, and its laws (17)-(21).

Shapes (n outputs, m neurons, x of length 2n+1): W1 (m, n), W2 (2n+1, m), W3 (m, m), W4 (2,),
so that the paper's W1^T is n x m, W2^T is m x (2n+1) and W3^T is m x m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class LearningRates:
    """gamma_i > 0, 0 < eta_i < 1 (i = 1..4), kappa >= 0 of (17)-(21)."""

    gamma: np.ndarray
    eta: np.ndarray
    kappa: float


@dataclass
class LearningStep:
    """The terms of one step, kept so that (27) Psi and the update use the same values."""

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


class RNN:
    """Delta2 ~ W1^T Phi(W2^T x(k) + W3^T Phi(k-1))   (16), phi_i(s) = tanh(rho s)   (18)."""

    def __init__(self, n: int, m: int, rates: LearningRates, rho: float = 1.0,
                 w2_init_scale: float = 0.1, seed: int = 0,
                 w3_bound_fraction: float = 0.95) -> None:
        self.n, self.m, self.rho = n, m, rho
        self.rates = rates
        self.w3_bound = w3_bound_fraction * math.sqrt(m)
        rng = np.random.default_rng(seed)
        # W2(0) must not be 0: with Phi == 0 nothing ever learns (equations.md section 4).
        self._w2_init = rng.normal(0.0, w2_init_scale, size=(2 * n + 1, m))
        self.reset()

    def reset(self) -> None:
        n, m = self.n, self.m
        self.W1 = np.zeros((m, n))
        self.W2 = self._w2_init.copy()
        self.W3 = np.zeros((m, m))
        self.W4 = np.zeros(2)
        self.phi_prev = np.zeros(m)

    def norms(self) -> np.ndarray:
        """Frobenius norms ||W1||, ||W2||, ||W3||, ||W4||."""
        return np.array([math.sqrt(float(np.sum(w * w)))
                         for w in (self.W1, self.W2, self.W3, self.W4)])

    def forward(self, x: np.ndarray, s: np.ndarray, s_norm: float) -> LearningStep:
        """Phi_hat(k), Phi_hat', Delta2_hat and zeta (17) for input x(k) and S(k-d)."""
        r = self.rho
        phi_prev = self.phi_prev
        w3p = self.W3.T @ phi_prev
        a = self.W2.T @ x + w3p
        phi = np.tanh(r * a)
        dphi = r * (1.0 - phi * phi)
        # zeta = Phi - Phi' W2^T x - 2 Phi' W3^T Phi(k-1)
        zeta = phi - dphi * (a - w3p) - 2.0 * dphi * w3p
        v = dphi * (self.W1 @ s)
        Gamma = np.array([1.0, math.sqrt(float(phi_prev @ phi_prev))])
        return LearningStep(phi=phi, phi_prev=phi_prev, dphi=dphi, zeta=zeta, v=v, x=x, s=s,
                            s_norm=s_norm, Gamma=Gamma, delta_hat=self.W1.T @ phi)

    def psi(self, st: LearningStep) -> np.ndarray:
        """Psi(k) of (27):

        [L1^T/2 - eta1 W1^T] zeta + W1^T Phi'[L2^T/2 - eta2 W2^T] x
        + W1^T Phi'[L3^T - 2 eta3 W3^T] Phi(k-1) + gamma4 S Gamma^T Gamma / 4
        + (1 - eta4) S W4^T Gamma / ||S||,
        with L1 = gamma1 zeta S^T/2, L2 = gamma2 x S^T W1^T Phi'/2,
        L3 = gamma3 Phi(k-1) S^T W1^T Phi'.
        """
        g, eta = self.rates.gamma, self.rates.eta
        s, x, pp = st.s, st.x, st.phi_prev
        W1T = self.W1.T
        term1 = (g[0] / 4.0) * float(st.zeta @ st.zeta) * s - eta[0] * (W1T @ st.zeta)
        inner2 = (g[1] / 4.0) * float(x @ x) * st.v - eta[1] * (self.W2.T @ x)
        inner3 = g[2] * float(pp @ pp) * st.v - 2.0 * eta[2] * (self.W3.T @ pp)
        term23 = W1T @ (st.dphi * (inner2 + inner3))
        GG = float(st.Gamma @ st.Gamma)
        term4 = (g[3] / 4.0) * GG * s
        if st.s_norm > 1e-12:
            term4 = term4 + ((1.0 - eta[3]) * float(self.W4 @ st.Gamma) / st.s_norm) * s
        return term1 + term23 + term4

    def w4_term(self, st: LearningStep) -> float:
        return float(self.W4 @ st.Gamma)

    def update(self, st: LearningStep) -> None:
        """W_i(k+1) = W_i + Lambda_i - eta_i W_i (i = 1, 2, 4) and the projected W3 law (19)-(21).

        Projection (20) as printed: P_r = tr{(L3 - eta3 W3)^T W3} / (kappa + ||W3||^2) when
        ||W3|| >= bound and the trace is positive. (fix) In discrete time that term only removes
        the radial part of the increment, so the norm can still creep past the bound by the
        tangential part; a final radial clamp keeps ||W3||_F <= 0.99 sqrt(m) < sqrt(m), which is
        what the proof needs. The print's bound sqrt(m) is lowered to ``w3_bound`` so the clamp
        is rarely active.
        """
        g, eta, kappa = self.rates.gamma, self.rates.eta, self.rates.kappa
        s, v = st.s, st.v
        L1 = (g[0] / 2.0) * np.outer(st.zeta, s)
        L2 = (g[1] / 2.0) * np.outer(st.x, v)
        L3 = g[2] * np.outer(st.phi_prev, v)
        L4 = (g[3] / 2.0) * st.s_norm * st.Gamma
        self.W1 = self.W1 + L1 - eta[0] * self.W1
        self.W2 = self.W2 + L2 - eta[1] * self.W2
        inc3 = L3 - eta[2] * self.W3
        n3 = math.sqrt(float(np.sum(self.W3 * self.W3)))
        t = float(np.sum(inc3 * self.W3))
        pr = t / (kappa + n3 * n3) if (n3 >= self.w3_bound and t > 0.0) else 0.0
        W3 = self.W3 + inc3 - pr * self.W3
        limit = 0.99 * math.sqrt(self.m)
        n3new = math.sqrt(float(np.sum(W3 * W3)))
        if n3new > limit:
            W3 = W3 * (limit / n3new)
        self.W3 = W3
        self.W4 = self.W4 + L4 - eta[3] * self.W4

    def advance(self, st: LearningStep) -> None:
        """Keep Phi_hat(k) as the next step's Phi_hat(k-1) (the recurrence, learning or not)."""
        self.phi_prev = st.phi
