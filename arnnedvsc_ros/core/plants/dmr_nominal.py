"""The DMR's discrete nominal model (42)-(44): what the controller believes about Example 3.

Derivation (equations.md §9). The Euler discretisation of (33)-(36) with slip friction is

    v(k+1) = v(k) + a4 i_l(k) + a6 i_r(k) - h f(v(k))/M
    w(k+1) = w(k) + b4 i_l(k) - b6 i_r(k) - h tau(w(k))/I
    i_l(k+1) = a0 i_l(k) - a1 v(k) - a2 w(k) + a3 u_l(k)
    i_r(k+1) = b0 i_r(k) - b1 v(k) + b2 w(k) + b3 u_r(k)

With p(k) = [a4 i_l + a6 i_r; b4 i_l - b6 i_r](k) = Y(k+1) - Y(k) + h [f/M; tau/I](Y(k)),
substituting the current equation twice gives

    Y(k) = Y(k-1) - h fr(k-1) + C2 Y(k-2) + F2bar U(k-2) + C3 Y(k-3) + D3 U(k-3) + R(k-3)

with the c..., d... coefficients below and the residual R = K p(k-3),
K = [[a4 a0^2, a6 b0^2], [b4 a0^2, -b6 b0^2]] P^-1, P = [[a4, a6], [b4, -b6]].
The printed (42) ("truncated") drops R. The "exact" form keeps it; p(k-3) is known from
Y(k-2), Y(k-3), so the regressor is unchanged. With a0 = b0 (R_l/L_l = R_r/L_r), K = a0^2 I
and R = a0^2 [Y(k-2) - Y(k-3) + h fr(k-3)], the form of equations.md; for unequal motors we
keep the general K (choice: no need to refuse them, the model stays exact).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .dmr import DMRParams
from .friction import FrictionLaw, nominal_friction
from .nominal_kernel import MODEL_DMR, dmr_constants, dmr_model, slip_law


class DMRNominal:
    """F1bar, F2bar of (42)-(44); n = 2, ny = 3, nu = 1, d = 2.

    ``y_past`` rows are Y(k-1), Y(k-2), Y(k-3); ``u_past`` row 0 is U(k-3).
    """

    n = 2
    ny = 3
    nu = 1
    d = 2

    def __init__(self, params: DMRParams, h: float = 0.0025, form: str = "exact",
                 friction_band: tuple[float, float] = (0.0, 0.0)) -> None:
        if form not in ("exact", "truncated"):
            raise ValueError(f"controller.nominal_form must be 'exact' or 'truncated', got "
                             f"{form!r}")
        if not h > 0.0:
            raise ValueError(f"DMRNominal: h must be > 0, got {h}")
        self.params, self.h, self.form = params, float(h), form
        p, r, L = params, params.wheel_radius, params.wheel_separation
        (Nl, Nr), (Ktl, Ktr), (Kbl, Kbr) = p.gear_ratio, p.torque_constant, p.back_emf
        (Ll, Lr), (Rl, Rr) = p.inductance, p.resistance
        a0, b0 = 1.0 - h * Rl / Ll, 1.0 - h * Rr / Lr
        a1, b1 = h * Kbl * Nl / (Ll * r), h * Kbr * Nr / (Lr * r)
        a2, b2 = 0.5 * L * a1, 0.5 * L * b1
        a3, b3 = h / Ll, h / Lr
        a4, a6 = h * Ktl * Nl / (p.mass * r), h * Ktr * Nr / (p.mass * r)
        b4, b6 = h * L * Ktl * Nl / (2.0 * p.inertia * r), h * L * Ktr * Nr / (2.0 * p.inertia * r)
        a5, a7, b5, b7 = a0 * a4, b0 * a6, a0 * b4, b0 * b6
        self.coefficients = dict(a0=a0, a1=a1, a2=a2, a3=a3, a4=a4, a5=a5, a6=a6, a7=a7,
                                 b0=b0, b1=b1, b2=b2, b3=b3, b4=b4, b5=b5, b6=b6, b7=b7)
        # (43)-(44)
        self._c = (
            -(a4 * a1 + a6 * b1), -a4 * a2 + a6 * b2, -(a5 * a1 + a7 * b1), -a5 * a2 + a7 * b2,
            a5 * a3, a7 * b3,
            -b4 * a1 + b6 * b1, -(b4 * a2 + b6 * b2), -b5 * a1 + b7 * b1, -(b5 * a2 + b7 * b2),
            b5 * a3, -b7 * b3,
        )
        F2 = np.array([[a3 * a4, a6 * b3], [a3 * b4, -b6 * b3]])
        if abs(np.linalg.det(F2)) <= 1e-12 * float(np.max(np.abs(F2))) ** 2:
            raise ValueError(f"DMRNominal: F2bar = {F2.tolist()} is singular (check dmr.* motor "
                             "constants)")
        F2.flags.writeable = False  # cached and shared: evaluate returns this very array
        self._F2 = F2
        P = np.array([[a4, a6], [b4, -b6]])
        K = np.array([[a4 * a0 * a0, a6 * b0 * b0], [b4 * a0 * a0, -b6 * b0 * b0]]) @ \
            np.linalg.inv(P)
        self._K = tuple(K.ravel().tolist()) if form == "exact" else (0.0, 0.0, 0.0, 0.0)
        self._flaw, self._tlaw = params.force_law(), params.torque_law()
        self._hm, self._hi = self.h / params.mass, self.h / params.inertia
        # h/M and h/I folded into the slip-law constants: evaluate runs twice per control step
        self._fk = _scaled_slip(self._flaw, self._hm, friction_band[0])
        self._tk = _scaled_slip(self._tlaw, self._hi, friction_band[1])
        self._mc = dmr_constants(self._c, self._K, self._fk, self._tk, F2)

    def kernel_model(self) -> tuple[int, np.ndarray]:
        """(kind, constants) of the compiled model (core/plants/nominal_kernel.py)."""
        return MODEL_DMR, self._mc

    def input_jacobian(self) -> np.ndarray:
        """D3 = dF1bar/dU(k-3) (constant: F1bar is affine in U(k-3)), the input's second tap.

        Y(k) = ... + F2bar U(k-2) + D3 U(k-3) with D3 ~ a0 F2bar: the regressor form has a zero
        near z = -a0 (-0.97), which a one-step inverse cancels (a lightly damped alternating
        input; docs/design-notes.md, robot.input_hold)."""
        c = self._c
        return np.array([[c[4], c[5]], [c[10], c[11]]])

    def friction_terms(self, y: Sequence[float]) -> tuple[float, float]:
        """h [f(v)/M, tau(w)/I] with the nominal slip law (sign(0) = 0)."""
        return (self._hm * nominal_friction(float(y[0]), self._flaw),
                self._hi * nominal_friction(float(y[1]), self._tlaw))

    def evaluate(self, y_past: np.ndarray, u_past: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F1bar(X), F2bar) of (42); F2bar is constant and returned read-only (shared)."""
        f1, f2 = np.empty(2), np.empty((2, 2))
        dmr_model(self._mc, np.asarray(y_past, float), np.asarray(u_past, float), f1, f2)
        return f1, self._F2


def _scaled_slip(law: FrictionLaw, scale: float, band: float = 0.0) -> tuple[float, ...]:
    """Constants of ``scale * nominal_friction(x, law)`` for :func:`_slip`; with ``band`` > 0
    (robot.friction_band) the law is replaced inside |x| < band by the straight line through 0
    that meets it at +-band, so the model has no jump at rest."""
    k = (scale * (law.coulomb_pos - law.stribeck_pos), scale * law.stribeck_pos,
         scale * (law.coulomb_neg - law.stribeck_neg), scale * law.stribeck_neg,
         scale * law.viscous, 1.0 / law.stribeck_velocity, band, 0.0, 0.0)
    if band > 0.0:
        ka = np.array(k)
        k = (*k[:7], slip_law(band, ka, 0) / band, -slip_law(-band, ka, 0) / band)
    return k


def euler_step(params: DMRParams, state: Sequence[float], u: Sequence[float],
               h: float) -> np.ndarray:
    """One forward-Euler step of (33)-(36) with the nominal slip friction: the model (42) is
    built on. ``state`` = [v, w, i_l, i_r], ``u`` = [u_l, u_r]."""
    p = params
    v, w, il, ir = (float(s) for s in state)
    kl, kr = p.force_gains()
    half = 0.5 * p.wheel_separation
    el = p.back_emf[0] * p.gear_ratio[0] / p.wheel_radius
    er = p.back_emf[1] * p.gear_ratio[1] / p.wheel_radius
    dv = (kl * il + kr * ir - nominal_friction(v, p.force_law())) / p.mass
    dw = (half * (kl * il - kr * ir) - nominal_friction(w, p.torque_law())) / p.inertia
    dil = (-p.resistance[0] * il - el * (v + half * w) + float(u[0])) / p.inductance[0]
    dir_ = (-p.resistance[1] * ir - er * (v - half * w) + float(u[1])) / p.inductance[1]
    return np.array([v + h * dv, w + h * dw, il + h * dil, ir + h * dir_])
