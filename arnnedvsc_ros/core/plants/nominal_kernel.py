"""The controllers' nominal models F1bar, F2bar, compiled: the one source of
:meth:`DMRNominal.evaluate`, :meth:`Example1Nominal.evaluate` and of the law kernel's
predictions (core/law/law_kernel.py), which read a model through its :class:`ModelParams`.

Every model has the regressor of the DMR (n = 2, d = 2): ``yp`` rows Y(k-1), Y(k-2), Y(k-3)
and ``up`` rows U(k-3) (, U(k-4) for Example 1). Three kinds:

* MODEL_EULER, the paper's (42)-(44) (core/plants/dmr_nominal.py derives it)::

      F1bar = Y(k-1) - h fr(Y(k-1)) + C2 Y(k-2) + C3 Y(k-3) + D3 U(k-3) + K p(k-3),
      p(k-3) = Y(k-2) - Y(k-3) + h fr(Y(k-3))

  with ``force``/``torque`` the slip laws already scaled by h/M, h/I (K = 0: the printed,
  "truncated" form);
* MODEL_LINEAR, a model discretised exactly over h (zero-order hold, or the reduced model
  with the current algebraic), with full 2x2 matrices and the slip laws unscaled::

      F1bar = A1 Y(k-1) - G1 fr(Y(k-1)) + C2 Y(k-2) - G2 fr(Y(k-2)),

* MODEL_EXAMPLE1, (28)-(29) without Delta f and Omega (no constants).

F2bar is constant for the DMR models (``f2``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.plants.dmr_kernel import slip_of

MODEL_EULER = 0
MODEL_EXAMPLE1 = 1
MODEL_LINEAR = 2
NO_MODEL = -1  # a Python model the kernels cannot evaluate (core/law/dvsc.py calls it)


class ModelParams(NamedTuple):
    """The constants of one compiled nominal model (the module docstring gives each
    equation); the fields a kind does not use are zeros. ``force``/``torque`` are the slip
    laws (40) as :func:`slip_law` reads them (``dmr_nominal.slip_constants``)."""

    kind: int
    a1: np.ndarray  # (2, 2) Y(k-1) (MODEL_LINEAR)
    c2: np.ndarray  # (2, 2) Y(k-2)
    c3: np.ndarray  # (2, 2) Y(k-3) (MODEL_EULER)
    d3: np.ndarray  # (2, 2) U(k-3) (MODEL_EULER)
    k: np.ndarray  # (2, 2) the exact Euler form's residual gain K (MODEL_EULER)
    g1: np.ndarray  # (2, 2) friction at Y(k-1) (MODEL_LINEAR)
    g2: np.ndarray  # (2, 2) friction at Y(k-2) (MODEL_LINEAR)
    force: np.ndarray  # (9,) the force's slip law against v
    torque: np.ndarray  # (9,) the torque's slip law against w
    f2: np.ndarray  # (2, 2) F2bar


def model_params(kind: int, f2: np.ndarray | None = None, force=None, torque=None,
                 **matrices: np.ndarray) -> ModelParams:
    """A :class:`ModelParams` with zeros for every field not given (read-only arrays)."""
    z = np.zeros((2, 2))

    def arr(x, shape):
        a = np.array(np.zeros(shape) if x is None else x, dtype=np.float64).reshape(shape)
        a.flags.writeable = False
        return a

    mats = {name: arr(matrices.get(name, z), (2, 2))
            for name in ("a1", "c2", "c3", "d3", "k", "g1", "g2")}
    unknown = set(matrices) - set(mats)
    if unknown:
        raise TypeError(f"model_params: unknown fields {sorted(unknown)}")
    return ModelParams(int(kind), force=arr(force, 9), torque=arr(torque, 9),
                       f2=arr(f2, (2, 2)), **mats)


@njit
def slip_law(x: float, k: np.ndarray) -> float:
    """``scale * nominal_friction(x, law)`` (40) with the constants ``k`` of
    ``dmr_nominal.slip_constants`` (a straight line through 0 inside a friction band)."""
    if x >= k[6] or x <= -k[6]:
        if x != 0.0:
            return slip_of(x, k[0], k[1], k[2], k[3], k[4], k[5])
    else:  # inside the band (only when band > 0)
        return (k[7] if x > 0.0 else k[8]) * x
    return 0.0


@njit
def euler_model(m: ModelParams, yp: np.ndarray, up: np.ndarray, f1: np.ndarray) -> None:
    """F1bar(X) of (42) into ``f1`` (the exact form's residual K p(k-3) last)."""
    v1, w1, v2, w2, v3, w3 = yp[0, 0], yp[0, 1], yp[1, 0], yp[1, 1], yp[2, 0], yp[2, 1]
    ul, ur = up[0, 0], up[0, 1]
    c2, c3, d3, k = m.c2, m.c3, m.d3, m.k
    fr = slip_law(v1, m.force)
    tr = slip_law(w1, m.torque)
    F1v = v1 - fr + c2[0, 0] * v2 + c2[0, 1] * w2 + c3[0, 0] * v3 + c3[0, 1] * w3 \
        + d3[0, 0] * ul + d3[0, 1] * ur
    F1w = w1 - tr + c2[1, 0] * v2 + c2[1, 1] * w2 + c3[1, 0] * v3 + c3[1, 1] * w3 \
        + d3[1, 0] * ul + d3[1, 1] * ur
    pv = v2 - v3 + slip_law(v3, m.force)
    pw = w2 - w3 + slip_law(w3, m.torque)
    f1[0] = F1v + (k[0, 0] * pv + k[0, 1] * pw)
    f1[1] = F1w + (k[1, 0] * pv + k[1, 1] * pw)


@njit
def linear_model(m: ModelParams, yp: np.ndarray, f1: np.ndarray) -> None:
    """F1bar(X) of an exactly discretised model:
    A1 Y(k-1) - G1 fr(Y(k-1)) + C2 Y(k-2) - G2 fr(Y(k-2))."""
    a1, c2, g1, g2 = m.a1, m.c2, m.g1, m.g2
    v1, w1, v2, w2 = yp[0, 0], yp[0, 1], yp[1, 0], yp[1, 1]
    f_1, t_1 = slip_law(v1, m.force), slip_law(w1, m.torque)
    f_2, t_2 = slip_law(v2, m.force), slip_law(w2, m.torque)
    for i in range(2):
        f1[i] = (a1[i, 0] * v1 + a1[i, 1] * w1 - (g1[i, 0] * f_1 + g1[i, 1] * t_1)
                 + c2[i, 0] * v2 + c2[i, 1] * w2 - (g2[i, 0] * f_2 + g2[i, 1] * t_2))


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
def model_eval(m: ModelParams, yp: np.ndarray, up: np.ndarray, f1: np.ndarray,
               f2: np.ndarray) -> None:
    """F1bar(X) into ``f1`` (2,), F2bar(X) into ``f2`` (2, 2) of the model ``m`` at the
    regressor (yp, up)."""
    if m.kind == MODEL_EXAMPLE1:
        example1_model(yp, up, f1, f2)
        return
    if m.kind == MODEL_LINEAR:
        linear_model(m, yp, f1)
    else:
        euler_model(m, yp, up, f1)
    f2[0, 0], f2[0, 1], f2[1, 0], f2[1, 1] = m.f2[0, 0], m.f2[0, 1], m.f2[1, 0], m.f2[1, 1]
