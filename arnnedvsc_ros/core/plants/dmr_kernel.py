"""The DMR simulator's period, compiled: the one source of :meth:`DMRPlant.step` and of the
fast closed-loop driver (core/fast.py). The method and the integration scheme are documented
on :class:`~arnnedvsc_ros.core.plants.dmr.DMRPlant`.

``st`` is the plant's state vector (indices below), ``c`` the constants of
:func:`period_constants` (the zero-order-hold matrices, the friction laws, the geometry).
"""

from __future__ import annotations

import math

import numpy as np

from arnnedvsc_ros.core.jit import njit

# state vector indices: the body state, the pose, the wheel angles, the friction applied in
# the last sub-step and the friction extrapolation's memory (mode -1/0/1, 2 = none; value)
V, W, IL, IR, X, Y, TH, ANG_L, ANG_R, F_FORCE, F_TORQUE, MODE_V, MODE_W, F_PREV, T_PREV = \
    range(15)
STATE_SIZE = 15
CONST_SIZE = 57
# the states runaway_of checks, in its order (its code is 1 + the index here)
CHECKED_STATES = ("v", "w", "i_l", "i_r", "x", "y", "theta")


def period_constants(E: np.ndarray, force_law, torque_law, force_gains: tuple[float, float],
                     half: float, mass: float, inertia: float, hs: float,
                     wheel_radius: float) -> np.ndarray:
    """The constants :func:`dmr_period` reads, from the augmented expm ``E`` (8x8) of one
    sub-step and the friction laws, as one float64 array."""
    fl, tl = force_law, torque_law
    kl, kr = force_gains
    c = (list(E[:4, 4:6].ravel()) + list(E[:4, :4].ravel()) + list(E[:4, 6:8].ravel())
         + [fl.coulomb_pos, fl.coulomb_neg, fl.coulomb_pos - fl.stribeck_pos,
            fl.coulomb_neg - fl.stribeck_neg, fl.stribeck_pos, fl.stribeck_neg, fl.viscous,
            1.0 / fl.stribeck_velocity, fl.stick_band,
            tl.coulomb_pos, tl.coulomb_neg, tl.coulomb_pos - tl.stribeck_pos,
            tl.coulomb_neg - tl.stribeck_neg, tl.stribeck_pos, tl.stribeck_neg, tl.viscous,
            1.0 / tl.stribeck_velocity, tl.stick_band,
            kl, kr, half, mass / hs, inertia / hs, 0.5 * hs, wheel_radius])
    return np.array(c, dtype=np.float64)


@njit
def friction_substep(x: float, mode: float, prev: float, applied: float, band: float,
                     a_pos: float, d_pos: float, a_neg: float, d_neg: float, visc: float,
                     inv_xs: float, stop: float, s_pos: float, s_neg: float
                     ) -> tuple[float, float, float]:
    """One sub-step's friction (force against v, or torque against w, with its constants):
    (the value to apply, the slip value to extrapolate from next time, the mode).

    Slip (|x| > band): f = a + d exp(-|x| / x_s) + C x, applied as the midpoint value
    1.5 f - 0.5 f_prev when the previous sub-step slipped the same way (else f itself).
    Stick: the value that stops the motion within the sub-step, ``applied + stop x``, clipped
    to breakaway [s_neg, s_pos]; the slip history is kept.
    """
    if x > band:
        f = a_pos + d_pos * math.exp(-x * inv_xs) + visc * x
        return (1.5 * f - 0.5 * prev if mode == 1.0 else f), f, 1.0
    if x < -band:
        f = a_neg + d_neg * math.exp(x * inv_xs) + visc * x
        return (1.5 * f - 0.5 * prev if mode == -1.0 else f), f, -1.0
    fe = applied + stop * x
    return (s_pos if fe > s_pos else (s_neg if fe < s_neg else fe)), prev, 0.0


@njit
def dmr_period(st: np.ndarray, c: np.ndarray, ul: float, ur: float, dforce: float,
               dtorque: float, substeps: int) -> None:
    """Hold (ul, ur) and the disturbance over one period of ``substeps`` sub-steps; ``st`` is
    updated in place."""
    u00, u01, u10, u11, u20, u21, u30, u31 = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    p00, p01, p02, p03 = c[8], c[9], c[10], c[11]
    p10, p11, p12, p13 = c[12], c[13], c[14], c[15]
    p20, p21, p22, p23 = c[16], c[17], c[18], c[19]
    p30, p31, p32, p33 = c[20], c[21], c[22], c[23]
    g00, g01, g10, g11, g20, g21, g30, g31 = c[24], c[25], c[26], c[27], c[28], c[29], c[30], \
        c[31]
    fsp, fsn, fap, fan, fdp, fdn, fc, fix, fb = c[32], c[33], c[34], c[35], c[36], c[37], \
        c[38], c[39], c[40]
    tsp, tsn, tap, tan, tdp, tdn, tc, tix, tb = c[41], c[42], c[43], c[44], c[45], c[46], \
        c[47], c[48], c[49]
    kl, kr, half, stop_v, stop_w, hs2, r = c[50], c[51], c[52], c[53], c[54], c[55], c[56]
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
                                             fb, fap, fdp, fan, fdn, fc, fix, stop_v, fsp, fsn)
        te, tprev, mode_w = friction_substep(w, mode_w, tprev,
                                             half * (kl * il - kr * ir) + dtorque,
                                             tb, tap, tdp, tan, tdn, tc, tix, stop_w, tsp, tsn)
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
