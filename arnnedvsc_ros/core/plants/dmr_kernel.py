"""The DMR simulator's period, compiled: the one source of :meth:`DMRPlant.step` and of the
fast closed-loop driver (core/simulation/fast.py). The method and the integration scheme are
documented
on :class:`~arnnedvsc_ros.core.plants.dmr.DMRPlant`.

``st`` is the plant's state vector (indices below), ``c`` its :class:`PlantParams` (the
zero-order-hold matrices of one sub-step, the friction laws, the geometry).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit

# state vector indices: the body state, the pose, the wheel angles, the friction applied in
# the last sub-step and the friction extrapolation's memory (mode -1/0/1, 2 = none; value)
V, W, IL, IR, X, Y, TH, ANG_L, ANG_R, F_FORCE, F_TORQUE, MODE_V, MODE_W, F_PREV, T_PREV = \
    range(15)
STATE_SIZE = 15
# the states runaway_of checks, in its order (its code is 1 + the index here)
CHECKED_STATES = ("v", "w", "i_l", "i_r", "x", "y", "theta")


class FrictionConsts(NamedTuple):
    """One friction law (38)-(40) as the sub-step reads it: breakaway ``s_pos``/``s_neg``,
    slip f = a + d exp(-|x| / x_s) + C x on each side (a = f_s - delta, d = delta), ``visc``
    C, ``inv_xs`` 1 / x_s and the stick ``band``."""

    s_pos: float
    s_neg: float
    a_pos: float
    a_neg: float
    d_pos: float
    d_neg: float
    visc: float
    inv_xs: float
    band: float


class PlantParams(NamedTuple):
    """The constants of :func:`dmr_period` for one sub-step length h_s: the zero-order-hold
    matrices of [v, w, i_l, i_r]' = A x + B u + G [F; T] (``phi`` = e^{A h_s}, ``gam_u``,
    ``gam_g`` the integrals against B and G), the friction laws, the force gains N K_t / r,
    L/2, the stopping gains M / h_s and I / h_s of the stick band, h_s / 2 and r."""

    phi: np.ndarray
    gam_u: np.ndarray
    gam_g: np.ndarray
    force: FrictionConsts
    torque: FrictionConsts
    kl: float
    kr: float
    half: float
    stop_v: float
    stop_w: float
    hs2: float
    r: float


def _friction_consts(law) -> FrictionConsts:
    return FrictionConsts(law.coulomb_pos, law.coulomb_neg, law.coulomb_pos - law.stribeck_pos,
                          law.coulomb_neg - law.stribeck_neg, law.stribeck_pos,
                          law.stribeck_neg, law.viscous, 1.0 / law.stribeck_velocity,
                          law.stick_band)


def period_constants(E: np.ndarray, force_law, torque_law, force_gains: tuple[float, float],
                     half: float, mass: float, inertia: float, hs: float,
                     wheel_radius: float) -> PlantParams:
    """The :class:`PlantParams` of the augmented expm ``E`` (8x8) of one sub-step and the
    friction laws (the matrices read-only: the record is cached and shared)."""
    mats = [np.array(m, dtype=np.float64) for m in (E[:4, :4], E[:4, 4:6], E[:4, 6:8])]
    for m in mats:
        m.flags.writeable = False
    kl, kr = force_gains
    return PlantParams(*mats, _friction_consts(force_law), _friction_consts(torque_law),
                       float(kl), float(kr), float(half), mass / hs, inertia / hs, 0.5 * hs,
                       float(wheel_radius))


@njit
def slip_of(x: float, a_pos: float, d_pos: float, a_neg: float, d_neg: float, visc: float,
            inv_xs: float) -> float:
    """Slip friction (40) at x != 0: a + d exp(-|x| / x_s) + C x with the side's a, d (the
    one formula of the plant's sub-step and of the nominal model, nominal_kernel.slip_law)."""
    if x > 0.0:
        return a_pos + d_pos * math.exp(-x * inv_xs) + visc * x
    return a_neg + d_neg * math.exp(x * inv_xs) + visc * x


@njit
def friction_substep(x: float, mode: float, prev: float, applied: float, fc: FrictionConsts,
                     stop: float) -> tuple[float, float, float]:
    """One sub-step's friction (force against v, or torque against w, with its constants
    ``fc``): (the value to apply, the slip value to extrapolate from next time, the mode).

    Slip (|x| > band): f = a + d exp(-|x| / x_s) + C x, applied as the midpoint value
    1.5 f - 0.5 f_prev when the previous sub-step slipped the same way (else f itself).
    Stick: the value that stops the motion within the sub-step, ``applied + stop x``, clipped
    to breakaway [s_neg, s_pos]; the slip history is kept.
    """
    if x > fc.band or x < -fc.band:
        f = slip_of(x, fc.a_pos, fc.d_pos, fc.a_neg, fc.d_neg, fc.visc, fc.inv_xs)
        side = 1.0 if x > 0.0 else -1.0
        return (1.5 * f - 0.5 * prev if mode == side else f), f, side
    fe = applied + stop * x
    return (fc.s_pos if fe > fc.s_pos else (fc.s_neg if fe < fc.s_neg else fe)), prev, 0.0


@njit
def dmr_period(st: np.ndarray, c: PlantParams, ul: float, ur: float, dforce: float,
               dtorque: float, substeps: int) -> None:
    """Hold (ul, ur) and the disturbance over one period of ``substeps`` sub-steps; ``st`` is
    updated in place."""
    gu, ph, gg = c.gam_u, c.phi, c.gam_g
    u00, u01, u10, u11, u20, u21, u30, u31 = gu[0, 0], gu[0, 1], gu[1, 0], gu[1, 1], \
        gu[2, 0], gu[2, 1], gu[3, 0], gu[3, 1]
    p00, p01, p02, p03 = ph[0, 0], ph[0, 1], ph[0, 2], ph[0, 3]
    p10, p11, p12, p13 = ph[1, 0], ph[1, 1], ph[1, 2], ph[1, 3]
    p20, p21, p22, p23 = ph[2, 0], ph[2, 1], ph[2, 2], ph[2, 3]
    p30, p31, p32, p33 = ph[3, 0], ph[3, 1], ph[3, 2], ph[3, 3]
    g00, g01, g10, g11, g20, g21, g30, g31 = gg[0, 0], gg[0, 1], gg[1, 0], gg[1, 1], \
        gg[2, 0], gg[2, 1], gg[3, 0], gg[3, 1]
    kl, kr, half, stop_v, stop_w, hs2, r = c.kl, c.kr, c.half, c.stop_v, c.stop_w, c.hs2, c.r
    # constant over the period: the held voltages and the disturbance
    c0 = u00 * ul + u01 * ur + g00 * dforce + g01 * dtorque
    c1 = u10 * ul + u11 * ur + g10 * dforce + g11 * dtorque
    c2 = u20 * ul + u21 * ur + g20 * dforce + g21 * dtorque
    c3 = u30 * ul + u31 * ur + g30 * dforce + g31 * dtorque
    v, w, il, ir = st[V], st[W], st[IL], st[IR]
    mode_v, mode_w, fprev, tprev = st[MODE_V], st[MODE_W], st[F_PREV], st[T_PREV]
    dist = 0.0
    turn = 0.0
    mom = 0.0
    mom2 = 0.0
    fe = 0.0
    te = 0.0
    for _ in range(substeps):
        # friction force and torque, each mode decided at the sub-step start
        fe, fprev, mode_v = friction_substep(v, mode_v, fprev, kl * il + kr * ir + dforce,
                                             c.force, stop_v)
        te, tprev, mode_w = friction_substep(w, mode_w, tprev,
                                             half * (kl * il - kr * ir) + dtorque, c.torque,
                                             stop_w)
        # exact zero-order-hold propagation of the linear part
        v1 = p00 * v + p01 * w + p02 * il + p03 * ir + c0 - g00 * fe - g01 * te
        w1 = p10 * v + p11 * w + p12 * il + p13 * ir + c1 - g10 * fe - g11 * te
        il1 = p20 * v + p21 * w + p22 * il + p23 * ir + c2 - g20 * fe - g21 * te
        ir = p30 * v + p31 * w + p32 * il + p33 * ir + c3 - g30 * fe - g31 * te
        il = il1
        # kinematics (41): sub-step distance (trapezoid), heading turned so far, and the first
        # two moments of the distance over the heading offset, for the closure below
        ds = (v + v1) * hs2
        dth = (w + w1) * hs2
        q = turn + 0.5 * dth
        mom += ds * q
        mom2 += ds * q * q
        turn += dth
        dist += ds
        v, w = v1, w1
    st[V], st[W], st[IL], st[IR] = v, w, il, ir
    # sum of ds_j [cos, sin](theta_c + phi_j), expanded to second order in phi_j around the
    # period's mid-heading theta_c: the error is sum ds |phi|^3 / 6, and it stays finite when
    # v changes sign (no division by the distance)
    ch = 0.5 * turn
    thc = st[TH] + ch
    m1 = mom - ch * dist
    m2 = mom2 - 2.0 * ch * mom + ch * ch * dist
    cth, sth = math.cos(thc), math.sin(thc)
    along = dist - 0.5 * m2
    st[X] += along * cth - m1 * sth
    st[Y] += along * sth + m1 * cth
    st[TH] += turn
    st[ANG_L] += (dist + half * turn) / r
    st[ANG_R] += (dist - half * turn) / r
    st[F_FORCE], st[F_TORQUE] = fe, te
    st[MODE_V], st[MODE_W], st[F_PREV], st[T_PREV] = mode_v, mode_w, fprev, tprev


@njit
def runaway_of(st: np.ndarray, bounds: np.ndarray) -> int:
    """0 when the state is sound, else 1 + the index in ``CHECKED_STATES`` of the first state
    that is not finite or, for v, w and the currents, beyond its runaway bound
    ``bounds`` = (v_max, w_max, i_max) (:meth:`DMRParams.runaway_bounds`)."""
    for j in range(7):
        x = st[j]
        if not math.isfinite(x):
            return j + 1
        if j < 4 and abs(x) > bounds[j if j < 2 else 2]:
            return j + 1
    return 0
