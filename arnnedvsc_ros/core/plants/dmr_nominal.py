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

Where it holds. The Euler step is stable only while h < 2 L/R: a0 = 1 - hR/L is the model's
current pole. Small geared motors have L/R of 0.1-2 ms (a TurtleBot3-class motor, 1 mH and
8.6 ohm: a0 = -20.5 at h = 2.5 ms), and the model, with the law that inverts it, diverges.
Two forms hold for every motor (``controller.nominal_form``):

* ``zoh``: (33)-(36) without friction discretised exactly over h (zero-order hold, the
  matrix exponential of :func:`~arnnedvsc_ros.core.plants.dmr.linear_matrices`), the
  friction held at its start-of-period value: x(k+1) = Phi x(k) + Gamma U(k) - Gamma_g fr(k).
  Eliminating the currents I = [i_l, i_r] as above (Phi_yi invertible), with
  Psi = Phi_yi Phi_ii Phi_yi^-1,

      Y(k) = (Phi_yy + Psi) Y(k-1) - Gamma_gy fr(k-1) + Gamma_y U(k-1)
             + (Phi_yi Phi_iy - Psi Phi_yy) Y(k-2) + (Phi_yi Gamma_i - Psi Gamma_y) U(k-2)
             - (Phi_yi Gamma_gi - Psi Gamma_gy) fr(k-2).

  The voltage now reaches Y within the period it is held (Gamma_y), so U(k-1) acts on Y(k).
  The law's timing (d = 2) solves for U(k-2) before U(k-1) is known; the model takes
  U(k-1) = U(k-2) (the command held for two periods), F2bar = Gamma_y + Phi_yi Gamma_i -
  Psi Gamma_y. For L/R >> h this is the Euler model's F2bar to first order; for L/R << h it
  is the two-period response of the body to a held voltage.
* ``reduced``: the currents algebraic (di/dt = 0: i = (u - K_b N (v +- L w/2)/r) / R,
  singular perturbation for L/R << h), the body's two states discretised exactly:
  Y(k) = Phi_r Y(k-1) - Gamma_gr fr(k-1) + Gamma_r U(k-2) (the same hold).

Both have no U(k-3) term: ``robot.input_hold`` (which solves with F2bar + lambda D3) has no
effect on them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import expm

from .dmr_model import current_derivative, linear_matrices, motor_force
from .dmr_params import DMRParams
from .friction import FrictionLaw, nominal_friction
from .nominal_kernel import (
    MODEL_EULER,
    MODEL_LINEAR,
    ModelParams,
    model_eval,
    model_params,
    slip_law,
)

FORMS = ("exact", "truncated", "zoh", "reduced")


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
        if form not in FORMS:
            raise ValueError(f"controller.nominal_form must be one of {', '.join(FORMS)}, got "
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
        # with rotor inertia the mass matrix's diagonal (its coupling of v and w, nonzero only
        # for unequal motors, is in the zoh and reduced forms alone)
        mm = params.mass_matrix()
        mass, inertia = float(mm[0, 0]), float(mm[1, 1])
        a4, a6 = h * Ktl * Nl / (mass * r), h * Ktr * Nr / (mass * r)
        b4, b6 = h * L * Ktl * Nl / (2.0 * inertia * r), h * L * Ktr * Nr / (2.0 * inertia * r)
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
        self._flaw, self._tlaw = params.force_law(), params.torque_law()
        if form in ("zoh", "reduced"):
            self._model = _linear_model(params, self.h, form, self._flaw, self._tlaw,
                                        friction_band)
        else:
            self._model = self._euler_model(a0, b0, a4, a6, b4, b6, a3, b3, mass, inertia,
                                            friction_band)
        F2 = np.array(self._model.f2)
        if abs(np.linalg.det(F2)) <= 1e-12 * float(np.max(np.abs(F2))) ** 2:
            raise ValueError(f"DMRNominal: F2bar = {F2.tolist()} is singular (check dmr.* motor "
                             "constants)")
        F2.flags.writeable = False  # cached and shared: evaluate returns this very array
        self._F2 = F2
        self._hm, self._hi = self.h / mass, self.h / inertia

    def _euler_model(self, a0: float, b0: float, a4: float, a6: float, b4: float, b6: float,
                     a3: float, b3: float, mass: float, inertia: float,
                     friction_band: Sequence[float]) -> ModelParams:
        """The record of (42)-(44): C2, C3, D3 of (43)-(44), K of the exact form."""
        c = self._c
        P = np.array([[a4, a6], [b4, -b6]])
        K = np.array([[a4 * a0 * a0, a6 * b0 * b0], [b4 * a0 * a0, -b6 * b0 * b0]]) @ \
            np.linalg.inv(P)
        # h/M and h/I folded into the slip-law constants: evaluate runs twice per control step
        return model_params(
            MODEL_EULER, f2=[[a3 * a4, a6 * b3], [a3 * b4, -b6 * b3]],
            force=slip_constants(self._flaw, self.h / mass, friction_band[0]),
            torque=slip_constants(self._tlaw, self.h / inertia, friction_band[1]),
            c2=[[c[0], c[1]], [c[6], c[7]]], c3=[[c[2], c[3]], [c[8], c[9]]],
            d3=[[c[4], c[5]], [c[10], c[11]]], k=K if self.form == "exact" else None)

    def kernel_model(self) -> ModelParams:
        """The compiled model's record (core/plants/nominal_kernel.py)."""
        return self._model

    def input_jacobian(self) -> np.ndarray:
        """D3 = dF1bar/dU(k-3) (constant: F1bar is affine in U(k-3)), the input's second tap.

        Y(k) = ... + F2bar U(k-2) + D3 U(k-3) with D3 ~ a0 F2bar: the regressor form has a zero
        near z = -a0 (-0.97), which a one-step inverse cancels (a lightly damped alternating
        input; docs/design-notes.md, robot.input_hold). 0 for the zoh and reduced forms."""
        return np.array(self._model.d3)

    def friction_terms(self, y: Sequence[float]) -> tuple[float, float]:
        """h [f(v)/M, tau(w)/I] with the nominal slip law (sign(0) = 0)."""
        return (self._hm * nominal_friction(float(y[0]), self._flaw),
                self._hi * nominal_friction(float(y[1]), self._tlaw))

    def evaluate(self, y_past: np.ndarray, u_past: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F1bar(X), F2bar) of (42); F2bar is constant and returned read-only (shared)."""
        f1, f2 = np.empty(2), np.empty((2, 2))
        model_eval(self._model, np.asarray(y_past, float), np.asarray(u_past, float), f1, f2)
        return f1, self._F2


def slip_constants(law: FrictionLaw, scale: float, band: float = 0.0) -> np.ndarray:
    """Constants of ``scale * nominal_friction(x, law)`` for ``nominal_kernel.slip_law``;
    with ``band`` > 0 (robot.friction_band) the law is replaced inside |x| < band by the
    straight line through 0 that meets it at +-band, so the model has no jump at rest."""
    k = np.array([scale * (law.coulomb_pos - law.stribeck_pos), scale * law.stribeck_pos,
                  scale * (law.coulomb_neg - law.stribeck_neg), scale * law.stribeck_neg,
                  scale * law.viscous, 1.0 / law.stribeck_velocity, band, 0.0, 0.0])
    if band > 0.0:
        k[7], k[8] = slip_law(band, k) / band, -slip_law(-band, k) / band
    return k


def zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) = (e^{A h}, int_0^h e^{A s} ds B): x' = A x + B u, u held over h."""
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = a, b
    e = expm(aug * h)
    return e[:n, :n], e[:n, n:]


def _linear_model(p: DMRParams, h: float, form: str, flaw: FrictionLaw, tlaw: FrictionLaw,
                  friction_band: Sequence[float]) -> ModelParams:
    """The record of the zoh or the reduced form (module docstring)."""
    A, B, G = linear_matrices(p)
    inputs = np.hstack([B, G])  # [U; net force, torque]; the friction enters as -fr
    force = slip_constants(flaw, 1.0, friction_band[0])
    torque = slip_constants(tlaw, 1.0, friction_band[1])
    if form == "reduced":  # di/dt = 0: i = -A_ii^-1 (A_iy Y + [B_i G_i] [U; F])
        aii_inv = np.linalg.inv(A[2:, 2:])
        ar = A[:2, :2] - A[:2, 2:] @ aii_inv @ A[2:, :2]
        br = inputs[:2] - A[:2, 2:] @ aii_inv @ inputs[2:]
        phi, gam = zoh(ar, br, h)
        return model_params(MODEL_LINEAR, f2=gam[:, :2], force=force, torque=torque, a1=phi,
                            g1=gam[:, 2:])
    phi, gam = zoh(A, inputs, h)
    pyy, pyi, piy, pii = phi[:2, :2], phi[:2, 2:], phi[2:, :2], phi[2:, 2:]
    gy, gi, ggy, ggi = gam[:2, :2], gam[2:, :2], gam[:2, 2:], gam[2:, 2:]
    psi = pyi @ pii @ np.linalg.inv(pyi)
    return model_params(MODEL_LINEAR, f2=gy + pyi @ gi - psi @ gy, force=force, torque=torque,
                        a1=pyy + psi, g1=ggy, c2=pyi @ piy - psi @ pyy,
                        g2=pyi @ ggi - psi @ ggy)


def euler_step(params: DMRParams, state: Sequence[float], u: Sequence[float],
               h: float) -> np.ndarray:
    """One forward-Euler step of (33)-(36) with the nominal slip friction: the model (42) is
    built on. ``state`` = [v, w, i_l, i_r], ``u`` = [u_l, u_r]."""
    p = params
    v, w, il, ir = (float(s) for s in state)
    force, torque = motor_force(p, il, ir)
    dv, dw = p.body_acceleration(force - nominal_friction(v, p.force_law()),
                                 torque - nominal_friction(w, p.torque_law()))
    dil, dir_ = current_derivative(p, v, w, il, ir, u)
    return np.array([v + h * dv, w + h * dw, il + h * dil, ir + h * dir_])
