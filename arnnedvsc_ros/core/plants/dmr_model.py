"""The DMR's continuous model (33)-(36) as plain functions of its constants: the linear
matrices, the derivative, the motor force, the current derivative and the steady state.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .dmr_params import DMRParams, Pair
from .friction import karnopp_friction


def linear_matrices(p: DMRParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, G) of the friction-free part of (33)-(36): x' = A x + B u + G [F; T],

    where [F; T] is the net non-motor force and torque (disturbance minus friction); with
    rotor inertia the body rows are the mass matrix's inverse times the forces.
    """
    kl, kr = p.force_gains()
    half = 0.5 * p.wheel_separation
    el, er = p.emf_gains()
    Ll, Lr = p.inductance
    m = p.mass_matrix()
    if m[0, 1] == 0.0:
        body = np.array([[kl / m[0, 0], kr / m[0, 0]],
                         [half * kl / m[1, 1], -half * kr / m[1, 1]]])
        gb = np.array([[1.0 / m[0, 0], 0.0], [0.0, 1.0 / m[1, 1]]])
    else:
        gb = np.linalg.inv(m)
        body = gb @ np.array([[kl, kr], [half * kl, -half * kr]])
    A = np.zeros((4, 4))
    A[:2, 2:] = body
    A[2:] = [[-el / Ll, -el * half / Ll, -p.resistance[0] / Ll, 0.0],
             [-er / Lr, er * half / Lr, 0.0, -p.resistance[1] / Lr]]
    B = np.array([[0.0, 0.0], [0.0, 0.0], [1.0 / Ll, 0.0], [0.0, 1.0 / Lr]])
    G = np.zeros((4, 2))
    G[:2] = gb
    return A, B, G


def dmr_derivative(p: DMRParams, state: Sequence[float], u: Sequence[float],
                   disturbance: Pair = (0.0, 0.0)) -> np.ndarray:
    """d/dt [v, w, i_l, i_r] of (33)-(36), friction by the paper's literal (38)-(40).

    Inside a stick band the friction is ``clip(applied, f_s-, f_s+)`` with the applied
    force/torque of the motors plus ``disturbance``. (The simulator refines this inside the
    band, see :class:`DMRPlant`; in slip the two are the same.)
    """
    v, w, il, ir = (float(s) for s in state)
    force, torque = motor_force(p, il, ir)
    force, torque = force + disturbance[0], torque + disturbance[1]
    f = karnopp_friction(v, force, p.force_law())
    t = karnopp_friction(w, torque, p.torque_law())
    return np.array([*p.body_acceleration(force - f, torque - t),
                     *current_derivative(p, v, w, il, ir, u)])


def motor_force(p: DMRParams, il: float, ir: float) -> Pair:
    """The motors' force and torque on the body (33)-(34): N K_t i / r per wheel."""
    kl, kr = p.force_gains()
    return kl * il + kr * ir, 0.5 * p.wheel_separation * (kl * il - kr * ir)


def steady_state(p: DMRParams, v: float, w: float, force: float, torque: float
                 ) -> tuple[float, float, float, float]:
    """(u_l, u_r, i_l, i_r) that hold (v, w) against a net resisting ``force`` and ``torque``:
    (33)-(34) with zero acceleration give the currents, (35)-(36) with di/dt = 0 the
    voltages, u = R i + K_b N (v +- L w / 2) / r."""
    kl, kr = p.force_gains()
    half = 0.5 * p.wheel_separation
    il = (force + torque / half) / (2.0 * kl)
    ir = (force - torque / half) / (2.0 * kr)
    el, er = p.emf_gains()
    return (p.resistance[0] * il + el * (v + half * w), p.resistance[1] * ir + er * (v - half * w),
            il, ir)


def steady_voltages(p: DMRParams, v: float, w: float, extra: tuple[float, float] = (0.0, 0.0)
                    ) -> tuple[float, float, float]:
    """(u_l, u_r, the larger wheel force [N]) the robot ``p`` needs to hold (v, w) in steady
    state: slip friction (40) plus ``extra`` [N, N m] against the motion, then
    :func:`steady_state` ((33)-(36) with zero acceleration and di/dt = 0)."""
    force = p.force_law().slip(v) + extra[0]
    torque = p.torque_law().slip(w) + extra[1]
    ul, ur, il, ir = steady_state(p, v, w, force, torque)
    kl, kr = p.force_gains()
    return ul, ur, max(abs(kl * il), abs(kr * ir))


def current_derivative(p: DMRParams, v: float, w: float, il: float, ir: float,
                       u: Sequence[float]) -> Pair:
    """d/dt [i_l, i_r] of (35)-(36): (u - R i - K_b N (v +- L w / 2) / r) / L_a."""
    el, er = p.emf_gains()
    half = 0.5 * p.wheel_separation
    return ((-p.resistance[0] * il - el * (v + half * w) + float(u[0])) / p.inductance[0],
            (-p.resistance[1] * ir - er * (v - half * w) + float(u[1])) / p.inductance[1])
