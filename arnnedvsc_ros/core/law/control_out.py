"""The published values of a controller step, as the step kernels write them (the law,
core/law/law_kernel.py; the PI, core/loops/pi_kernel.py; the robot loop around the law) and the fast
driver collects them: one row per step, row 0 for a single step."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit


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
