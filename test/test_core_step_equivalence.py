"""The optimised controller step against a plain transcription of equations.md.

The reference below is written from docs (equations.md sections 2-7) with full numpy
matrices, absolute-time dictionaries and no shortcuts: (4) surface, (6) Q, (7)/(22) U_eq,
(9)/(23) U_sw with the switching gain (15) (the "shifted" reading), sigma with the (fix),
(16)-(19) the RNN and its laws, (27) Psi, and both timing modes of section 7. Both are fed
the same random measurements and references for a few dozen steps; every output must agree
to rounding. It guards the law against speed work, so it must not share code with core/.
"""

from collections import defaultdict

import numpy as np
import pytest

from arnnedvsc_ros.core.law.arnnedvsc import ARNNEDVSC
from arnnedvsc_ros.core.law.dvsc import DVSC, Gains
from arnnedvsc_ros.core.network.rnn import RNN, LearningRates


class RandomModel:
    """A smooth nonlinear NARMA nominal model with nonsingular F2bar(X)."""

    def __init__(self, n: int, d: int, seed: int) -> None:
        self.n, self.ny, self.nu, self.d = n, 3, 2, d
        rng = np.random.default_rng(seed)
        k = n * (self.ny + self.nu)
        self.A = rng.normal(0.0, 0.3 / k, (n, k))
        self.B = rng.normal(0.0, 1.0, (n, k))
        self.F0 = 2.0 * np.eye(n) + rng.normal(0.0, 0.2, (n, n))
        self.c = rng.normal(0.0, 0.5, k)

    def evaluate(self, y_past, u_past):
        X = np.concatenate((np.ravel(y_past), np.ravel(u_past)))
        F1 = self.A @ X + 0.1 * np.sin(self.B @ X)
        F2 = self.F0 + 0.1 * np.cos(self.c @ X) * np.eye(self.n)
        return F1, F2


def reference_run(model, gains, mode, y0, ys, yds, learn=None):
    """Yield the reference's outputs for the measurements ``ys`` and references ``yds``."""
    n, d, ny, nu = model.n, model.d, model.ny, model.nu
    H, T1, T2 = [np.diag(h) for h in gains.h], np.diag(gains.t1), np.diag(gains.t2)
    a, mu, c1, c2, c3 = gains.alpha, gains.mu, gains.c1, gains.c2, gains.c3
    beta = learn["beta_tilde"] if learn else gains.beta
    p = d - 1 if mode == "causal" else 0
    zero = np.zeros(n)
    Y = defaultdict(lambda: np.asarray(y0, float))  # Y(t) for t < 0 is the initial output
    U, S, E = defaultdict(lambda: zero), defaultdict(lambda: zero), defaultdict(lambda: zero)
    if learn:
        W1, W2, W3, W4 = np.zeros((learn["m"], n)), learn["W2"].copy(), \
            np.zeros((learn["m"], learn["m"])), np.zeros(2)
        phi_prev = np.zeros(learn["m"])

    def surface(Sd, Ed, t):  # (4)
        return sum(H[j - 1] @ Sd[t - j] for j in range(1, d + 1)) + T1 @ Ed[t] + T2 @ Ed[t - 1]

    def regressor(Yd_, t):  # X(t) = [Y(t-1) .. Y(t-ny), U(t-d-1) .. U(t-d-nu)]
        return (np.array([Yd_[t - 1 - i] for i in range(ny)]),
                np.array([U[t - d - 1 - i] for i in range(nu)]))

    for k, (y, yd) in enumerate(zip(ys, yds, strict=True)):
        Yd = {k + i: yd[i] for i in range(p + 2)}
        Y[k] = np.asarray(y, float)
        E[k] = Yd[k] - Y[k]
        S[k] = surface(S, E, k)
        s_meas = S[k]
        # section 7: predictions Yhat(k+j), j = 1..p, on copies of the histories
        Yl, El, Sl = Y.copy(), E.copy(), S.copy()
        for j in range(1, p + 1):
            t = k + j
            F1, F2 = model.evaluate(*regressor(Yl, t))
            Yl[t] = F1 + F2 @ U[t - d]
            El[t] = Yd[t] - Yl[t]
            Sl[t] = surface(Sl, El, t)
        kp = k + p + 1
        F1, F2 = model.evaluate(*regressor(Yl, kp))
        s_ref = Sl[kp - d]
        s_norm = np.linalg.norm(s_ref)
        # (6)
        Q = (sum(H[j - 1] @ Sl[kp - j] for j in range(1, d + 1)) - Sl[kp - d]
             + T1 @ (Yd[kp] - F1) + T2 @ El[kp - 1])
        TF = T1 @ F2
        extra = {"sigma": 0.0, "learning": False, "w_norms": np.zeros(4)}
        comp = np.zeros(n)
        if learn:  # (16)-(19), (22), (27)
            g, eta, rho = learn["gamma"], learn["eta"], learn["rho"]
            x = np.concatenate((Yl[kp - 1], U[kp - d - 1], [learn["bias"]]))
            phi = np.tanh(rho * (W2.T @ x + W3.T @ phi_prev))
            dPhi = np.diag(rho * (1.0 - phi ** 2))
            zeta = phi - dPhi @ W2.T @ x - 2.0 * dPhi @ W3.T @ phi_prev
            Gamma = np.array([1.0, np.linalg.norm(phi_prev)])
            sn, sc = s_ref, s_ref[:, None]  # S(k-d) as a vector and as a column
            L1 = g[0] * np.outer(zeta, sn) / 2.0
            L2 = g[1] * x[:, None] @ sc.T @ W1.T @ dPhi / 2.0
            L3 = g[2] * phi_prev[:, None] @ sc.T @ W1.T @ dPhi
            L4 = g[3] * s_norm * Gamma / 2.0
            ns1, ns2 = learn["ns1"], learn["ns2"]
            sigma = 1.0 if s_norm < ns2 else 0.0 if s_norm > ns1 else (ns1 - s_norm) / (ns1 - ns2)
            if sigma > 0.0:
                Psi = ((L1.T / 2.0 - eta[0] * W1.T) @ zeta
                       + W1.T @ dPhi @ (L2.T / 2.0 - eta[1] * W2.T) @ x
                       + W1.T @ dPhi @ (L3.T - 2.0 * eta[2] * W3.T) @ phi_prev
                       + g[3] * sn * (Gamma @ Gamma) / 4.0)
                if s_norm > 0.0:  # S / ||S|| is taken as 0 at S = 0
                    Psi = Psi + (1.0 - eta[3]) * sn * (W4 @ Gamma) / s_norm
                comp = sigma * (W1.T @ phi + Psi)
                W1, W2, W4 = W1 + L1 - eta[0] * W1, W2 + L2 - eta[1] * W2, W4 + L4 - eta[3] * W4
                W3 = W3 + L3 - eta[2] * W3  # (20)'s projection is off: ||W3|| stays small here
                assert np.linalg.norm(W3) < 0.9 * np.sqrt(learn["m"])
            phi_prev = phi
            extra = {"sigma": sigma, "learning": sigma > 0.0,
                     "w_norms": np.array([np.linalg.norm(w) for w in (W1, W2, W3, W4)])}
        U_eq = np.linalg.solve(TF, Q + comp)  # (7) / (22)
        gamma = 1.0 - mu * (1.0 + a) ** 2 / (1.0 - a) ** 2
        s_star = 2.0 * (1.0 + a) * beta / ((1.0 - a) * gamma)  # (14)
        xi, U_sw = 0.0, np.zeros(n)
        if s_norm > s_star:  # (9), (12)-(13), (15)
            G1 = (1.0 - a) ** 2 * s_norm / ((1.0 + a) * beta) - (1.0 - a)
            G2 = (1.0 - a) ** 2 * (beta ** 2 + mu * s_norm ** 2) / beta ** 2
            r = np.sqrt(G1 ** 2 - G2)
            xi = (G1 - r) + c1 * r * (1.0 - c2 * np.exp(-c3 * s_norm))
            U_sw = xi * beta * np.linalg.solve(TF, s_ref) / ((1.0 - a ** 2) * s_norm)
        u = np.clip(U_eq + U_sw, -gains.u_max, gains.u_max)
        U[kp - d] = u
        yield dict(u=u, u_eq=U_eq, u_sw=U_sw, s=s_meas, s_norm=s_norm, xi=xi,
                   y_pred=Yl[k + 1] if p else None, **extra)


def _gains(n, d, rng, u_max):
    # a Schur-stable H: roots of z^d - sum H_j z^(d-j) inside the unit circle
    h = np.array([[0.5], [-0.06], [0.001]])[:d] * np.ones(n) + rng.normal(0, 0.01, (d, n))
    return Gains(h=h, t1=1.0 + rng.uniform(0, 0.5, n),
                 t2=-0.8 * np.ones(n) + rng.normal(0, 0.05, n),
                 alpha=0.001, mu=0.003, beta=0.05, c1=0.75, c2=0.98, c3=4.0, u_max=u_max)


@pytest.mark.parametrize("n, d, mode, learn, u_max", [
    (2, 2, "causal", True, np.inf), (2, 2, "paper", True, 0.15), (2, 2, "causal", False, 0.15),
    (2, 3, "causal", True, np.inf), (3, 2, "paper", True, np.inf), (3, 3, "causal", False, np.inf),
])
def test_step_matches_the_transcribed_equations(n, d, mode, learn, u_max):
    rng = np.random.default_rng(100 * n + 10 * d + learn)
    model = RandomModel(n, d, seed=n + d)
    gains = _gains(n, d, rng, u_max)
    y0 = rng.normal(0, 0.5, n)
    if learn:
        rates = LearningRates(gamma=np.array([0.02, 0.04, 0.05, 0.01]),
                              eta=np.array([0.01, 0.02, 0.03, 0.04]), kappa=0.5)
        rnn = RNN(n, 6, rates, rho=0.8, w2_init_scale=0.3, seed=7)
        ctrl = ARNNEDVSC(model, gains, rnn, beta_tilde=0.03, ns1=2.5, ns2=1.2, mode=mode,
                         bias=1.0, initial_output=y0)
        spec = dict(m=6, W2=rnn.W2.copy(), gamma=rates.gamma, eta=rates.eta, rho=0.8, bias=1.0,
                    beta_tilde=0.03, ns1=2.5, ns2=1.2)
    else:
        ctrl = DVSC(model, gains, mode=mode, initial_output=y0)
        spec = None
    steps = 40
    ys = rng.normal(0, 0.7, (steps, n))
    yds = rng.normal(0, 0.7, (steps, ctrl.sample_offsets() + 1, n))
    seen = set()
    reference = reference_run(model, gains, mode, y0, ys, yds, spec)
    for y, yd, want in zip(ys, yds, reference, strict=True):
        out = ctrl.step(y, yd)
        for name in ("u", "u_eq", "u_sw", "s", "w_norms"):
            np.testing.assert_allclose(getattr(out, name), want[name], rtol=1e-9, atol=1e-12,
                                       err_msg=name)
        for name in ("s_norm", "xi", "sigma"):
            assert getattr(out, name) == pytest.approx(want[name], rel=1e-9, abs=1e-12), name
        assert out.learning == want["learning"]
        assert out.saturated == bool(np.any(want["u"] != want["u_eq"] + want["u_sw"]))
        if want["y_pred"] is None:
            assert out.y_pred is None
        else:
            np.testing.assert_allclose(out.y_pred, want["y_pred"], rtol=1e-9, atol=1e-12)
        seen.add((out.xi > 0.0, out.sigma == 1.0, 0.0 < out.sigma < 1.0, out.saturated))
    # the random states visit switching and blending (and saturation where limited)
    assert any(s[0] for s in seen)
    if learn:
        assert any(s[1] for s in seen) and any(s[2] for s in seen)
    if np.isfinite(u_max):
        assert any(s[3] for s in seen)


def test_replaced_gains_and_rates_take_effect():
    """The ROS node replaces ``gains`` and ``rnn.rates`` live: the next step must use them."""
    rng = np.random.default_rng(5)
    model = RandomModel(2, 2, seed=1)
    gains = _gains(2, 2, rng, np.inf)
    rates = LearningRates(gamma=np.full(4, 0.01), eta=np.full(4, 0.01), kappa=0.5)
    ctrl = ARNNEDVSC(model, gains, RNN(2, 6, rates, seed=3), 0.03, ns1=1e9, ns2=1e8)
    for _k in range(5):
        ctrl.step(rng.normal(0, 0.7, 2), rng.normal(0, 0.7, (3, 2)))
    frozen = LearningRates(gamma=np.zeros(4), eta=np.zeros(4), kappa=0.5)
    ctrl.rnn.rates = frozen
    ctrl.gains = Gains(**{**vars(gains), "u_max": 1e-3})
    before = [w.copy() for w in (ctrl.rnn.W1, ctrl.rnn.W2, ctrl.rnn.W3, ctrl.rnn.W4)]
    out = ctrl.step(rng.normal(0, 0.7, 2), rng.normal(0, 0.7, (3, 2)))
    assert out.learning and out.saturated and np.all(np.abs(out.u) <= 1e-3)
    for w, w0 in zip((ctrl.rnn.W1, ctrl.rnn.W2, ctrl.rnn.W3, ctrl.rnn.W4), before, strict=True):
        np.testing.assert_array_equal(w, w0)
    assert ctrl.rnn.rates is frozen and ctrl.gains.u_max == 1e-3
