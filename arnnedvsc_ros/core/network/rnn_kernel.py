"""The recurrent network's step (16)-(21) and the robot preset's innovation law, compiled:
the one source of :class:`~arnnedvsc_ros.core.network.rnn.RNN` and of the law kernel. The equations
are documented on the RNN methods of the same names.

``rp`` is the :class:`RnnRates`. A step's terms live in one buffer
``lst`` (:func:`step_size`): phi, phi_prev, dphi, zeta, v, w2x, w3p (m each), x (2n+1),
delta_hat (n), ||phi_prev||^2 (1). ``s`` is S(k-d) (n,).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit


class RnnRates(NamedTuple):
    """The learning laws' constants (17)-(21) and the network's shape constants."""

    gamma: np.ndarray  # (4,) gamma1..4
    eta: np.ndarray  # (4,) eta1..4
    kappa: float
    rho: float  # phi_i(s) = tanh(rho s) (18)
    w3_bound: float  # ||W3||_F's projection bound

# block offsets in a step buffer, in units of m (then x, delta_hat, pp2 after 7 m)
PHI, PHI_PREV, DPHI, ZETA, VV, W2X, W3P = range(7)


class Network(NamedTuple):
    """The network's arrays as the law kernel reads them (core/law/law_kernel.py)."""

    w1: np.ndarray  # (m, n)
    w2: np.ndarray  # (2n+1, m)
    w3: np.ndarray  # (m, m)
    w4: np.ndarray  # (2,)
    phi_prev: np.ndarray  # (m,) Phi_hat(k-1)
    rates: RnnRates
    step: np.ndarray  # lst, the step buffer (step_size(m, n),)


def step_size(m: int, n: int) -> int:
    """Length of a step buffer for m neurons and n outputs."""
    return 7 * m + 3 * n + 2


@njit
def offsets(m: int, n: int) -> tuple[int, int, int]:
    """(x, delta_hat, pp2) offsets in a step buffer."""
    return 7 * m, 7 * m + 2 * n + 1, 7 * m + 3 * n + 1


@njit
def rnn_forward(W1: np.ndarray, W2: np.ndarray, W3: np.ndarray, phi_prev: np.ndarray,
                rho: float, x: np.ndarray, s: np.ndarray, lst: np.ndarray) -> None:
    """Phi_hat(k), Phi_hat', zeta, v = Phi' W1 S, Delta2_hat for input x and S(k-d) into
    ``lst``."""
    m, n = W1.shape
    nx = x.shape[0]
    ox, od, op = offsets(m, n)
    pp2 = 0.0
    for i in range(m):
        w2x = 0.0
        for j in range(nx):
            w2x += x[j] * W2[j, i]
        w3p = 0.0
        for j in range(m):
            w3p += phi_prev[j] * W3[j, i]
        a = w2x + w3p
        if rho == 1.0:  # the default rho: skip two multiplications by 1 (exact)
            phi = math.tanh(a)
            dphi = 1.0 - phi * phi
        else:
            phi = math.tanh(rho * a)
            dphi = rho * (1.0 - phi * phi)
        lst[PHI * m + i] = phi
        lst[PHI_PREV * m + i] = phi_prev[i]
        lst[DPHI * m + i] = dphi
        lst[ZETA * m + i] = phi - dphi * (a + w3p)  # a + W3^T Phi(k-1) = W2^T x + 2 W3^T Phi
        ws = 0.0
        for c in range(n):
            ws += W1[i, c] * s[c]
        lst[VV * m + i] = dphi * ws
        lst[W2X * m + i] = w2x
        lst[W3P * m + i] = w3p
        pp2 += phi_prev[i] * phi_prev[i]
    for j in range(nx):
        lst[ox + j] = x[j]
    for c in range(n):
        dc = 0.0
        for i in range(m):
            dc += lst[i] * W1[i, c]
        lst[od + c] = dc
    lst[op] = pp2


@njit
def rnn_psi(W1: np.ndarray, W4: np.ndarray, rp: RnnRates, lst: np.ndarray, s: np.ndarray,
            s_norm: float, psi: np.ndarray) -> None:
    """Psi(k) of (27) for the step in ``lst``, into ``psi`` (n,)."""
    m, n = W1.shape
    ox, _, op = offsets(m, n)
    g1, g2, g3, g4 = rp.gamma[0], rp.gamma[1], rp.gamma[2], rp.gamma[3]
    e1, e2, e3, e4 = rp.eta[0], rp.eta[1], rp.eta[2], rp.eta[3]
    xx = 0.0
    for j in range(2 * n + 1):
        xx += lst[ox + j] * lst[ox + j]
    pp2 = lst[op]
    c_v = (g2 / 4.0) * xx + g3 * pp2
    zz = 0.0
    psi[:] = 0.0
    for i in range(m):
        zeta = lst[ZETA * m + i]
        zz += zeta * zeta
        inner = c_v * lst[VV * m + i] - (e2 * lst[W2X * m + i] + (2.0 * e3) * lst[W3P * m + i])
        r = lst[DPHI * m + i] * inner - e1 * zeta
        for c in range(n):
            psi[c] += r * W1[i, c]
    gamma2 = math.sqrt(pp2)
    c_s = (g1 / 4.0) * zz + (g4 / 4.0) * (1.0 + gamma2 * gamma2)
    if s_norm > 1e-12:
        c_s += (1.0 - e4) * (W4[0] + W4[1] * gamma2) / s_norm
    for c in range(n):
        psi[c] += c_s * s[c]


@njit
def sq_norm(w: np.ndarray) -> float:
    """||w||_F^2 (no temporaries)."""
    acc = 0.0
    for x in w.flat:
        acc += x * x
    return acc


@njit
def _clamp_w3(W3: np.ndarray) -> None:
    """||W3||_F <= 0.99 sqrt(m) (the radial clamp after the projected law)."""
    m = W3.shape[0]
    limit = 0.99 * math.sqrt(m)
    n3 = math.sqrt(sq_norm(W3))
    if n3 > limit:
        W3 *= limit / n3


@njit
def rnn_update(W1: np.ndarray, W2: np.ndarray, W3: np.ndarray, W4: np.ndarray, rp: RnnRates,
               lst: np.ndarray, s: np.ndarray, s_norm: float) -> None:
    """The paper's laws (19)-(21) with the projection (20), in place."""
    m, n = W1.shape
    ox, _, op = offsets(m, n)
    g1, g2, g3, g4 = rp.gamma[0], rp.gamma[1], rp.gamma[2], rp.gamma[3]
    e1, e2, e3, e4 = rp.eta[0], rp.eta[1], rp.eta[2], rp.eta[3]
    kappa, bound = rp.kappa, rp.w3_bound
    for i in range(m):
        z = (g1 / 2.0) * lst[ZETA * m + i]
        for c in range(n):
            W1[i, c] = W1[i, c] * (1.0 - e1) + z * s[c]
    for j in range(2 * n + 1):
        c = (g2 / 2.0) * lst[ox + j]
        for i in range(m):
            W2[j, i] = W2[j, i] * (1.0 - e2) + c * lst[VV * m + i]
    n3sq = sq_norm(W3)
    pr = 0.0
    if n3sq >= bound * bound:
        t = 0.0  # tr{(L3 - eta3 W3)^T W3}, L3 = gamma3 Phi(k-1) v^T
        for j in range(m):
            c = g3 * lst[PHI_PREV * m + j]
            for i in range(m):
                t += c * lst[VV * m + i] * W3[j, i]
        t -= e3 * n3sq
        if t > 0.0:
            pr = t / (kappa + n3sq)
    for j in range(m):
        c = g3 * lst[PHI_PREV * m + j]
        for i in range(m):
            W3[j, i] = W3[j, i] * (1.0 - e3 - pr) + c * lst[VV * m + i]
    _clamp_w3(W3)
    c4 = (g4 / 2.0) * s_norm  # Lambda4 = c4 Gamma
    w41, w42 = W4[0], W4[1]
    W4[0] = (1.0 - e4) * w41 + c4
    W4[1] = (1.0 - e4) * w42 + c4 * math.sqrt(lst[op])


@njit
def rnn_update_innovation(W1: np.ndarray, W2: np.ndarray, W3: np.ndarray, rp: RnnRates,
                          lst: np.ndarray, err: np.ndarray) -> None:
    """One normalised gradient step moving Delta2_hat of the step ``lst`` by ``err``."""
    m, n = W1.shape
    ox = offsets(m, n)[0]
    g1, g2, g3 = rp.gamma[0], rp.gamma[1], rp.gamma[2]
    e1, e2, e3 = rp.eta[0], rp.eta[1], rp.eta[2]
    pp = 0.0
    for i in range(m):
        pp += lst[i] * lst[i]
    xx = 0.0
    for j in range(2 * n + 1):
        xx += lst[ox + j] * lst[ox + j]
    g = 1.0 / (1.0 + pp + xx)
    b = np.empty(m)
    for i in range(m):  # b = Phi' W1 err, with W1 before its update
        we = 0.0
        for c in range(n):
            we += W1[i, c] * err[c]
        b[i] = lst[DPHI * m + i] * we
    for i in range(m):
        cg = (g1 * g) * lst[i]
        for c in range(n):
            W1[i, c] = W1[i, c] * (1.0 - e1) + cg * err[c]
    for j in range(2 * n + 1):
        c = (g2 * g) * lst[ox + j]
        for i in range(m):
            W2[j, i] = W2[j, i] * (1.0 - e2) + c * b[i]
    for j in range(m):
        c = (g3 * g) * lst[PHI_PREV * m + j]
        for i in range(m):
            W3[j, i] = W3[j, i] * (1.0 - e3) + c * b[i]
    _clamp_w3(W3)


@njit
def rnn_norms(W1: np.ndarray, W2: np.ndarray, W3: np.ndarray, W4: np.ndarray,
              out: np.ndarray, o: int) -> None:
    """Frobenius norms ||W1||..||W4|| into out[o:o+4]."""
    out[o] = math.sqrt(sq_norm(W1))
    out[o + 1] = math.sqrt(sq_norm(W2))
    out[o + 2] = math.sqrt(sq_norm(W3))
    out[o + 3] = math.sqrt(sq_norm(W4))
