"""The controllers' nominal models F1bar, F2bar, compiled: the one source of
:meth:`DMRNominal.evaluate`, :meth:`Example1Nominal.evaluate` and of the law kernel's
predictions (core/law_kernel.py), which picks the model by an integer.

``mc`` holds a model's constants: for the DMR (42)-(44) the c/d coefficients (12), the
residual matrix K (4, zeros for the truncated form), the scaled slip laws of the force and
torque (9 each) and F2bar (4) (:func:`dmr_constants`); Example 1 has none.
"""

from __future__ import annotations

import math

import numpy as np

from arnnedvsc_ros.core.jit import njit

MODEL_DMR = 0
MODEL_EXAMPLE1 = 1


def dmr_constants(c: tuple, K: tuple, fk: tuple, tk: tuple, F2: np.ndarray) -> np.ndarray:
    """``mc`` of the DMR model as one float64 array (see the module docstring)."""
    return np.array([*c, *K, *fk, *tk, *np.asarray(F2, float).ravel()], dtype=np.float64)


@njit
def slip_law(x: float, k: np.ndarray, o: int) -> float:
    """``scale * nominal_friction(x, law)`` (40) with the constants ``k[o:o+9]`` of
    ``dmr_nominal._scaled_slip`` (a straight line through 0 inside a friction band)."""
    if x >= k[o + 6]:
        if x > 0.0:
            return k[o] + k[o + 1] * math.exp(-x * k[o + 5]) + k[o + 4] * x
    elif x <= -k[o + 6]:
        if x < 0.0:
            return k[o + 2] + k[o + 3] * math.exp(x * k[o + 5]) + k[o + 4] * x
    else:  # inside the band (only when band > 0)
        return (k[o + 7] if x > 0.0 else k[o + 8]) * x
    return 0.0


@njit
def dmr_model(mc: np.ndarray, yp: np.ndarray, up: np.ndarray, f1: np.ndarray,
              f2: np.ndarray) -> None:
    """F1bar(X), F2bar of (42) into ``f1`` (2,), ``f2`` (2, 2); ``yp`` rows Y(k-1..k-3),
    ``up`` row 0 U(k-3)."""
    v1, w1, v2, w2, v3, w3 = yp[0, 0], yp[0, 1], yp[1, 0], yp[1, 1], yp[2, 0], yp[2, 1]
    ul, ur = up[0, 0], up[0, 1]
    fr = slip_law(v1, mc, 16)
    tr = slip_law(w1, mc, 25)
    F1v = v1 - fr + mc[0] * v2 + mc[1] * w2 + mc[2] * v3 + mc[3] * w3 + mc[4] * ul + mc[5] * ur
    F1w = w1 - tr + mc[6] * v2 + mc[7] * w2 + mc[8] * v3 + mc[9] * w3 + mc[10] * ul \
        + mc[11] * ur
    # the exact form's residual R = K p(k-3), p(k-3) = Y(k-2) - Y(k-3) + h fr(Y(k-3)); K = 0
    # for the truncated form (the print's (42))
    pv = v2 - v3 + slip_law(v3, mc, 16)
    pw = w2 - w3 + slip_law(w3, mc, 25)
    f1[0] = F1v + (mc[12] * pv + mc[13] * pw)
    f1[1] = F1w + (mc[14] * pv + mc[15] * pw)
    f2[0, 0], f2[0, 1], f2[1, 0], f2[1, 1] = mc[34], mc[35], mc[36], mc[37]


@njit
def example1_model(yp: np.ndarray, up: np.ndarray, f1: np.ndarray, f2: np.ndarray) -> None:
    """F1bar, F2bar of Examples 1-2, (28)-(29) without Delta f and Omega; ``yp`` rows
    Y(k-1..k-3), ``up`` rows U(k-3), U(k-4)."""
    y11, y21, y12, y22, y13, y23 = yp[0, 0], yp[0, 1], yp[1, 0], yp[1, 1], yp[2, 0], yp[2, 1]
    u13, u23, u14, u24 = up[0, 0], up[0, 1], up[1, 0], up[1, 1]
    f1[0] = (0.75 * y11 * y12 / (1.0 + y11 * y11 + y22 * y22 + y13 * y13)
             + 0.35 * math.sin(y11 + y12))
    f1[1] = 1.5 * y21 * y22 / (1.0 + y21 * y21 + y12 * y12 + y23 * y23)
    f2[0, 0] = 1.4 + 0.3 * math.cos(0.5 * u13 * u23 - y11 * y22) - 0.3 * y11
    f2[0, 1] = 0.45 - 0.3 * math.sin(0.25 * u14 * u23 - 0.27 * y12 * y21) - 0.3 * y11
    f2[1, 0] = 0.56 + 0.45 * math.sin(0.33 * u13 * u24 - 0.22 * y11 * y22) + 0.35 * y21
    f2[1, 1] = 1.6 - 0.3 * math.cos(0.25 * u14 * u23 + y12 * y21) - 0.32 * y12


@njit
def model_eval(kind: int, mc: np.ndarray, yp: np.ndarray, up: np.ndarray, f1: np.ndarray,
               f2: np.ndarray) -> None:
    """The model ``kind`` (MODEL_DMR or MODEL_EXAMPLE1) at the regressor (yp, up)."""
    if kind == MODEL_DMR:
        dmr_model(mc, yp, up, f1, f2)
    else:
        example1_model(yp, up, f1, f2)
