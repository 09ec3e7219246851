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
    w2x: np.ndarray        # W2^T x(k)
    w3p: np.ndarray        # W3^T Phi_hat(k-1)
    pp2: float             # ||Phi_hat(k-1)||^2


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a b^T (as a (k,1) x (1,l) product: the cheapest numpy outer product for tiny vectors).

    Here and below ``x.dot(y)`` rather than ``x @ y``: on tiny arrays the method costs about
    half of the matmul operator."""
    return a[:, None].dot(b[None, :])


def _sq(w: np.ndarray) -> float:
    """||w||_F^2."""
    r = w.ravel()
    return float(r.dot(r))


class RNN:
    """Delta2 ~ W1^T Phi(W2^T x(k) + W3^T Phi(k-1))   (16), phi_i(s) = tanh(rho s)   (18).

    ``rates`` is read through a float copy made when it is assigned: replace it
    (``rnn.rates = new_rates``) rather than editing its arrays in place.
    """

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

    @property
    def rates(self) -> LearningRates:
        return self._rates

    @rates.setter
    def rates(self, rates: LearningRates) -> None:
        self._rates = rates
        # (gamma1..4, eta1..4, kappa) as Python floats
        self._r = (*np.asarray(rates.gamma, float).tolist(), *np.asarray(rates.eta, float).tolist(),
                   float(rates.kappa))

    def reset(self) -> None:
        n, m = self.n, self.m
        self.W1 = np.zeros((m, n))
        self.W2 = self._w2_init.copy()
        self.W3 = np.zeros((m, m))
        self.W4 = np.zeros(2)
        self.phi_prev = np.zeros(m)

    def norms(self) -> np.ndarray:
        """Frobenius norms ||W1||, ||W2||, ||W3||, ||W4||."""
        return np.sqrt((_sq(self.W1), _sq(self.W2), _sq(self.W3), _sq(self.W4)))

    def forward(self, x: np.ndarray, s: np.ndarray, s_norm: float) -> LearningStep:
        """Phi_hat(k), Phi_hat', Delta2_hat and zeta (17) for input x(k) and S(k-d):

        Phi_hat = Phi(W2^T x + W3^T Phi_hat(k-1)), Phi_hat' = diag(rho (1 - phi_i^2)),
        zeta = Phi_hat - Phi_hat' W2^T x - 2 Phi_hat' W3^T Phi_hat(k-1), Gamma = [1, ||Phi(k-1)||].
        """
        r, W1 = self.rho, self.W1
        phi_prev = self.phi_prev
        w2x = x.dot(self.W2)
        w3p = phi_prev.dot(self.W3)
        a = w2x + w3p
        if r == 1.0:  # the default rho: skip two multiplications by 1 (exact)
            phi = np.tanh(a)
            dphi = 1.0 - phi * phi
        else:
            phi = np.tanh(r * a)
            dphi = r * (1.0 - phi * phi)
        zeta = phi - dphi * (a + w3p)  # a + W3^T Phi(k-1) = W2^T x + 2 W3^T Phi(k-1)
        v = dphi * W1.dot(s)
        pp2 = float(phi_prev.dot(phi_prev))
        return LearningStep(phi=phi, phi_prev=phi_prev, dphi=dphi, zeta=zeta, v=v, x=x, s=s,
                            s_norm=s_norm, Gamma=np.array((1.0, math.sqrt(pp2))),
                            delta_hat=phi.dot(W1), w2x=w2x, w3p=w3p, pp2=pp2)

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
        g1, g2, g3, g4, e1, e2, e3, e4, _ = self._r
        zeta, x = st.zeta, st.x
        c_v = (g2 / 4.0) * float(x.dot(x)) + g3 * st.pp2
        inner = c_v * st.v - (e2 * st.w2x + (2.0 * e3) * st.w3p)
        gamma1, gamma2 = st.Gamma.tolist()
        c_s = (g1 / 4.0) * float(zeta.dot(zeta)) + (g4 / 4.0) * (gamma1 * gamma1 + gamma2 * gamma2)
        if st.s_norm > 1e-12:
            w41, w42 = self.W4.tolist()
            c_s += (1.0 - e4) * (w41 * gamma1 + w42 * gamma2) / st.s_norm
        return (st.dphi * inner - e1 * zeta).dot(self.W1) + c_s * st.s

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
        g1, g2, g3, g4, e1, e2, e3, e4, kappa = self._r
        v_row, W3 = st.v[None, :], self.W3
        self.W1 = self.W1 * (1.0 - e1) + _outer((g1 / 2.0) * st.zeta, st.s)
        self.W2 = self.W2 * (1.0 - e2) + ((g2 / 2.0) * st.x)[:, None].dot(v_row)
        L3 = (g3 * st.phi_prev)[:, None].dot(v_row)
        n3sq = _sq(W3)
        pr = 0.0
        if n3sq >= self.w3_bound * self.w3_bound:
            t = float(np.vdot(L3, W3)) - e3 * n3sq  # tr{(L3 - eta3 W3)^T W3}
            if t > 0.0:
                pr = t / (kappa + n3sq)
        W3 = W3 * (1.0 - e3 - pr) + L3
        limit = 0.99 * math.sqrt(self.m)
        n3new = math.sqrt(_sq(W3))
        if n3new > limit:
            W3 = W3 * (limit / n3new)
        self.W3 = W3
        c4 = (g4 / 2.0) * st.s_norm  # Lambda4 = c4 Gamma (a 2-vector: plain floats)
        (w41, w42), (gamma1, gamma2) = self.W4.tolist(), st.Gamma.tolist()
        self.W4 = np.array(((1.0 - e4) * w41 + c4 * gamma1, (1.0 - e4) * w42 + c4 * gamma2))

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
        g1, g2, g3, _, e1, e2, e3, _, _ = self._r
        phi, x = st.phi, st.x
        g = 1.0 / (1.0 + float(phi.dot(phi)) + float(x.dot(x)))
        b = st.dphi * self.W1.dot(err)
        self.W1 = self.W1 * (1.0 - e1) + _outer((g1 * g) * phi, err)
        self.W2 = self.W2 * (1.0 - e2) + _outer((g2 * g) * x, b)
        W3 = self.W3 * (1.0 - e3) + _outer((g3 * g) * st.phi_prev, b)
        limit = 0.99 * math.sqrt(self.m)
        n3 = math.sqrt(_sq(W3))
        self.W3 = W3 * (limit / n3) if n3 > limit else W3

    def advance(self, st: LearningStep) -> None:
        """Keep Phi_hat(k) as the next step's Phi_hat(k-1) (the recurrence, learning or not)."""
        self.phi_prev = st.phi
