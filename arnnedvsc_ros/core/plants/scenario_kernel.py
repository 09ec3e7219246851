"""One period of the DMR under a scenario, compiled: the one source of
:meth:`ScenarioDMRPlant.step` / ``_measure`` and of the fast driver (the scenarios are
documented in core/simulation/scenarios.py).

``sp`` the scenario's constants (:class:`ScenarioParams`), ``ss`` its state
(:class:`ScenarioState`), ``st`` the inner plant's state (dmr_kernel.py), ``c0``/``c1`` the
inner plant's period constants before and after the floor change or payload step, ``fifo``
(extra_delay, 3) the commands on their way (u_l, u_r, 1 if it will arrive), oldest first.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.plants import dmr_kernel as dk

# scenario kinds (the order of scenarios.DMR_SCENARIOS)
NOMINAL, MISMATCH, FLOOR_CHANGE, NOISE, DISTURBANCE, SLIP, PAYLOAD, TIMING = range(8)


class ScenarioParams(NamedTuple):
    """A scenario's constants (core/simulation/scenarios.py); times are in samples."""

    kind: int  # the index in scenarios.DMR_SCENARIOS
    k_floor: float  # floor change at this sample
    k_payload: float  # payload step at this sample
    k_dist: float  # the disturbance's first sample
    n_dist: float  # and its length
    dist_f: float  # its force [N]
    dist_t: float  # its torque [N m]
    traction: float  # slip: the traction force limit [N]
    split: int  # slip: sub-periods between the traction checks
    inner_sub: int  # the inner plant's substeps per (sub-)period
    counts_n: float  # encoder counts per turn (0: the body rates)
    noise_std: np.ndarray  # (2,) the measurement noise's std [v, w]
    loss: float  # timing: the command-loss probability
    h: float  # the period [s]
    r: float  # the true wheel radius
    sep: float  # the true wheel separation
    kl: float  # the left wheel's force per ampere
    kr: float  # the right's
    res: np.ndarray  # (2,) the motor resistances
    emf: np.ndarray  # (2,) K_b N per wheel
    r_m: float  # the wheel radius the robot measures with (the model's)
    sep_m: float  # the separation it measures with


class ScenarioState(NamedTuple):
    """A scenario's state."""

    k: np.ndarray  # (1,) the sample
    extra: np.ndarray  # (2,) an extra disturbance [force, torque]
    slipping: np.ndarray  # (2,) 1.0 where a wheel slipped in the last period
    phi: np.ndarray  # (2,) the wheel rates (slip odometry / encoder rates)
    counts: np.ndarray  # (2,) the last encoder counts
    held: np.ndarray  # (2,) timing: the command at the motors
    phase: np.ndarray  # (1,) 1.0 after the floor change / payload step


def scenario_state() -> ScenarioState:
    """A zero :class:`ScenarioState`."""
    return ScenarioState(np.zeros(1), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2),
                         np.zeros(2), np.zeros(1))


@njit
def scenario_measure(sp: ScenarioParams, ss: ScenarioState, st: np.ndarray, z0: float, z1: float,
                     y: np.ndarray) -> None:
    """The measured Y into ``y``: encoder counts, slip odometry or the body rates, plus the
    noise (z0, z1) standard normals times the noise std."""
    k = ss.k[0]
    r, sep = sp.r_m, sp.sep_m
    if sp.counts_n > 0.0:
        # counts of the rolling angles (floor, like an incremental encoder), rate = the
        # count difference over one period
        n = sp.counts_n / (2.0 * math.pi)
        cl, cr = float(math.floor(st[dk.ANG_L] * n)), float(math.floor(st[dk.ANG_R] * n))
        pl = (cl - ss.counts[0]) / (n * sp.h) if k > 0 else 0.0
        pr = (cr - ss.counts[1]) / (n * sp.h) if k > 0 else 0.0
        ss.counts[0], ss.counts[1] = cl, cr
        ss.phi[0], ss.phi[1] = pl, pr
        y[0], y[1] = 0.5 * r * (pl + pr), r * (pl - pr) / sep
    elif sp.kind == SLIP and k > 0:
        pl, pr = ss.phi[0], ss.phi[1]
        y[0], y[1] = 0.5 * r * (pl + pr), r * (pl - pr) / sep
    else:
        y[0], y[1] = st[dk.V], st[dk.W]
    sv, sw = sp.noise_std[0], sp.noise_std[1]
    if sv == 0.0 and sw == 0.0:
        return
    y[0] = y[0] + z0 * sv
    y[1] = y[1] + z1 * sw


@njit
def _traction(sp: ScenarioParams, ss: ScenarioState, st: np.ndarray, u0: float, u1: float) -> None:
    """slip: clamp each wheel's current to its traction limit; note the wheel rates."""
    kl, kr, fmax = sp.kl, sp.kr, sp.traction
    il, ir = st[dk.IL], st[dk.IR]
    slip_l, slip_r = abs(kl * il) > fmax, abs(kr * ir) > fmax
    half, r = 0.5 * sp.sep, sp.r
    phi_l = (st[dk.V] + half * st[dk.W]) / r
    phi_r = (st[dk.V] - half * st[dk.W]) / r
    if slip_l:
        il = math.copysign(fmax / kl, il)
        phi_l = (u0 - sp.res[0] * il) / sp.emf[0]
    if slip_r:
        ir = math.copysign(fmax / kr, ir)
        phi_r = (u1 - sp.res[1] * ir) / sp.emf[1]
    if slip_l or slip_r:  # DMRPlant.set_state: the friction history restarts
        st[dk.IL], st[dk.IR] = il, ir
        st[dk.MODE_V] = st[dk.MODE_W] = 2.0
    ss.slipping[0], ss.slipping[1] = 1.0 if slip_l else 0.0, 1.0 if slip_r else 0.0
    ss.phi[0], ss.phi[1] = phi_l, phi_r


@njit
def scenario_step(sp: ScenarioParams, ss: ScenarioState, st: np.ndarray, c0: np.ndarray,
                  c1: np.ndarray, fifo: np.ndarray, u0: float, u1: float, loss_draw: float,
                  z0: float, z1: float, y: np.ndarray, true_y: np.ndarray) -> None:
    """Hold (u0, u1) over one period under the scenario: the measured Y(k+1) into ``y``, the
    true body rates into ``true_y``. ``loss_draw`` is the timing scenario's uniform draw."""
    kind = int(sp.kind)
    k = ss.k[0]
    if (kind == FLOOR_CHANGE and k == sp.k_floor) or (kind == PAYLOAD and k == sp.k_payload):
        ss.phase[0] = 1.0  # DMRPlant.set_params: new constants, the friction history restarts
        st[dk.MODE_V] = st[dk.MODE_W] = 2.0
        st[dk.F_PREV] = st[dk.T_PREV] = 0.0
    c = c1 if ss.phase[0] != 0.0 else c0
    if kind == TIMING:  # the command that reaches the motors now (late, or the held one)
        e0, e1, ok = u0, u1, 1.0 if loss_draw >= sp.loss else 0.0
        nd = fifo.shape[0]
        if nd > 0:
            a0, a1, aok = fifo[0, 0], fifo[0, 1], fifo[0, 2]
            for j in range(nd - 1):
                fifo[j] = fifo[j + 1]
            fifo[nd - 1, 0], fifo[nd - 1, 1], fifo[nd - 1, 2] = e0, e1, ok
        else:
            a0, a1, aok = e0, e1, ok
        if aok != 0.0:
            ss.held[0], ss.held[1] = a0, a1
        u0, u1 = ss.held[0], ss.held[1]
    df, dt = 0.0, 0.0
    if kind == DISTURBANCE and sp.k_dist <= k < sp.k_dist + sp.n_dist:
        df, dt = sp.dist_f, sp.dist_t
    df, dt = df + ss.extra[0], dt + ss.extra[1]
    sub = int(sp.inner_sub)
    if kind == SLIP:
        for _ in range(int(sp.split)):
            dk.dmr_period(st, c, u0, u1, df, dt, sub)
            _traction(sp, ss, st, u0, u1)
    else:
        dk.dmr_period(st, c, u0, u1, df, dt, sub)
    ss.k[0] = k + 1.0
    true_y[0], true_y[1] = st[dk.V], st[dk.W]
    scenario_measure(sp, ss, st, z0, z1, y)
