"""One step of the DVSC / ARNNEDVSC law (4)-(27), compiled: the one source of
:meth:`DVSC.step` (and so of ARNNEDVSC, the robot loop and the fast driver). The law and its
timing are documented in core/law/dvsc.py; this is its transcription over float64 arrays.

The step has three parts, so that a model the kernels do not know (any Python
``NominalModel``) can be evaluated by the caller between them: :func:`law_begin` (S(k) and
the histories), :func:`law_predict` (one prediction Yhat(k+j) from F1bar, F2bar at X(k+j)),
:func:`law_finish` (Q, U_eq, the network, U_sw, the clip). :func:`law_step` runs all three
with a compiled model (core/plants/nominal_kernel.py).

The kernels read named records: :class:`LawParams` (gains and options), :class:`LawState`
(the histories), :class:`~arnnedvsc_ros.core.network.rnn_kernel.Network` (ARNNEDVSC's network),
:class:`LawScratch` (the step's timelines and work arrays), gathered in one :class:`Law`;
they write a step's published values into row 0 of a
:class:`~arnnedvsc_ros.core.law.control_out.ControlOut`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.law.control_out import ControlOut, clear_out
from arnnedvsc_ros.core.law.switching_gain import s_star_of, sigma_of, switching_gain_of
from arnnedvsc_ros.core.network.rnn_kernel import (
    Network,
    offsets,
    rnn_forward,
    rnn_norms,
    rnn_psi,
    rnn_update,
)
from arnnedvsc_ros.core.plants.nominal_kernel import ModelParams, model_eval

SINGULAR = 1  # law_finish's status when T1 F2bar(X) has no inverse (else 0)


class LawParams(NamedTuple):
    """The law's gains and options (docs/equations.md sections 3 and 6)."""

    h: np.ndarray  # (d, n) the diagonals of H_j (4)
    t1: np.ndarray  # (n,) T1
    t2: np.ndarray  # (n,) T2
    d3: np.ndarray  # (n, n) the model's input-hold tap (robot.input_hold)
    x_scale: np.ndarray  # (2n+1,) the network input's scale (ones: the paper's raw x)
    alpha: float  # alpha, beta: the bounds on Delta1, Delta2; mu: in gamma (equations.md §3)
    mu: float
    beta: float
    c1: float  # c1, c2, c3: the gain xi = xi1 + c1 r f, f = 1 - c2 exp(-c3 ||S||) (15)
    c2: float
    c3: float
    literal: bool  # dvsc.gain_form literal
    u_max: float
    input_hold: float  # robot.input_hold lambda (0: the paper)
    surface_decay: float  # robot.surface_decay (1: the paper)
    switching_scale: float  # robot.switching_scale (1: the paper)
    arnn: bool  # ARNNEDVSC (the network's term, beta_tilde)
    beta_tilde: float
    ns1: float
    ns2: float
    bias: float
    scaled_input: bool  # x_scale applies
    innovation: bool  # robot.learning_law innovation: the law adds the estimate, no update
    preview: int  # p = k' - 1 - k
    ny: int  # the model's Y rows
    nu: int  # the model's U rows


class LawState(NamedTuple):
    """The law's histories, newest first."""

    y_hist: np.ndarray  # (ny, n) Y(k-1), ... before a step enters Y(k)
    u_hist: np.ndarray  # (nu + p + 1, n) the computed U, newest U(k+p-d) first
    s_hist: np.ndarray  # (d, n) S(k-1-j)
    e_prev: np.ndarray  # (n,) E(k-1)


class LawScratch(NamedTuple):
    """A step's work arrays, so that a step allocates nothing."""

    ys: np.ndarray  # (p + ny, n) the Y timeline, newest first
    ss: np.ndarray  # (p + d, n) the S timeline
    es: np.ndarray  # (p + 1, n) the E timeline
    f2: np.ndarray  # (n, n) F2bar
    a: np.ndarray  # (n, n) (T1 F2bar)^-1
    v: np.ndarray  # (7, 2n+1) vectors


class Law(NamedTuple):
    """Everything :func:`law_step` reads and steps in place."""

    params: LawParams
    model: ModelParams
    state: LawState
    net: Network
    scratch: LawScratch


def scratch(n: int, p: int, ny: int, d: int) -> LawScratch:
    """The work arrays of :func:`law_step` (rows of ``v`` of length 2n+1)."""
    return LawScratch(np.zeros((p + ny, n)), np.zeros((p + d, n)), np.zeros((p + 1, n)),
                      np.zeros((n, n)), np.zeros((n, n)), np.zeros((7, 2 * n + 1)))


@njit
def surface_into(hm: np.ndarray, t1: np.ndarray, t2: np.ndarray, sp: np.ndarray, o: int,
             e: np.ndarray, e_prev: np.ndarray, res: np.ndarray) -> None:
    """S = sum_j H_j S(k-j) + T1 E + T2 E(k-1) (4), S(k-1-j) = sp[o + j]."""
    for i in range(e.shape[0]):
        v = t1[i] * e[i] + t2[i] * e_prev[i]
        for j in range(hm.shape[0]):
            v += hm[j, i] * sp[o + j, i]
        res[i] = v


@njit
def _invert(a: np.ndarray) -> bool:
    """a <- a^-1 in place (closed form for 2x2 with a relative singularity test, else
    Gauss-Jordan with partial pivoting); False when a is singular."""
    n = a.shape[0]
    if n == 2:
        a00, a01, a10, a11 = a[0, 0], a[0, 1], a[1, 0], a[1, 1]
        det = a00 * a11 - a01 * a10
        scale = max(abs(a00), abs(a01), abs(a10), abs(a11))
        if not abs(det) > 1e-12 * scale * scale:
            return False
        a[0, 0], a[0, 1], a[1, 0], a[1, 1] = a11 / det, -a01 / det, -a10 / det, a00 / det
        return True
    inv = np.eye(n)
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(a[r, c]) > abs(a[piv, c]):
                piv = r
        if not abs(a[piv, c]) > 0.0:
            return False
        for j in range(n):
            a[c, j], a[piv, j] = a[piv, j], a[c, j]
            inv[c, j], inv[piv, j] = inv[piv, j], inv[c, j]
        pv = a[c, c]
        for j in range(n):
            a[c, j] /= pv
            inv[c, j] /= pv
        for r in range(n):
            if r != c:
                f = a[r, c]
                for j in range(n):
                    a[r, j] -= f * a[c, j]
                    inv[r, j] -= f * inv[c, j]
    a[:, :] = inv
    return True


@njit
def law_begin(lp: LawParams, st: LawState, scr: LawScratch, y: np.ndarray, yd: np.ndarray,
              s_meas: np.ndarray, e: np.ndarray) -> None:
    """S(k) from the measurement (4) into ``s_meas``; Y(k), S(k), E(k) into the histories and
    the timelines (``e`` is scratch)."""
    n = y.shape[0]
    p = lp.preview
    yh, sh, ep = st.y_hist, st.s_hist, st.e_prev
    ys, ss, es = scr.ys, scr.ss, scr.es
    for i in range(n):
        e[i] = yd[0, i] - y[i]
    surface_into(lp.h, lp.t1, lp.t2, sh, 0, e, ep, s_meas)
    shift_in(yh, y)
    shift_in(sh, s_meas)
    for i in range(n):
        ep[i] = e[i]
        es[p, i] = e[i]
        for j in range(yh.shape[0]):
            ys[p + j, i] = yh[j, i]
        for j in range(sh.shape[0]):
            ss[p + j, i] = sh[j, i]


@njit
def shift_in(hist: np.ndarray, row: np.ndarray) -> None:
    """A newest-first history: every row one older, ``row`` the newest."""
    for j in range(hist.shape[0] - 1, 0, -1):
        for i in range(hist.shape[1]):
            hist[j, i] = hist[j - 1, i]
    for i in range(hist.shape[1]):
        hist[0, i] = row[i]


@njit
def law_predict(lp: LawParams, j: int, f1: np.ndarray, f2: np.ndarray, st: LawState,
                yd: np.ndarray, scr: LawScratch, res: np.ndarray, dy: np.ndarray,
                learned: bool) -> None:
    """Yhat(k+j) = F1bar(X(k+j)) + F2bar U(k+j-d) (+ ``dy``, the model's learned part for
    k+j, when ``learned``), then E(k+j), S(k+j) (causal mode); the caller
    evaluated the model at X(k+j) = (ys[top:top+ny], u_hist[top:top+nu]), top = p-j+1."""
    n = f1.shape[0]
    ys, ss, es = scr.ys, scr.ss, scr.es
    top = lp.preview - j + 1
    ua = st.u_hist[lp.preview - j]  # U(k+j-d)
    for i in range(n):
        acc = 0.0
        for c in range(n):
            acc += f2[i, c] * ua[c]
        ys[top - 1, i] = f1[i] + acc
        if learned:
            ys[top - 1, i] += dy[i]
        es[top - 1, i] = yd[j, i] - ys[top - 1, i]
    surface_into(lp.h, lp.t1, lp.t2, ss, top, es[top - 1], es[top], res)
    for i in range(n):
        ss[top - 1, i] = res[i]


@njit
def surface_target(lp: LawParams, f1: np.ndarray, f2: np.ndarray, st: LawState,
                   yd: np.ndarray, scr: LawScratch, s_ref: np.ndarray, e: np.ndarray,
                   q: np.ndarray, a: np.ndarray) -> None:
    """Q(k') (6) into ``q`` and T1 F2bar into ``a``, with ``s_ref`` = S(k'-d):

        Q = sum_j H_j S(k'-j) - S(k'-d) + T1 [Y_d(k') - F1bar(X)] + T2 E(k'-1)

    and the robot's two options: ``surface_decay`` lambda_s aims U_eq at
    S(k') = lambda_s S(k'-d) (Q += (1 - lambda_s) S(k'-d)); ``input_hold`` lambda solves
    with F2bar + lambda D3 (Q += lambda T1 D3 U(k'-d-1))."""
    n = f1.shape[0]
    d = lp.h.shape[0]
    ss = scr.ss
    for i in range(n):
        s_ref[i] = ss[d - 1, i]
        e[i] = yd[lp.preview + 1, i] - f1[i]
    surface_into(lp.h, lp.t1, lp.t2, ss, 0, e, scr.es[0], q)
    c = 1.0 - lp.surface_decay
    for i in range(n):
        q[i] -= s_ref[i]
        if c != 0.0:
            q[i] += c * s_ref[i]
        for j in range(n):
            a[i, j] = f2[i, j]
    lam = lp.input_hold
    if lam != 0.0:
        for i in range(n):
            du = 0.0
            for c in range(n):
                a[i, c] = a[i, c] + lam * lp.d3[i, c]
                du += lp.d3[i, c] * st.u_hist[0, c]
            q[i] += lam * lp.t1[i] * du
    for i in range(n):
        for c in range(n):
            a[i, c] = lp.t1[i] * a[i, c]


@njit
def network_term(lp: LawParams, net: Network, scr: LawScratch, u_prev: np.ndarray,
                 s_ref: np.ndarray, s_norm: float, psi: np.ndarray, x: np.ndarray,
                 q: np.ndarray, out: ControlOut) -> float:
    """ARNNEDVSC's part of U_eq (22): Q += sigma (Delta2_hat + Psi), the learning step
    (17)-(21) while sigma > 0 (the estimate alone under the innovation law, whose learning
    the robot loop does), the recurrence; returns sigma. x(k') = [Y(k'-1); U(k'-d-1); b]."""
    n = s_ref.shape[0]
    for i in range(n):
        x[i], x[n + i] = scr.ys[0, i], u_prev[i]
    x[2 * n] = lp.bias
    if lp.scaled_input:
        for i in range(2 * n + 1):
            x[i] = x[i] * lp.x_scale[i]
    lst = net.step
    rnn_forward(net.w1, net.w2, net.w3, net.phi_prev, net.rates.rho, x, s_ref, lst)
    sigma = sigma_of(s_norm, lp.ns1, lp.ns2)
    m = net.w1.shape[0]
    od = offsets(m, n)[1]
    if sigma > 0.0:
        if lp.innovation:
            for i in range(n):
                q[i] += sigma * lst[od + i]
        else:
            rnn_psi(net.w1, net.w4, net.rates, lst, s_ref, s_norm, psi)
            for i in range(n):
                q[i] += sigma * (lst[od + i] + psi[i])
            rnn_update(net.w1, net.w2, net.w3, net.w4, net.rates, lst, s_ref, s_norm)
    for i in range(m):  # the recurrence advances, learning or not
        net.phi_prev[i] = lst[i]
    rnn_norms(net.w1, net.w2, net.w3, net.w4, out.w_norms[0], 0)
    return sigma


@njit
def switching_coefficient(lp: LawParams, s_norm: float, beta: float) -> tuple[float, float]:
    """(xi, c): the gain xi (15) and c = xi beta / ((1 - alpha^2) ||S(k-d)||), so that
    U_sw = c (T1 F2bar)^-1 S(k-d) (9); both 0 inside S* (14)."""
    alpha = lp.alpha
    if not s_norm > s_star_of(alpha, lp.mu, beta):
        return 0.0, 0.0
    xi = switching_gain_of(s_norm, alpha, lp.mu, beta, lp.c1, lp.c2, lp.c3, lp.literal)
    return xi, xi * beta / ((1.0 - alpha * alpha) * s_norm)


@njit
def law_finish(lp: LawParams, f1: np.ndarray, f2: np.ndarray, st: LawState, yd: np.ndarray,
               scr: LawScratch, s_meas: np.ndarray, net: Network, out: ControlOut) -> int:
    """Q (6), U_eq (7)/(22), U_sw (9)/(23) and the clip, from F1bar, F2bar at
    X(k') = (ys[:ny], u_hist[:nu]); U(k+p+1-d) enters ``u_hist``. Returns 0, or SINGULAR."""
    n = f1.shape[0]
    p = lp.preview
    uh, a, v = st.u_hist, scr.a, scr.v
    clear_out(out)
    s_ref, q, e, x = v[0, :n], v[1, :n], v[2, :n], v[3, :2 * n + 1]
    surface_target(lp, f1, f2, st, yd, scr, s_ref, e, q, a)
    if not _invert(a):  # (T1 F2bar)^-1
        return SINGULAR
    s_norm = 0.0
    for i in range(n):
        s_norm += s_ref[i] * s_ref[i]
    s_norm = math.hypot(s_ref[0], s_ref[1]) if n == 2 else math.sqrt(s_norm)
    beta = lp.beta_tilde if lp.arnn else lp.beta
    sigma = 0.0
    if lp.arnn:
        sigma = network_term(lp, net, scr, uh[0], s_ref, s_norm, e, x, q, out)
    xi, c = switching_coefficient(lp, s_norm, beta)
    saturated = False
    for j in range(uh.shape[0] - 1, 0, -1):  # U(k+p+1-d) becomes the newest
        for i in range(n):
            uh[j, i] = uh[j - 1, i]
    for i in range(n):
        ueq = 0.0  # (T1 F2bar)^-1 Q (7)
        usw = 0.0  # c (T1 F2bar)^-1 S(k-d) (9)
        for k in range(n):
            ueq += a[i, k] * q[k]
            usw += a[i, k] * s_ref[k]
        usw = usw * c
        if lp.switching_scale != 1.0:
            usw = lp.switching_scale * usw
        raw = ueq + usw
        u = min(max(raw, -lp.u_max), lp.u_max)
        saturated = saturated or u != raw
        uh[0, i] = u
        out.u[0, i], out.u_eq[0, i], out.u_sw[0, i] = u, ueq, usw
        out.s[0, i] = s_meas[i]
        if p > 0:
            out.y_pred[0, i] = scr.ys[p - 1, i]
    out.s_norm[0], out.xi[0], out.sigma[0] = s_norm, xi, sigma
    out.learning[0] = 1.0 if sigma > 0.0 else 0.0
    out.saturated[0] = 1.0 if saturated else 0.0
    return 0


@njit
def law_step(law: Law, y: np.ndarray, yd: np.ndarray, out: ControlOut) -> int:
    """The whole step with the compiled model: ``y`` = Y(k), ``yd[i]`` = Y_d(k+i)."""
    return law_step_learned(law, y, yd, out, law.scratch.ys, False)


@njit
def law_step_learned(law: Law, y: np.ndarray, yd: np.ndarray, out: ControlOut,
                     dy: np.ndarray, learned: bool) -> int:
    """:func:`law_step` whose preview Yhat(k+j), j = 1..p, adds ``dy[j-1]`` (the learned
    model's part for k+j) when ``learned``, so that the law predicts the model it steers."""
    lp, st, scr = law.params, law.state, law.scratch
    p, ny, nu = lp.preview, lp.ny, lp.nu
    ys, uh, f2, v = scr.ys, st.u_hist, scr.f2, scr.v
    n = y.shape[0]
    s_meas, f1, res = v[4, :n], v[5, :n], v[6, :n]
    law_begin(lp, st, scr, y, yd, s_meas, res)
    for j in range(1, p + 1):
        top = p - j + 1
        model_eval(law.model, ys[top:top + ny], uh[top:top + nu], f1, f2)
        law_predict(lp, j, f1, f2, st, yd, scr, res, dy[j - 1], learned)
    model_eval(law.model, ys[0:ny], uh[0:nu], f1, f2)
    return law_finish(lp, f1, f2, st, yd, scr, s_meas, law.net, out)
