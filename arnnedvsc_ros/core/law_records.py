"""The named records of the DVSC / ARNNEDVSC law kernel (core/law_kernel.py):
:class:`LawParams` (gains and options), :class:`LawState` (the histories),
:class:`LawScratch` (a step's timelines and work arrays), :class:`Law` (all of them with the
network), and :class:`ControlOut` (a step's published values, one row per step) with its
helpers (zero, copy a row, the divergence check).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.plants.nominal_kernel import ModelParams
from arnnedvsc_ros.core.rnn_kernel import Network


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


class ControlOut(NamedTuple):
    """The published values, one row per step (the step kernels write row 0)."""

    u: np.ndarray  # (rows, n) the command, clipped
    u_eq: np.ndarray  # (rows, n) equivalent control (7) / (22)
    u_sw: np.ndarray  # (rows, n) switching control (9) / (23)
    s: np.ndarray  # (rows, n) S(k), measured
    y_pred: np.ndarray  # (rows, n) causal mode: Yhat(k+1)
    s_norm: np.ndarray  # (rows,) ||S(k'-d)||
    xi: np.ndarray  # (rows,) the switching gain
    sigma: np.ndarray  # (rows,) the learning blend
    learning: np.ndarray  # (rows,) 1.0 when the weights were updated
    saturated: np.ndarray  # (rows,) 1.0 when the clip acted
    w_norms: np.ndarray  # (rows, 4) ||W1||..||W4||


def control_out(rows: int, n: int) -> ControlOut:
    """A zero :class:`ControlOut` of ``rows`` steps."""
    vec, one = (lambda: np.zeros((rows, n))), (lambda: np.zeros(rows))
    return ControlOut(vec(), vec(), vec(), vec(), vec(), one(), one(), one(), one(), one(),
                      np.zeros((rows, 4)))


@njit
def control_out_like(trace: ControlOut) -> ControlOut:
    """A zero one-row :class:`ControlOut` of ``trace``'s widths."""
    n = trace.u.shape[1]
    return ControlOut(np.zeros((1, n)), np.zeros((1, n)), np.zeros((1, n)), np.zeros((1, n)),
                      np.zeros((1, n)), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1),
                      np.zeros(1), np.zeros((1, 4)))


def scratch(n: int, p: int, ny: int, d: int) -> LawScratch:
    """The work arrays of :func:`law_step` (rows of ``v`` of length 2n+1)."""
    return LawScratch(np.zeros((p + ny, n)), np.zeros((p + d, n)), np.zeros((p + 1, n)),
                      np.zeros((n, n)), np.zeros((n, n)), np.zeros((7, 2 * n + 1)))


@njit
def clear_out(out: ControlOut) -> None:
    """Row 0 of every field to 0."""
    out.u[0, :] = 0.0
    out.u_eq[0, :] = 0.0
    out.u_sw[0, :] = 0.0
    out.s[0, :] = 0.0
    out.y_pred[0, :] = 0.0
    out.s_norm[0] = 0.0
    out.xi[0] = 0.0
    out.sigma[0] = 0.0
    out.learning[0] = 0.0
    out.saturated[0] = 0.0
    out.w_norms[0, :] = 0.0


@njit
def store_out(out: ControlOut, trace: ControlOut, k: int) -> None:
    """Row 0 of ``out`` into row ``k`` of ``trace``."""
    trace.u[k] = out.u[0]
    trace.u_eq[k] = out.u_eq[0]
    trace.u_sw[k] = out.u_sw[0]
    trace.s[k] = out.s[0]
    trace.y_pred[k] = out.y_pred[0]
    trace.s_norm[k] = out.s_norm[0]
    trace.xi[k] = out.xi[0]
    trace.sigma[k] = out.sigma[0]
    trace.learning[k] = out.learning[0]
    trace.saturated[k] = out.saturated[0]
    trace.w_norms[k] = out.w_norms[0]


@njit
def _finite(a: np.ndarray) -> bool:
    for x in a.ravel():
        if not math.isfinite(x):
            return False
    return True


@njit
def out_finite(out: ControlOut) -> bool:
    """Whether every value of row 0 is finite (the law's divergence check)."""
    return (_finite(out.u[0]) and _finite(out.u_eq[0]) and _finite(out.u_sw[0])
            and _finite(out.s[0]) and _finite(out.y_pred[0]) and _finite(out.s_norm[:1])
            and _finite(out.xi[:1]) and _finite(out.sigma[:1]) and _finite(out.learning[:1])
            and _finite(out.saturated[:1]) and _finite(out.w_norms[0]))


def first_nonfinite_name(fields: Iterable[tuple[str, np.ndarray | float]]
                         ) -> tuple[str, float] | None:
    """The name (e.g. ``u_eq[1]``, ``xi``) and value of the first value of (name, value)
    pairs, e.g. a :class:`ControlOut`'s row, that is not finite, or None."""
    for name, values in fields:
        if np.ndim(values) == 0:
            if not math.isfinite(values):
                return name, float(values)
            continue
        for i, x in enumerate(values):
            if not math.isfinite(x):
                return f"{name}[{i}]", float(x)
    return None
