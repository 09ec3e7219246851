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
from dataclasses import dataclass, field

import numpy as np

from arnnedvsc_ros.core.law import control_out as co
from arnnedvsc_ros.core.law import law_kernel as lk
from arnnedvsc_ros.core.law import switching_gain as sg
from arnnedvsc_ros.core.network.rnn_kernel import Network, RnnRates, step_size
from arnnedvsc_ros.core.plants.base import NominalModel
from arnnedvsc_ros.core.plants.nominal_kernel import NO_MODEL, ModelParams, model_params

_NO_RATES = RnnRates(np.zeros(4), np.zeros(4), 0.0, 0.0, 0.0)  # DVSC's placeholder network


class SingularInputGainError(ArithmeticError):
    """T1 F2bar(X) is singular at run time: the equivalent control (7) does not exist."""


def g_coefficients(s_norm: float, alpha: float, mu: float, beta: float) -> tuple[float, float]:
    """g1, g2 of Theorem 1 (12)-(13):

    g1 = (1-a)^2 ||S|| / ((1+a) beta) - (1-a),   g2 = (1-a)^2 (beta^2 + mu ||S||^2) / beta^2.
    """
    g1, g2 = sg.g_coefficients_of(float(s_norm), float(alpha), float(mu), float(beta))
    return float(g1), float(g2)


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
    return float(sg.switching_gain_of(float(s_norm), float(alpha), float(mu), float(beta),
                                      float(c1), float(c2), float(c3), form != "shifted"))


def gamma_of(alpha: float, mu: float) -> float:
    """gamma = 1 - mu (1+alpha)^2 / (1-alpha)^2 (Theorem 1); 0 < gamma < 1 is its condition."""
    return 1.0 - mu * (1.0 + alpha) ** 2 / (1.0 - alpha) ** 2


def s_star(alpha: float, mu: float, beta: float) -> float:
    """S* = 2 (1+a) beta / ((1-a) gamma), gamma = 1 - mu (1+a)^2/(1-a)^2: the set (14)."""
    return float(sg.s_star_of(float(alpha), float(mu), float(beta)))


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


def control_output(out: co.ControlOut, preview: int, arnn: bool) -> ControlOutput:
    """The :class:`ControlOutput` of row 0 of a step kernel's :class:`ControlOut`."""
    return ControlOutput(u=out.u[0].copy(), u_eq=out.u_eq[0].copy(), u_sw=out.u_sw[0].copy(),
                         s=out.s[0].copy(), s_norm=float(out.s_norm[0]),
                         xi=float(out.xi[0]), sigma=float(out.sigma[0]),
                         learning=bool(out.learning[0]),
                         w_norms=out.w_norms[0].copy() if arnn else np.zeros(4),
                         saturated=bool(out.saturated[0]),
                         y_pred=out.y_pred[0].copy() if preview else None)


def kernel_model(model: NominalModel) -> ModelParams:
    """The record of a model the compiled kernels evaluate, or one of kind NO_MODEL (a Python
    model: the law then calls its ``evaluate`` between the kernel's parts)."""
    get = getattr(model, "kernel_model", None)
    return get() if get is not None else model_params(NO_MODEL)


class DVSC:
    """DVSC (5)-(15) on a nominal NARMA model; ``step`` is called once per sample.

    The law is the compiled kernel of core/law/law_kernel.py over this object's records (the gains
    are copied into ``law_params`` when assigned: replace ``gains``
    (``ctrl.gains = new_gains``) rather than editing its arrays in place).
    """

    def __init__(self, model: NominalModel, gains: Gains, mode: str = "causal",
                 initial_output: np.ndarray | None = None, compute_delay: int = 0,
                 input_hold: float = 0.0, surface_decay: float = 1.0,
                 switching_scale: float = 1.0) -> None:
        if mode not in ("causal", "paper"):
            raise ValueError(f"mode must be 'causal' or 'paper', not {mode!r}")
        if compute_delay < 0 or (mode == "paper" and compute_delay):
            raise ValueError("compute_delay must be >= 0, and 0 in paper mode")
        self.n, self.d = model.n, model.d
        self.mode = mode
        # A command computed from Y(k) that only acts from sample k + delay (a real loop's
        # computation and transport time) is U(k + delay): predict that much further ahead.
        self.compute_delay = compute_delay
        # robot.input_hold lambda: solve for U as if a fraction lambda of it were also the
        # previous input (F2bar + lambda D3), so the inverse keeps the model's zero near -a0
        # instead of cancelling it (0: the paper's one-step inverse)
        self.input_hold = float(input_hold)
        # robot.surface_decay lambda: U_eq aims at S(k') = lambda S(k'-d) instead of holding S
        # (1, the paper: only U_sw reduces S, and only outside S*); robot.switching_scale
        # multiplies U_sw (1: the paper)
        self.surface_decay = float(surface_decay)
        self.switching_scale = float(switching_scale)
        self.preview = model.d - 1 + compute_delay if mode == "causal" else 0
        self._y0 = np.zeros(self.n) if initial_output is None else np.asarray(initial_output, float)
        self._out = co.control_out(1, self.n)
        self.model = model
        self.gains = gains
        self._scr = lk.scratch(self.n, self.preview, model.ny, self.d)
        self.reset()

    @property
    def model(self) -> NominalModel:
        return self._model

    @model.setter
    def model(self, model: NominalModel) -> None:
        self._model = model
        self._model_params = kernel_model(model)
        self._d3 = np.asarray(model.input_jacobian(), float) if self.input_hold \
            else np.zeros((self.n, self.n))
        if hasattr(self, "_gains"):
            self._pack()

    @property
    def model_compiled(self) -> bool:
        """Whether the kernels evaluate the model themselves (else its Python ``evaluate``)."""
        return self._model_params.kind != NO_MODEL

    @property
    def gains(self) -> Gains:
        return self._gains

    @gains.setter
    def gains(self, gains: Gains) -> None:
        if gains.h.shape[0] != self.d:
            raise ValueError(f"the surface needs d = {self.d} matrices H_j, "
                             f"got {gains.h.shape[0]}")
        self._gains = gains
        self._hm = np.array(gains.h, dtype=float).reshape(self.d, self.n)
        self._t1 = np.array(gains.t1, dtype=float).reshape(self.n)
        self._t2 = np.array(gains.t2, dtype=float).reshape(self.n)
        self._pack()

    def _pack(self) -> None:
        """The gains and options into the kernel's :class:`~law_kernel.LawParams`."""
        self.law_params = lk.LawParams(**self._param_fields())

    def _param_fields(self) -> dict:
        g, m = self._gains, self._model
        return dict(h=self._hm, t1=self._t1, t2=self._t2, d3=self._d3, x_scale=self._x_scale(),
                    alpha=float(g.alpha), mu=float(g.mu), beta=float(g.beta), c1=float(g.c1),
                    c2=float(g.c2), c3=float(g.c3), literal=g.gain_form != "shifted",
                    u_max=float(g.u_max), input_hold=self.input_hold,
                    surface_decay=self.surface_decay, switching_scale=self.switching_scale,
                    arnn=False, beta_tilde=0.0, ns1=0.0, ns2=0.0, bias=0.0,
                    scaled_input=False, innovation=False, preview=int(self.preview),
                    ny=int(m.ny), nu=int(m.nu))

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Zero initial conditions: past Y at the initial output, past U, S and E at 0.

        The histories are newest first (:class:`~law_kernel.LawState`).
        """
        n, m = self.n, self.model
        self.law_state = lk.LawState(np.tile(self._y0, (m.ny, 1)),
                                     np.zeros((m.nu + self.preview + 1, n)),
                                     np.zeros((self.d, n)), np.zeros(n))
        self.k = 0

    def restart(self, y: np.ndarray, u: np.ndarray | None = None) -> None:
        """Continue from a measured state after a hold: every past Y at the measured ``y``,
        every past U at ``u`` (None: :meth:`steady_input` of ``y``), S and E at 0; a network
        keeps its weights. From rest (``reset``) the model would start at 0 while the robot
        moves, and the first command would jump."""
        st = self.law_state
        st.y_hist[:] = np.asarray(y, float)
        st.u_hist[:] = self.steady_input(y) if u is None else np.asarray(u, float)
        st.s_hist[:] = 0.0
        st.e_prev[:] = 0.0

    def steady_input(self, y: np.ndarray) -> np.ndarray:
        """The constant U under which the nominal model holds a constant Y = ``y``: the root
        of F1bar(y.., U..) + F2bar U - y, affine in U (two evaluations per channel), clipped
        to the voltage limit. A restart on it starts the model cruising at the measured rates
        instead of braking from them."""
        m, n = self.model, self.n
        y = np.asarray(y, float)
        ys = np.tile(y, (m.ny, 1))

        def g(u: np.ndarray) -> np.ndarray:
            f1, f2 = m.evaluate(ys, np.tile(u, (m.nu, 1)))
            return np.asarray(f1, float) + np.asarray(f2, float) @ u - y

        g0 = g(np.zeros(n))
        jac = np.column_stack([g(np.eye(n)[i]) - g0 for i in range(n)])
        try:
            u = np.linalg.solve(jac, -g0)
        except np.linalg.LinAlgError:
            return np.zeros(n)
        lim = float(self._gains.u_max)
        return np.clip(u, -lim, lim) if np.all(np.isfinite(u)) else np.zeros(n)

    @property
    def s_star(self) -> float:
        return s_star(self.gains.alpha, self.gains.mu, self._beta())

    def _beta(self) -> float:
        return float(self._gains.beta)

    def inputs(self) -> list[list[float]]:
        """The computed inputs, newest first: ``inputs()[0]`` = U(k+p+1-d) after step k."""
        return self.law_state.u_hist.tolist()

    def sample_offsets(self) -> int:
        """How many future reference samples ``step`` needs beyond Y_d(k): p + 1."""
        return self.preview + 1

    def network(self) -> Network:
        """The network the kernel reads (DVSC: placeholders, never touched)."""
        n = self.n
        if not hasattr(self, "_no_rnn"):
            self._no_rnn = Network(np.zeros((1, n)), np.zeros((2 * n + 1, 1)), np.zeros((1, 1)),
                                   np.zeros(2), np.zeros(1), _NO_RATES,
                                   np.zeros(step_size(1, n)))
        return self._no_rnn

    def _x_scale(self) -> np.ndarray:
        return np.ones(2 * self.n + 1)

    def law(self) -> lk.Law:
        """The law kernel's records over this object's arrays (what ``step`` and the fast
        driver (core/simulation/fast.py) step in place)."""
        return lk.Law(self.law_params, self._model_params, self.law_state, self.network(),
                      self._scr)

    @staticmethod
    def dummy_law() -> lk.Law:
        """Placeholders of :meth:`law`'s types (for a driver running no law)."""
        z1, z2 = np.zeros(1), np.zeros((1, 1))
        params = lk.LawParams(z2, z1, z1, z2, z1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0.0, 0.0,
                              0.0, 0.0, False, 0.0, 0.0, 0.0, 0.0, False, False, 0, 0, 0)
        return lk.Law(params, model_params(NO_MODEL), lk.LawState(z2, z2, z2, z1),
                      Network(z2, z2, z2, z1, z1, _NO_RATES, z1),
                      lk.LawScratch(z2, z2, z2, z2, z2, z2))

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
        y = np.asarray(y, dtype=float)
        yd = np.asarray(yd, dtype=float)
        self._raw_step(y, yd)
        self.k += 1
        return self.last_output()

    def last_output(self) -> ControlOutput:
        """The published values of the last step."""
        return control_output(self._out, self.preview, self.law_params.arnn)

    def out_record(self) -> co.ControlOut:
        """The record the law kernel writes a step's published values into (row 0)."""
        return self._out

    def _raw_step(self, y: np.ndarray, yd: np.ndarray) -> None:
        """The kernel call(s) of one step, results in ``self._out``."""
        if self.model_compiled:
            status = lk.law_step(self.law(), y, yd, self._out)
        else:
            status = self._python_model_step(y, yd)
        if status == lk.SINGULAR:
            raise SingularInputGainError("T1 F2bar(X) is singular; F2bar must be nonsingular "
                                         "for every X")

    def _python_model_step(self, y: np.ndarray, yd: np.ndarray) -> int:
        """The kernel's three parts around a Python model's ``evaluate``."""
        m, n, p = self.model, self.n, self.preview
        ny, nu = m.ny, m.nu
        lp, st, scr = self.law_params, self.law_state, self._scr
        s_meas, res = scr.v[4, :n], scr.v[6, :n]
        lk.law_begin(lp, st, scr, y, yd, s_meas, res)
        ys, uh = scr.ys, st.u_hist
        for j in range(1, p + 1):
            top = p - j + 1
            f1, f2 = m.evaluate(ys[top:top + ny], uh[top:top + nu])
            lk.law_predict(lp, j, np.asarray(f1, float), np.asarray(f2, float), st, yd, scr,
                           res, res, False)
        f1, f2 = m.evaluate(ys[:ny], uh[:nu])
        return lk.law_finish(lp, np.asarray(f1, float), np.array(f2, float), st, yd, scr,
                             s_meas, self.network(), self._out)
