"""One step of the DVSC / ARNNEDVSC law (4)-(27), compiled: the one source of
:meth:`DVSC.step` (and so of ARNNEDVSC, the robot loop and the fast driver). The law and its
timing are documented in core/dvsc.py; this is its transcription over float64 arrays.

The step has three parts, so that a model the kernels do not know (any Python
``NominalModel``) can be evaluated by the caller between them: :func:`law_begin` (S(k) and
the histories), :func:`law_predict` (one prediction Yhat(k+j) from F1bar, F2bar at X(k+j)),
:func:`law_finish` (Q, U_eq, the network, U_sw, the clip). :func:`law_step` runs all three
with a compiled model (core/plants/nominal_kernel.py).

Arguments: ``lp`` the scalar gains and options (indices below), ``hm`` (d, n) the diagonals of
H_j, ``t1``, ``t2`` (n,), ``d3`` (n, n) the input-hold tap, ``xs`` (2n+1,) the network input
scale. State: the newest-first histories ``yh`` (ny, n) of Y, ``uh`` (nu + p + 1, n) of the
computed U, ``sh`` (d, n) of S, ``ep`` = E(k-1); the step's timelines ``ys`` (p + ny, n),
``ss`` (p + d, n), ``es`` (p + 1, n), newest first. ``out`` receives the published values
(indices below); :func:`law_finish` returns 0, or SINGULAR when T1 F2bar(X) has no inverse.
"""

from __future__ import annotations

import math

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.plants.nominal_kernel import ModelParams, model_eval
from arnnedvsc_ros.core.rnn_kernel import offsets, rnn_forward, rnn_norms, rnn_psi, rnn_update

# lp indices
(ALPHA, MU, BETA, C1, C2, C3, LITERAL, U_MAX, INPUT_HOLD, SURFACE_DECAY, SWITCHING_SCALE,
 IS_ARNN, BETA_TILDE, NS1, NS2, BIAS, HAS_X_SCALE, INNOVATION, PREVIEW) = range(19)
LAW_SIZE = 19
# out indices, for n outputs: u, u_eq, u_sw, s, y_pred (n each), then the scalars, w_norms
(U, U_EQ, U_SW, S, Y_PRED) = range(5)
(S_NORM, XI, SIGMA, LEARNING, SATURATED, W_NORMS) = range(6)
SINGULAR = 1


def out_size(n: int) -> int:
    return 5 * n + 9


def out_names(n: int) -> tuple[str, ...]:
    """The name of every slot of ``out`` (5n + 9 of them), e.g. ``u_eq[1]``, ``xi``."""
    vec = [f"{name}[{i}]" for name in ("u", "u_eq", "u_sw", "s", "y_pred") for i in range(n)]
    return (*vec, "s_norm", "xi", "sigma", "learning", "saturated",
            *(f"w_norms[{j}]" for j in range(4)))


@njit
def first_nonfinite(out: np.ndarray) -> int:
    """The index of the first slot of ``out`` that is not finite, or -1 (the law's
    divergence check: every value it publishes)."""
    for i in range(out.shape[0]):
        if not math.isfinite(out[i]):
            return i
    return -1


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
def s_star_of(alpha: float, mu: float, beta: float) -> float:
    """S* of (14)."""
    gamma = 1.0 - mu * (1.0 + alpha) ** 2 / (1.0 - alpha) ** 2
    return 2.0 * (1.0 + alpha) * beta / ((1.0 - alpha) * gamma)


@njit
def g_coefficients_of(s_norm: float, alpha: float, mu: float, beta: float
                      ) -> tuple[float, float]:
    """g1, g2 of Theorem 1 (12)-(13) (core/dvsc.py ``g_coefficients``)."""
    om = 1.0 - alpha
    g1 = om * om * s_norm / ((1.0 + alpha) * beta) - om
    g2 = om * om * (beta * beta + mu * s_norm * s_norm) / (beta * beta)
    return g1, g2


@njit
def sigma_of(s_norm: float, ns1: float, ns2: float) -> float:
    """The learning blend sigma(||S||) (core/arnnedvsc.py ``sigma_blend``)."""
    if s_norm < ns2:
        return 1.0
    if s_norm > ns1:
        return 0.0
    return (ns1 - s_norm) / (ns1 - ns2)


@njit
def switching_gain_of(s_norm: float, alpha: float, mu: float, beta: float, c1: float,
                      c2: float, c3: float, literal: bool) -> float:
    """xi of (15), 0 when g1^2 - g2 <= 0 (core/dvsc.py ``switching_gain``)."""
    g1, g2 = g_coefficients_of(s_norm, alpha, mu, beta)
    disc = g1 * g1 - g2
    if disc <= 0.0:
        return 0.0
    r = math.sqrt(disc)
    f = 1.0 - c2 * math.exp(-c3 * s_norm)
    base = g1 if literal else g1 - r
    return base + c1 * r * f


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
def law_begin(hm: np.ndarray, t1: np.ndarray, t2: np.ndarray, p: int, yh: np.ndarray,
              sh: np.ndarray, ep: np.ndarray, y: np.ndarray, yd: np.ndarray, ys: np.ndarray,
              ss: np.ndarray, es: np.ndarray, s_meas: np.ndarray, e: np.ndarray) -> None:
    """S(k) from the measurement (4) into ``s_meas``; Y(k), S(k), E(k) into the histories and
    the timelines (``e`` is scratch)."""
    n = y.shape[0]
    for i in range(n):
        e[i] = yd[0, i] - y[i]
    surface_into(hm, t1, t2, sh, 0, e, ep, s_meas)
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
def law_predict(hm: np.ndarray, t1: np.ndarray, t2: np.ndarray, p: int, j: int,
                f1: np.ndarray, f2: np.ndarray, uh: np.ndarray, yd: np.ndarray,
                ys: np.ndarray, ss: np.ndarray, es: np.ndarray, res: np.ndarray) -> None:
    """Yhat(k+j) = F1bar(X(k+j)) + F2bar U(k+j-d), then E(k+j), S(k+j) (causal mode); the
    caller evaluated the model at X(k+j) = (ys[top:top+ny], uh[top:top+nu]), top = p-j+1."""
    n = f1.shape[0]
    top = p - j + 1
    ua = uh[p - j]  # U(k+j-d)
    for i in range(n):
        acc = 0.0
        for c in range(n):
            acc += f2[i, c] * ua[c]
        ys[top - 1, i] = f1[i] + acc
        es[top - 1, i] = yd[j, i] - ys[top - 1, i]
    surface_into(hm, t1, t2, ss, top, es[top - 1], es[top], res)
    for i in range(n):
        ss[top - 1, i] = res[i]


@njit
def law_finish(lp: np.ndarray, hm: np.ndarray, t1: np.ndarray, t2: np.ndarray, d3: np.ndarray,
               xs: np.ndarray, f1: np.ndarray, f2: np.ndarray, uh: np.ndarray,
               yd: np.ndarray, ys: np.ndarray, ss: np.ndarray, es: np.ndarray,
               s_meas: np.ndarray, out: np.ndarray, W1: np.ndarray, W2: np.ndarray,
               W3: np.ndarray, W4: np.ndarray, phi_prev: np.ndarray, rp: np.ndarray,
               lst: np.ndarray, a: np.ndarray, v: np.ndarray) -> int:
    """Q (6), U_eq (7)/(22) with the network's sigma (Delta2_hat + Psi), U_sw (9)/(23) and the
    clip, from F1bar, F2bar at X(k') = (ys[:ny], uh[:nu]); U(k+p+1-d) enters ``uh``. ``a``
    (n, n) and the rows of ``v`` (>= 4, >= 2n+1) are scratch."""
    n = f1.shape[0]
    d = hm.shape[0]
    p = int(lp[PREVIEW])
    out[:] = 0.0
    s_ref, q, e, x = v[0, :n], v[1, :n], v[2, :n], v[3, :2 * n + 1]
    for i in range(n):
        s_ref[i] = ss[d - 1, i]  # S(k'-d)
        e[i] = yd[p + 1, i] - f1[i]
    surface_into(hm, t1, t2, ss, 0, e, es[0], q)
    c = 1.0 - lp[SURFACE_DECAY]
    for i in range(n):
        q[i] -= s_ref[i]
        if c != 0.0:
            q[i] += c * s_ref[i]
        for j in range(n):
            a[i, j] = f2[i, j]
    lam = lp[INPUT_HOLD]
    if lam != 0.0:
        for i in range(n):
            du = 0.0
            for c in range(n):
                a[i, c] = a[i, c] + lam * d3[i, c]
                du += d3[i, c] * uh[0, c]
            q[i] += lam * t1[i] * du
    for i in range(n):
        for c in range(n):
            a[i, c] = t1[i] * a[i, c]
    if not _invert(a):  # (T1 F2bar)^-1
        return SINGULAR
    s_norm = 0.0
    for i in range(n):
        s_norm += s_ref[i] * s_ref[i]
    s_norm = math.hypot(s_ref[0], s_ref[1]) if n == 2 else math.sqrt(s_norm)
    is_arnn = lp[IS_ARNN] != 0.0
    beta = lp[BETA_TILDE] if is_arnn else lp[BETA]
    sigma = 0.0
    learning = False
    if is_arnn:
        # sigma (Delta2_hat + Psi) of (22); x(k') = [Y(k'-1); U(k'-d-1); b]
        for i in range(n):
            x[i], x[n + i] = ys[0, i], uh[0, i]
        x[2 * n] = lp[BIAS]
        if lp[HAS_X_SCALE] != 0.0:
            for i in range(2 * n + 1):
                x[i] = x[i] * xs[i]
        rnn_forward(W1, W2, W3, phi_prev, rp[9], x, s_ref, lst)
        sigma = sigma_of(s_norm, lp[NS1], lp[NS2])
        learning = sigma > 0.0
        m = W1.shape[0]
        od = offsets(m, n)[1]
        if learning:
            if lp[INNOVATION] != 0.0:  # the estimate alone: the robot loop does the learning
                for i in range(n):
                    q[i] += sigma * lst[od + i]
            else:
                psi = e  # (free again)
                rnn_psi(W1, W4, rp, lst, s_ref, s_norm, psi)
                for i in range(n):
                    q[i] += sigma * (lst[od + i] + psi[i])
                rnn_update(W1, W2, W3, W4, rp, lst, s_ref, s_norm)
        for i in range(m):  # the recurrence advances, learning or not
            phi_prev[i] = lst[i]
        rnn_norms(W1, W2, W3, W4, out, 5 * n + W_NORMS)
    alpha = lp[ALPHA]
    xi = 0.0
    c = 0.0
    if s_norm > s_star_of(alpha, lp[MU], beta):
        xi = switching_gain_of(s_norm, alpha, lp[MU], beta, lp[C1], lp[C2], lp[C3],
                               lp[LITERAL] != 0.0)
        c = xi * beta / ((1.0 - alpha * alpha) * s_norm)
    umax = lp[U_MAX]
    saturated = False
    for j in range(uh.shape[0] - 1, 0, -1):
        for i in range(n):
            uh[j, i] = uh[j - 1, i]
    for i in range(n):
        ueq = 0.0
        usw = 0.0
        for k in range(n):
            ueq += a[i, k] * q[k]
            usw += a[i, k] * s_ref[k]
        # U_sw = xi beta (T1 F2bar)^-1 S(k-d) / ((1 - a^2) ||S(k-d)||) outside S* (9)
        usw = usw * c
        if lp[SWITCHING_SCALE] != 1.0:
            usw = lp[SWITCHING_SCALE] * usw
        raw = ueq + usw
        u = min(max(raw, -umax), umax)
        saturated = saturated or u != raw
        uh[0, i] = u
        out[U * n + i], out[U_EQ * n + i], out[U_SW * n + i] = u, ueq, usw
        out[S * n + i] = s_meas[i]
        if p > 0:
            out[Y_PRED * n + i] = ys[p - 1, i]
    o = 5 * n
    out[o + S_NORM], out[o + XI], out[o + SIGMA] = s_norm, xi, sigma
    out[o + LEARNING] = 1.0 if learning else 0.0
    out[o + SATURATED] = 1.0 if saturated else 0.0
    return 0


@njit
def law_step(lp: np.ndarray, hm: np.ndarray, t1: np.ndarray, t2: np.ndarray, d3: np.ndarray,
             xs: np.ndarray, model: ModelParams, yh: np.ndarray, uh: np.ndarray,
             sh: np.ndarray, ep: np.ndarray, y: np.ndarray, yd: np.ndarray, out: np.ndarray,
             W1: np.ndarray, W2: np.ndarray, W3: np.ndarray, W4: np.ndarray,
             phi_prev: np.ndarray, rp: np.ndarray, lst: np.ndarray, scr: tuple, ny: int,
             nu: int) -> int:
    """The whole step with the compiled ``model``: ``y`` = Y(k), ``yd[i]`` = Y_d(k+i);
    ``scr`` is :func:`scratch`."""
    p = int(lp[PREVIEW])
    ys, ss, es, f2, a, v = scr
    n = y.shape[0]
    s_meas, f1, res = v[4, :n], v[5, :n], v[6, :n]
    law_begin(hm, t1, t2, p, yh, sh, ep, y, yd, ys, ss, es, s_meas, res)
    for j in range(1, p + 1):
        top = p - j + 1
        model_eval(model, ys[top:top + ny], uh[top:top + nu], f1, f2)
        law_predict(hm, t1, t2, p, j, f1, f2, uh, yd, ys, ss, es, res)
    model_eval(model, ys[0:ny], uh[0:nu], f1, f2)
    return law_finish(lp, hm, t1, t2, d3, xs, f1, f2, uh, yd, ys, ss, es, s_meas, out, W1, W2,
                      W3, W4, phi_prev, rp, lst, a, v)


def scratch(n: int, p: int, ny: int, d: int) -> tuple:
    """The work arrays of :func:`law_step`: the timelines ys, ss, es, F2bar, (T1 F2bar)^-1 and
    seven vectors (rows of length 2n+1), so that a step allocates nothing."""
    return (np.zeros((p + ny, n)), np.zeros((p + d, n)), np.zeros((p + 1, n)),
            np.zeros((n, n)), np.zeros((n, n)), np.zeros((7, 2 * n + 1)))
