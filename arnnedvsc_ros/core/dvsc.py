"""Discrete variable structure control, DVSC (5)-(15), and the loop machinery ARNNEDVSC shares.

At sample k the controller has the measured Y(k) and the inputs up to U(k-1). The law of the
paper computes U(k'-d) at "paper time" k' from S(k'-1..k'-d), E(k'-1) and X(k'):

* causal mode (a real robot): k' = k + d. The outputs Y(k+1..k+d-1) are not measured yet;
  they are predicted with the nominal model, Yhat(k+j) = F1bar(X(k+j)) + F2bar U(k+j-d),
  and the result is U(k), held over the next period.
* paper mode (NARMA simulations, as in the paper's figures): k' = k + 1. The result is
  U(k+1-d), which the simulated NARMA plant uses for Y(k+1).

Both share everything else; the preview p = k' - 1 - k is d - 1 or 0.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from arnnedvsc_ros.core.plants.base import NominalModel
from arnnedvsc_ros.core.surface import surface


class SingularInputGainError(ArithmeticError):
    """T1 F2bar(X) is singular at run time: the equivalent control (7) does not exist."""


def g_coefficients(s_norm: float, alpha: float, mu: float, beta: float) -> tuple[float, float]:
    """g1, g2 of Theorem 1 (12)-(13):

    g1 = (1-a)^2 ||S|| / ((1+a) beta) - (1-a),   g2 = (1-a)^2 (beta^2 + mu ||S||^2) / beta^2.
    """
    om = 1.0 - alpha
    g1 = om * om * s_norm / ((1.0 + alpha) * beta) - om
    g2 = om * om * (beta * beta + mu * s_norm * s_norm) / (beta * beta)
    return g1, g2


def gain_interval(s_norm: float, alpha: float, mu: float, beta: float) -> tuple[float, float]:
    """(xi1, xi2) = g1 -+ sqrt(g1^2 - g2): the switching gains that give convergence (11).

    (nan, nan) when g1^2 - g2 <= 0, which happens exactly when ||S|| <= S* (Lemma 1).
    """
    g1, g2 = g_coefficients(s_norm, alpha, mu, beta)
    disc = g1 * g1 - g2
    if disc <= 0.0:
        return math.nan, math.nan
    r = math.sqrt(disc)
    return g1 - r, g1 + r


def switching_gain(s_norm: float, alpha: float, mu: float, beta: float,
                   c1: float, c2: float, c3: float, form: str = "shifted") -> float:
    """The switching gain xi of Remark 5 (15), for ||S(k-d)|| > S*.

    With r = sqrt(g1^2 - g2) and f = 1 - c2 exp(-c3 ||S||):

    * ``shifted`` (equations.md's reading): xi = xi1 + c1 r f, inside (xi1, xi2) for
      0 < c1 <= 2;
    * ``literal`` (the print): xi = g1 + c1 r f, which leaves (xi1, xi2) for c1 > 1.

    Returns 0 when g1^2 - g2 <= 0 (inside the convergent set no switching is applied).
    """
    g1, g2 = g_coefficients(s_norm, alpha, mu, beta)
    disc = g1 * g1 - g2
    if disc <= 0.0:
        return 0.0
    r = math.sqrt(disc)
    f = 1.0 - c2 * math.exp(-c3 * s_norm)
    base = g1 - r if form == "shifted" else g1
    return base + c1 * r * f


def s_star(alpha: float, mu: float, beta: float) -> float:
    """S* = 2 (1+a) beta / ((1-a) gamma), gamma = 1 - mu (1+a)^2/(1-a)^2: the set (14)."""
    gamma = 1.0 - mu * (1.0 + alpha) ** 2 / (1.0 - alpha) ** 2
    return 2.0 * (1.0 + alpha) * beta / ((1.0 - alpha) * gamma)


@dataclass
class Gains:
    """The tunable part of the law. H has shape (d, n); the rest are diagonals or scalars."""

    h: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    alpha: float
    mu: float
    beta: float
    c1: float
    c2: float
    c3: float
    gain_form: str = "shifted"
    u_max: float = math.inf


@dataclass
class ControlOutput:
    """One step's command and internals (what the controller node publishes)."""

    u: np.ndarray            # the command, saturated
    u_eq: np.ndarray         # equivalent control (7) / (22)
    u_sw: np.ndarray         # switching control (9) / (23)
    s: np.ndarray            # S(k), measured
    s_norm: float            # ||S(k'-d)||, the value the switching law and sigma use
    xi: float                # switching gain
    sigma: float = 0.0       # learning blend (ARNNEDVSC)
    learning: bool = False   # weights updated this step
    w_norms: np.ndarray = field(default_factory=lambda: np.zeros(4))
    saturated: bool = False
    y_pred: np.ndarray | None = None  # causal mode: the predicted Yhat(k+1)


class DVSC:
    """DVSC (5)-(15) on a nominal NARMA model; ``step`` is called once per sample."""

    def __init__(self, model: NominalModel, gains: Gains, mode: str = "causal",
                 initial_output: np.ndarray | None = None) -> None:
        if mode not in ("causal", "paper"):
            raise ValueError(f"mode must be 'causal' or 'paper', not {mode!r}")
        if gains.h.shape[0] != model.d:
            raise ValueError(f"the surface needs d = {model.d} matrices H_j, "
                             f"got {gains.h.shape[0]}")
        self.model = model
        self.gains = gains
        self.mode = mode
        self.n, self.d = model.n, model.d
        self.preview = model.d - 1 if mode == "causal" else 0
        self._y0 = np.zeros(self.n) if initial_output is None else np.asarray(initial_output, float)
        self.reset()

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Zero initial conditions: past Y at the initial output, past U, S and E at 0."""
        n, m = self.n, self.model
        zero = np.zeros(n)
        self._y: deque[np.ndarray] = deque([self._y0.copy()] * m.ny, maxlen=m.ny)  # [-1] = Y(k-1)
        self._u: deque[np.ndarray] = deque([zero] * (m.nu + m.d + 1), maxlen=m.nu + m.d + 1)
        self._s: deque[np.ndarray] = deque([zero] * self.d, maxlen=self.d)
        self._e_prev = zero
        self.k = 0

    @property
    def s_star(self) -> float:
        return s_star(self.gains.alpha, self.gains.mu, self._beta())

    def _beta(self) -> float:
        return self.gains.beta

    def sample_offsets(self) -> int:
        """How many future reference samples ``step`` needs beyond Y_d(k): p + 1."""
        return self.preview + 1

    # -- the law -----------------------------------------------------------------------------
    def step(self, y: np.ndarray, yd: np.ndarray) -> ControlOutput:
        """One sample: ``y`` = Y(k); ``yd[i]`` = Y_d(k+i) for i = 0..p+1 (p = preview)."""
        g, m, p, d = self.gains, self.model, self.preview, self.d
        y = np.asarray(y, dtype=float)
        # S(k) from the measurement (4).
        e = yd[0] - y
        s_meas = surface(g.h, g.t1, g.t2, [self._s[-1 - j] for j in range(d)], e, self._e_prev)
        self._y.append(y)
        self._s.append(s_meas)
        self._e_prev = e
        # ys[f], ss[f], es[f]: Y, S, E at k+f - measured for f <= 0, predicted for 1..p.
        ys = {-j: self._y[-1 - j] for j in range(m.ny)}
        ss = {-j: self._s[-1 - j] for j in range(d)}
        es = {0: e}
        u_back = self._u  # [-1] is the newest input, U(k+p-d)
        for j in range(1, p + 1):
            yp = [ys[j - 1 - i] for i in range(m.ny)]
            up = [u_back[-1 - (p - j + 1 + i)] for i in range(m.nu)]
            f1, f2 = m.evaluate(np.array(yp), np.array(up))
            ys[j] = f1 + f2 @ u_back[-1 - (p - j)]
            es[j] = yd[j] - ys[j]
            ss[j] = surface(g.h, g.t1, g.t2, [ss[j - 1 - i] for i in range(d)], es[j], es[j - 1])
        kp = p + 1  # paper time k' as an offset from k
        X_y = np.array([ys[kp - 1 - i] for i in range(m.ny)])
        X_u = np.array([u_back[-1 - i] for i in range(m.nu)])
        f1, f2 = m.evaluate(X_y, X_u)
        s_ref = ss[kp - d]
        # Q(k') (6); note sum_j H_j S(k'-j) - S(k'-d).
        q = g.t1 * (yd[kp] - f1) + g.t2 * es[kp - 1] - s_ref
        for j in range(1, d + 1):
            q = q + g.h[j - 1] * ss[kp - j]
        a = g.t1[:, None] * f2  # T1 F2bar
        a_inv = _inverse(a)
        s_norm = float(math.sqrt(s_ref @ s_ref))
        comp, extra = self._compensation(X_y, X_u, s_ref, s_norm)
        u_eq = a_inv @ (q + comp)
        xi, u_sw = self._switching(a_inv, s_ref, s_norm)
        u_raw = u_eq + u_sw
        u = np.clip(u_raw, -g.u_max, g.u_max)
        saturated = bool(np.any(u != u_raw))
        self._u.append(u)
        self.k += 1
        out = ControlOutput(u=u, u_eq=u_eq, u_sw=u_sw, s=s_meas, s_norm=s_norm, xi=xi,
                            saturated=saturated, y_pred=ys.get(1) if p else None)
        if extra is not None:
            out.sigma, out.learning, out.w_norms = extra
        return out

    def _switching(self, a_inv: np.ndarray, s_ref: np.ndarray, s_norm: float
                   ) -> tuple[float, np.ndarray]:
        """U_sw = xi beta (T1 F2bar)^-1 S(k-d) / ((1 - a^2) ||S(k-d)||) outside S* (9), else 0."""
        g = self.gains
        beta = self._beta()
        if s_norm <= s_star(g.alpha, g.mu, beta):
            return 0.0, np.zeros(self.n)
        xi = switching_gain(s_norm, g.alpha, g.mu, beta, g.c1, g.c2, g.c3, g.gain_form)
        return xi, (xi * beta / ((1.0 - g.alpha * g.alpha) * s_norm)) * (a_inv @ s_ref)

    def _compensation(self, X_y: np.ndarray, X_u: np.ndarray, s_ref: np.ndarray,
                      s_norm: float) -> tuple[np.ndarray | float, tuple | None]:
        """The learned term added to Q in (22); DVSC has none."""
        return 0.0, None


def _inverse(a: np.ndarray) -> np.ndarray:
    """Inverse of T1 F2bar, closed form for 2x2 (the hot path), raising if singular."""
    if a.shape == (2, 2):
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        scale = max(abs(a[0, 0]), abs(a[0, 1]), abs(a[1, 0]), abs(a[1, 1]))
        if not abs(det) > 1e-12 * scale * scale:
            raise SingularInputGainError(f"T1 F2bar(X) is singular (det {det:.3g}); F2bar must be "
                                    "nonsingular for every X")
        return np.array([[a[1, 1], -a[0, 1]], [-a[1, 0], a[0, 0]]]) / det
    try:
        inv = np.linalg.inv(a)
    except np.linalg.LinAlgError:
        raise SingularInputGainError("T1 F2bar(X) is singular; F2bar must be nonsingular") from None
    return inv
