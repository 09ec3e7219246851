"""One period of the DMR under a scenario, compiled: the one source of
:meth:`ScenarioDMRPlant.step` / ``_measure`` and of the fast driver (the scenarios are
documented in core/scenarios.py).

``sp`` the scenario's constants (indices below), ``ss`` its state (indices below), ``st`` the
inner plant's state (dmr_kernel.py), ``c0``/``c1`` the inner plant's period constants before
and after the floor change or payload step, ``fifo`` (extra_delay, 3) the commands on their
way (u_l, u_r, 1 if it will arrive), oldest first.
"""

from __future__ import annotations

import math

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.plants import dmr_kernel as dk

# scenario kinds (the order of scenarios.DMR_SCENARIOS)
NOMINAL, MISMATCH, FLOOR_CHANGE, NOISE, DISTURBANCE, SLIP, PAYLOAD, TIMING = range(8)
# sp indices
(KIND, K_FLOOR, K_PAYLOAD, K_DIST, N_DIST, DIST_F, DIST_T, TRACTION, SPLIT, INNER_SUB,
 COUNTS_N, NOISE_STD, LOSS, H, R, SEP, KL, KR, RES, EMF) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9,
                                                           10, 11, 13, 14, 15, 16, 17, 18,
                                                           19, 21)
# the geometry the robot measures with (the model's r and L: a wheel-radius mismatch is an
# odometry error), beside the true R, SEP the physics uses
R_M, SEP_M = 23, 24
PARAMS_SIZE = 25
# ss indices
K, EXTRA, SLIPPING, PHI, COUNTS, HELD, PHASE = 0, 1, 3, 5, 7, 9, 11
STATE_SIZE = 12


@njit
def scenario_measure(sp: np.ndarray, ss: np.ndarray, st: np.ndarray, z0: float, z1: float,
                     y: np.ndarray) -> None:
    """The measured Y into ``y``: encoder counts, slip odometry or the body rates, plus the
    noise (z0, z1) standard normals times the noise std."""
    k = ss[K]
    r, sep = sp[R_M], sp[SEP_M]
    if sp[COUNTS_N] > 0.0:
        # counts of the rolling angles (floor, like an incremental encoder), rate = the
        # count difference over one period
        n = sp[COUNTS_N] / (2.0 * math.pi)
        cl, cr = float(math.floor(st[dk.ANG_L] * n)), float(math.floor(st[dk.ANG_R] * n))
        pl = (cl - ss[COUNTS]) / (n * sp[H]) if k > 0 else 0.0
        pr = (cr - ss[COUNTS + 1]) / (n * sp[H]) if k > 0 else 0.0
        ss[COUNTS], ss[COUNTS + 1] = cl, cr
        ss[PHI], ss[PHI + 1] = pl, pr
        y[0], y[1] = 0.5 * r * (pl + pr), r * (pl - pr) / sep
    elif sp[KIND] == SLIP and k > 0:
        pl, pr = ss[PHI], ss[PHI + 1]
        y[0], y[1] = 0.5 * r * (pl + pr), r * (pl - pr) / sep
    else:
        y[0], y[1] = st[dk.V], st[dk.W]
    sv, sw = sp[NOISE_STD], sp[NOISE_STD + 1]
    if sv == 0.0 and sw == 0.0:
        return
    y[0] = y[0] + z0 * sv
    y[1] = y[1] + z1 * sw


@njit
def _traction(sp: np.ndarray, ss: np.ndarray, st: np.ndarray, u0: float, u1: float) -> None:
    """slip: clamp each wheel's current to its traction limit; note the wheel rates."""
    kl, kr, fmax = sp[KL], sp[KR], sp[TRACTION]
    il, ir = st[dk.IL], st[dk.IR]
    slip_l, slip_r = abs(kl * il) > fmax, abs(kr * ir) > fmax
    half, r = 0.5 * sp[SEP], sp[R]
    phi_l = (st[dk.V] + half * st[dk.W]) / r
    phi_r = (st[dk.V] - half * st[dk.W]) / r
    if slip_l:
        il = math.copysign(fmax / kl, il)
        phi_l = (u0 - sp[RES] * il) / sp[EMF]
    if slip_r:
        ir = math.copysign(fmax / kr, ir)
        phi_r = (u1 - sp[RES + 1] * ir) / sp[EMF + 1]
    if slip_l or slip_r:  # DMRPlant.set_state: the friction history restarts
        st[dk.IL], st[dk.IR] = il, ir
        st[dk.MODE_V] = st[dk.MODE_W] = 2.0
    ss[SLIPPING], ss[SLIPPING + 1] = 1.0 if slip_l else 0.0, 1.0 if slip_r else 0.0
    ss[PHI], ss[PHI + 1] = phi_l, phi_r


@njit
def scenario_step(sp: np.ndarray, ss: np.ndarray, st: np.ndarray, c0: np.ndarray,
                  c1: np.ndarray, fifo: np.ndarray, u0: float, u1: float, loss_draw: float,
                  z0: float, z1: float, y: np.ndarray, true_y: np.ndarray) -> None:
    """Hold (u0, u1) over one period under the scenario: the measured Y(k+1) into ``y``, the
    true body rates into ``true_y``. ``loss_draw`` is the timing scenario's uniform draw."""
    kind = int(sp[KIND])
    k = ss[K]
    if (kind == FLOOR_CHANGE and k == sp[K_FLOOR]) or (kind == PAYLOAD and k == sp[K_PAYLOAD]):
        ss[PHASE] = 1.0  # DMRPlant.set_params: new constants, the friction history restarts
        st[dk.MODE_V] = st[dk.MODE_W] = 2.0
        st[dk.F_PREV] = st[dk.T_PREV] = 0.0
    c = c1 if ss[PHASE] != 0.0 else c0
    if kind == TIMING:  # the command that reaches the motors now (late, or the held one)
        e0, e1, ok = u0, u1, 1.0 if loss_draw >= sp[LOSS] else 0.0
        nd = fifo.shape[0]
        if nd > 0:
            a0, a1, aok = fifo[0, 0], fifo[0, 1], fifo[0, 2]
            for j in range(nd - 1):
                fifo[j] = fifo[j + 1]
            fifo[nd - 1, 0], fifo[nd - 1, 1], fifo[nd - 1, 2] = e0, e1, ok
        else:
            a0, a1, aok = e0, e1, ok
        if aok != 0.0:
            ss[HELD], ss[HELD + 1] = a0, a1
        u0, u1 = ss[HELD], ss[HELD + 1]
    df, dt = 0.0, 0.0
    if kind == DISTURBANCE and sp[K_DIST] <= k < sp[K_DIST] + sp[N_DIST]:
        df, dt = sp[DIST_F], sp[DIST_T]
    df, dt = df + ss[EXTRA], dt + ss[EXTRA + 1]
    sub = int(sp[INNER_SUB])
    if kind == SLIP:
        for _ in range(int(sp[SPLIT])):
            dk.dmr_period(st, c, u0, u1, df, dt, sub)
            _traction(sp, ss, st, u0, u1)
    else:
        dk.dmr_period(st, c, u0, u1, df, dt, sub)
    ss[K] = k + 1.0
    true_y[0], true_y[1] = st[dk.V], st[dk.W]
    scenario_measure(sp, ss, st, z0, z1, y)
