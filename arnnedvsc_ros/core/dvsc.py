"""Discrete variable structure control, DVSC (5)-(15), and the loop machinery ARNNEDVSC shares.

At sample k the controller has the measured Y(k) and the inputs up to U(k-1). The law of the
paper computes U(k'-d) at "paper time" k' from S(k'-1..k'-d), E(k'-1) and X(k'):

* causal mode (a real robot): k' = k + d. The outputs Y(k+1..k+d-1) are not measured yet;
  they are predicted with the nominal model, Yhat(k+j) = F1bar(X(k+j)) + F2bar U(k+j-d),
  and the result is U(k), held over the next period.
* paper mode (NARMA simulations, as in the paper's figures): k' = k + 1. The result is
  U(k+1-d), which the simulated NARMA plant uses for Y(k+1).
* causal mode with a computation delay of c samples (a real-time loop, where the command
  computed from Y(k) reaches the motors at sample k + c): k' = k + d + c, predicting
  Y(k+1..k+d+c-1); the result is U(k+c).

All share everything else; the preview p = k' - 1 - k is d - 1 + c or 0.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from itertools import islice
from operator import add, mul, sub
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.plants.base import NominalModel
from arnnedvsc_ros.core.surface import surface_values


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


class _GainValues(NamedTuple):
    """A :class:`Gains` as plain floats (lists for the diagonals): what ``step`` reads."""

    h: list[list[float]]
    t1: list[float]
    t2: list[float]
    alpha: float
    mu: float
    beta: float
    c1: float
    c2: float
    c3: float
    gain_form: str
    u_max: float

    @classmethod
    def of(cls, g: Gains) -> _GainValues:
        return cls(np.asarray(g.h, float).tolist(), np.asarray(g.t1, float).tolist(),
                   np.asarray(g.t2, float).tolist(), float(g.alpha), float(g.mu),
                   float(g.beta), float(g.c1), float(g.c2), float(g.c3), g.gain_form,
                   float(g.u_max))


class DVSC:
    """DVSC (5)-(15) on a nominal NARMA model; ``step`` is called once per sample.

    The law runs on plain Python floats (n-vectors as lists, n x n matrices as lists of rows):
    with n = 2 every numpy operation would cost more than the arithmetic it does. ``gains``
    is read through a float copy made when it is assigned: replace it (``ctrl.gains =
    new_gains``) rather than editing its arrays in place.
    """

    def __init__(self, model: NominalModel, gains: Gains, mode: str = "causal",
                 initial_output: np.ndarray | None = None, compute_delay: int = 0,
                 input_hold: float = 0.0, surface_decay: float = 1.0,
                 switching_scale: float = 1.0) -> None:
        if mode not in ("causal", "paper"):
            raise ValueError(f"mode must be 'causal' or 'paper', not {mode!r}")
        if compute_delay < 0 or (mode == "paper" and compute_delay):
            raise ValueError("compute_delay must be >= 0, and 0 in paper mode")
        self.model = model
        self.n, self.d = model.n, model.d
        self.gains = gains
        self.mode = mode
        # A command computed from Y(k) that only acts from sample k + delay (a real loop's
        # computation and transport time) is U(k + delay): predict that much further ahead.
        self.compute_delay = compute_delay
        # robot.input_hold lambda: solve for U as if a fraction lambda of it were also the
        # previous input (F2bar + lambda D3), so the inverse keeps the model's zero near -a0
        # instead of cancelling it (0: the paper's one-step inverse)
        self.input_hold = float(input_hold)
        self._d3 = model.input_jacobian().tolist() if self.input_hold else None
        # robot.surface_decay lambda: U_eq aims at S(k') = lambda S(k'-d) instead of holding S
        # (1, the paper: only U_sw reduces S, and only outside S*); robot.switching_scale
        # multiplies U_sw (1: the paper)
        self.surface_decay = float(surface_decay)
        self.switching_scale = float(switching_scale)
        self.preview = model.d - 1 + compute_delay if mode == "causal" else 0
        self._y0 = np.zeros(self.n) if initial_output is None else np.asarray(initial_output, float)
        self.reset()

    @property
    def gains(self) -> Gains:
        return self._gains

    @gains.setter
    def gains(self, gains: Gains) -> None:
        if gains.h.shape[0] != self.d:
            raise ValueError(f"the surface needs d = {self.d} matrices H_j, "
                             f"got {gains.h.shape[0]}")
        self._gains = gains
        self._g = _GainValues.of(gains)

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Zero initial conditions: past Y at the initial output, past U, S and E at 0.

        The histories are newest first: ``_y[0]`` = Y(k-1) before a step appends Y(k),
        ``_u[0]`` the newest input U(k+p-d), ``_s[j]`` = S(k-1-j).
        """
        n, m = self.n, self.model
        zero = [0.0] * n
        self._y: deque[list[float]] = deque([self._y0.tolist()] * m.ny, maxlen=m.ny)
        depth = m.nu + self.preview + 1
        self._u: deque[list[float]] = deque([zero] * depth, maxlen=depth)
        self._s: deque[list[float]] = deque([zero] * self.d, maxlen=self.d)
        self._e_prev = zero
        self.k = 0

    @property
    def s_star(self) -> float:
        return s_star(self.gains.alpha, self.gains.mu, self._beta())

    def _beta(self) -> float:
        return self._g.beta

    def inputs(self) -> list[list[float]]:
        """The computed inputs, newest first: ``inputs()[0]`` = U(k+p+1-d) after step k."""
        return list(self._u)

    def sample_offsets(self) -> int:
        """How many future reference samples ``step`` needs beyond Y_d(k): p + 1."""
        return self.preview + 1

    # -- the law -----------------------------------------------------------------------------
    def step(self, y: np.ndarray, yd: np.ndarray) -> ControlOutput:
        """One sample: ``y`` = Y(k); ``yd[i]`` = Y_d(k+i) for i = 0..p+1 (p = preview).

        With k' = k + p + 1 the paper's time, it computes

        * S(k) from the measurement (4), and in causal mode (p = d - 1) the predictions
          Yhat(k+j) = F1bar(X(k+j)) + F2bar U(k+j-d), E(k+j), S(k+j) for j = 1..p;
        * Q(k') (6) = sum_j H_j S(k'-j) - S(k'-d) + T1 [Y_d(k') - F1bar(X(k'))] + T2 E(k'-1),
          i.e. (4) with E(k') replaced by Y_d(k') - F1bar, minus S(k'-d);
        * U_eq = (T1 F2bar)^-1 [Q + compensation] (7) / (22), U_sw (9) / (23), and
          U = clip(U_eq + U_sw, -u_max, u_max).
        """
        g, m, p, d = self._g, self.model, self.preview, self.d
        ny, nu = m.ny, m.nu
        y = np.asarray(y, dtype=float).tolist()
        yd = np.asarray(yd, dtype=float).tolist()
        # S(k) from the measurement (4).
        e = list(map(sub, yd[0], y))
        s_meas = surface_values(g.h, g.t1, g.t2, self._s, e, self._e_prev)
        self._y.appendleft(y)
        self._s.appendleft(s_meas)
        self._e_prev = e
        # Newest-first timelines: ys[0] = Y(k+f) after f predictions, likewise ss, es.
        ys, ss, es = list(self._y), list(self._s), [e]
        us = self._u  # us[0] = U(k+p-d); X(k+j) holds U(k+j-d-1..): us[p-j+1 ...]
        for j in range(1, p + 1):
            f1, f2 = _evaluate(m, ys[:ny], list(islice(us, p - j + 1, p - j + 1 + nu)))
            u_act = us[p - j]  # U(k+j-d)
            y_j = list(map(add, f1, _matvec(f2, u_act)))
            e_j = list(map(sub, yd[j], y_j))
            ss.insert(0, surface_values(g.h, g.t1, g.t2, ss[:d], e_j, es[0]))
            ys.insert(0, y_j)
            es.insert(0, e_j)
        # X(k') = [Y(k'-1) ..., U(k'-d-1) ...]
        X_y, X_u = ys[:ny], list(islice(us, nu))
        f1, f2 = _evaluate(m, X_y, X_u)
        s_ref = ss[d - 1]  # S(k'-d)
        # Q(k') (6)
        q = list(map(sub, surface_values(g.h, g.t1, g.t2, ss[:d], list(map(sub, yd[p + 1], f1)),
                                         es[0]), s_ref))
        if self.surface_decay != 1.0:
            c = 1.0 - self.surface_decay
            q = [q[i] + c * s_ref[i] for i in range(len(q))]
        if self._d3 is not None:
            lam, d3, u_prev = self.input_hold, self._d3, X_u[0]
            f2 = [[f2[i][j] + lam * d3[i][j] for j in range(2)] for i in range(2)]
            du = _matvec(d3, u_prev)
            q = [q[i] + lam * g.t1[i] * du[i] for i in range(2)]
        a_inv = _inverse(g.t1, f2)  # (T1 F2bar)^-1
        s_norm = math.hypot(*s_ref)
        comp, extra = self._compensation(X_y, X_u, s_ref, s_norm)
        if comp is not None:
            q = list(map(add, q, comp))
        u_eq = _matvec(a_inv, q)
        xi, u_sw = self._switching(a_inv, s_ref, s_norm)
        if self.switching_scale != 1.0:
            u_sw = [self.switching_scale * x for x in u_sw]
        u, saturated = _clip(list(map(add, u_eq, u_sw)), g.u_max)
        self._u.appendleft(u)
        self.k += 1
        # One array for the published vectors (cheaper than one np.array each).
        rows = [u, u_eq, u_sw, s_meas, ys[p - 1]] if p else [u, u_eq, u_sw, s_meas]
        arrays = list(np.array(rows))
        out = ControlOutput(u=arrays[0], u_eq=arrays[1], u_sw=arrays[2], s=arrays[3],
                            s_norm=s_norm, xi=xi, saturated=saturated,
                            y_pred=arrays[4] if p else None)
        if extra is not None:
            out.sigma, out.learning, out.w_norms = extra
        return out

    def _switching(self, a_inv: list[list[float]], s_ref: list[float], s_norm: float
                   ) -> tuple[float, list[float]]:
        """U_sw = xi beta (T1 F2bar)^-1 S(k-d) / ((1 - a^2) ||S(k-d)||) outside S* (9), else 0."""
        g = self._g
        beta = self._beta()
        if s_norm <= s_star(g.alpha, g.mu, beta):
            return 0.0, [0.0] * self.n
        xi = switching_gain(s_norm, g.alpha, g.mu, beta, g.c1, g.c2, g.c3, g.gain_form)
        c = xi * beta / ((1.0 - g.alpha * g.alpha) * s_norm)
        u_sw = _matvec(a_inv, s_ref)
        for i in range(len(u_sw)):
            u_sw[i] *= c
        return xi, u_sw

    def _compensation(self, X_y: list[list[float]], X_u: list[list[float]],
                      s_ref: list[float], s_norm: float
                      ) -> tuple[list[float] | None, tuple | None]:
        """The learned term added to Q in (22); DVSC has none."""
        return None, None


def _evaluate(model: NominalModel, y_past: list[list[float]], u_past: list[list[float]]
              ) -> tuple[list[float], list[list[float]]]:
    """F1bar(X), F2bar(X) as floats for the regressor rows ``y_past``, ``u_past``."""
    f1, f2 = model.evaluate(np.array(y_past), np.array(u_past))
    return f1.tolist(), f2.tolist()


def _matvec(a: list[list[float]], x: list[float]) -> list[float]:
    """a @ x for a matrix as a list of rows."""
    out = []
    for row in a:
        out.append(sum(map(mul, row, x)))
    return out


def _clip(v: list[float], limit: float) -> tuple[list[float], bool]:
    """clip(v, -limit, limit) and whether it changed anything (also True for NaN)."""
    out, changed = [], False
    for x in v:
        c = min(max(x, -limit), limit)
        changed = changed or c != x
        out.append(c)
    return out, changed


def _inverse(t1: list[float], f2: list[list[float]]) -> list[list[float]]:
    """Inverse of a = T1 F2bar, closed form for 2x2 (the hot path), raising if singular."""
    if len(f2) == 2:
        (t0, t1_), ((f00, f01), (f10, f11)) = t1, f2
        a00, a01, a10, a11 = t0 * f00, t0 * f01, t1_ * f10, t1_ * f11
        det = a00 * a11 - a01 * a10
        scale = max(abs(a00), abs(a01), abs(a10), abs(a11))
        if not abs(det) > 1e-12 * scale * scale:
            raise SingularInputGainError(f"T1 F2bar(X) is singular (det {det:.3g}); F2bar must be "
                                         "nonsingular for every X")
        return [[a11 / det, -a01 / det], [-a10 / det, a00 / det]]
    try:
        inv = np.linalg.inv(np.array(t1)[:, None] * np.array(f2))
    except np.linalg.LinAlgError:
        raise SingularInputGainError("T1 F2bar(X) is singular; F2bar must be nonsingular") from None
    return inv.tolist()
