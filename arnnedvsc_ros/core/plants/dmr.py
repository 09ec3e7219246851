"""The differential mobile robot (DMR) of Example 3: continuous model (33)-(41) and simulator.

States ``[v, w, i_l, i_r]``, inputs the armature voltages ``[u_l, u_r]``, output ``[v, w]``:

    M v' = (N_l K_tl i_l + N_r K_tr i_r)/r - f_fr + f_ext                        (33)
    I w' = L (N_l K_tl i_l - N_r K_tr i_r)/(2 r) - tau_fr + tau_ext              (34)
    L_l i_l' = -R_l i_l - K_bl N_l (v + (L/2) w)/r + u_l                          (35)
    L_r i_r' = -R_r i_r - K_br N_r (v - (L/2) w)/r + u_r                          (36)
    x' = v cos(theta),  y' = v sin(theta),  theta' = w                            (41)

Wheel convention (the paper's): the *left* motor's torque increases w, so the left wheel is
the outer wheel of a positive (counter-clockwise) turn: wheel rates are
``left = (v + L w/2)/r`` and ``right = (v - L w/2)/r``, consistent with the back-EMF
terms of (35)-(36). ``f_ext``, ``tau_ext`` are an optional external disturbance (not in the
paper; a hook for scenarios).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from .friction import FrictionLaw, karnopp_friction

Pair = tuple[float, float]


def _pair(x: Any) -> Pair:
    a, b = (float(v) for v in x)
    return (a, b)


@dataclass(frozen=True)
class DMRParams:
    """Physical constants of the DMR (Table I; the ``dmr.*`` parameters). Pairs are (left,
    right) for motors and (+, -) for friction constants."""

    mass: float = 20.0
    inertia: float = 0.5
    wheel_separation: float = 0.25
    wheel_radius: float = 0.08
    inductance: Pair = (0.082, 0.082)
    resistance: Pair = (1.0, 1.0)
    back_emf: Pair = (0.03, 0.03)
    torque_constant: Pair = (0.03, 0.03)
    gear_ratio: Pair = (30.0, 30.0)
    force_coulomb: Pair = (4.53, -4.26)
    force_stribeck: Pair = (2.07, -1.76)
    force_viscous: float = 0.47
    torque_coulomb: Pair = (4.66, -4.38)
    torque_stribeck: Pair = (1.96, -1.78)
    torque_viscous: float = 0.5
    stick_band: Pair = (0.25, 0.25)  # (v band, w band)
    stribeck_velocity: Pair = (0.1, 0.1)  # (x1 for v, x2 for w)

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "wheel_separation", "wheel_radius"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"dmr.{name} must be > 0, got {getattr(self, name)}")
        for name in ("inductance", "resistance", "back_emf", "torque_constant", "gear_ratio"):
            if not all(x > 0.0 for x in getattr(self, name)):
                raise ValueError(f"dmr.{name} must be > 0, got {getattr(self, name)}")
        self.force_law()  # validates the friction constants
        self.torque_law()

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> DMRParams:
        """Build from the flat ``dmr.*`` parameter names of params.py (others are ignored;
        missing names keep the Table I defaults)."""
        kw: dict[str, Any] = {}
        for name, field in cls.__dataclass_fields__.items():
            key = f"dmr.{name}"
            if key in values:
                kw[name] = _pair(values[key]) if field.type == "Pair" else float(values[key])
        return cls(**kw)

    def force_law(self) -> FrictionLaw:
        """Friction force law (38)-(40) against v."""
        return FrictionLaw(self.force_coulomb[0], self.force_coulomb[1], self.force_stribeck[0],
                           self.force_stribeck[1], self.force_viscous,
                           self.stribeck_velocity[0], self.stick_band[0])

    def torque_law(self) -> FrictionLaw:
        """Friction torque law (38)-(40) against w."""
        return FrictionLaw(self.torque_coulomb[0], self.torque_coulomb[1],
                           self.torque_stribeck[0], self.torque_stribeck[1], self.torque_viscous,
                           self.stribeck_velocity[1], self.stick_band[1])

    def force_gains(self) -> Pair:
        """Wheel-force per ampere N K_t / r of (left, right)."""
        r = self.wheel_radius
        return (self.gear_ratio[0] * self.torque_constant[0] / r,
                self.gear_ratio[1] * self.torque_constant[1] / r)


def linear_matrices(p: DMRParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, G) of the friction-free part of (33)-(36): x' = A x + B u + G [F; T],

    where [F; T] is the net non-motor force and torque (disturbance minus friction).
    """
    kl, kr = p.force_gains()
    half = 0.5 * p.wheel_separation
    el = p.back_emf[0] * p.gear_ratio[0] / p.wheel_radius
    er = p.back_emf[1] * p.gear_ratio[1] / p.wheel_radius
    Ll, Lr = p.inductance
    A = np.array([
        [0.0, 0.0, kl / p.mass, kr / p.mass],
        [0.0, 0.0, half * kl / p.inertia, -half * kr / p.inertia],
        [-el / Ll, -el * half / Ll, -p.resistance[0] / Ll, 0.0],
        [-er / Lr, er * half / Lr, 0.0, -p.resistance[1] / Lr],
    ])
    B = np.array([[0.0, 0.0], [0.0, 0.0], [1.0 / Ll, 0.0], [0.0, 1.0 / Lr]])
    G = np.array([[1.0 / p.mass, 0.0], [0.0, 1.0 / p.inertia], [0.0, 0.0], [0.0, 0.0]])
    return A, B, G


def dmr_derivative(p: DMRParams, state: Sequence[float], u: Sequence[float],
                   disturbance: Pair = (0.0, 0.0)) -> np.ndarray:
    """d/dt [v, w, i_l, i_r] of (33)-(36), friction by the paper's literal (38)-(40).

    Inside a stick band the friction is ``clip(applied, f_s-, f_s+)`` with the applied
    force/torque of the motors plus ``disturbance``. (The simulator refines this inside the
    band, see :class:`DMRPlant`; in slip the two are the same.)
    """
    v, w, il, ir = (float(s) for s in state)
    kl, kr = p.force_gains()
    half = 0.5 * p.wheel_separation
    force = kl * il + kr * ir + disturbance[0]
    torque = half * (kl * il - kr * ir) + disturbance[1]
    f = karnopp_friction(v, force, p.force_law())
    t = karnopp_friction(w, torque, p.torque_law())
    el = p.back_emf[0] * p.gear_ratio[0] / p.wheel_radius
    er = p.back_emf[1] * p.gear_ratio[1] / p.wheel_radius
    return np.array([
        (force - f) / p.mass,
        (torque - t) / p.inertia,
        (-p.resistance[0] * il - el * (v + half * w) + float(u[0])) / p.inductance[0],
        (-p.resistance[1] * ir - er * (v - half * w) + float(u[1])) / p.inductance[1],
    ])


class DMRPlant:
    """The physical DMR simulator: holds u over each period h and integrates (33)-(41).

    Integration (choice): the motor/mass part is linear, so each of the ``substeps``
    sub-steps of length h_s = h/substeps propagates it *exactly* with the precomputed
    zero-order-hold matrices (Phi, Gamma_u, Gamma_g) = expm of the augmented system; only the
    friction, which depends on v and w alone, is approximated. The friction mode (stick or
    slip, and the slip side) is decided per axis at the start of each sub-step, so the
    discontinuity is never straddled by a smooth formula. In slip the friction over the
    sub-step is the value at its midpoint, extrapolated 1.5 f_n - 0.5 f_{n-1} from the last two
    sub-steps of the same mode (second order, one exp per axis per sub-step); after a mode
    change it is held constant (first order, for that one sub-step). This is far cheaper than
    RK4 in plain Python (~1 µs per sub-step against ~4) and exact where RK4 is not (the linear
    part, including the fast electrical poles). Against solve_ivp (rtol 1e-11) in slip it is
    second order in h_s: ~1e-8 after 0.5 s with 25 sub-steps.

    Kinematics (41) in the same sub-steps: each sub-step's distance ds = (v + v1) h_s / 2 and
    turn (trapezoid) are summed with the first two moments of ds over the heading offset, and
    the period's x, y follow from a second-order expansion of cos/sin about the mid-heading
    (one cos/sin per period instead of per sub-step; error ~ sum ds |phi|^3 / 6, negligible).

    Stick band (choice): inside |v| <= delta_v the friction is
    ``clip(applied + M v / h_s, f_s-, f_s+)``: the force that would stop the body within one
    sub-step, limited to breakaway (the discrete set-valued friction of Kikuuwe et al. 2005).
    At v = 0 this is exactly the paper's (39), clip(applied); while the body still moves inside
    the band it opposes the motion at up to breakaway, where the literal (39) would let it
    coast forever at constant speed (friction = applied, feeding energy: not passive). Same
    for w with I and the torque.

    After each ``step`` the true state is exposed: ``v, w, i_l, i_r, x, y, theta``, the wheel
    angles/rates ``wheel_angle_l/_r``, ``wheel_rate_l/_r`` (left = (v + L w/2)/r), the wheel
    torques ``torque_l/_r`` = N K_t i and the friction applied in the last sub-step
    ``friction_force``, ``friction_torque``.
    """

    n = 2

    def __init__(self, params: DMRParams, h: float = 0.0025, substeps: int = 25,
                 noise_std: Sequence[float] = (0.0, 0.0),
                 rng: np.random.Generator | int | None = None,
                 initial_pose: Sequence[float] = (0.0, 0.0, math.pi / 2)) -> None:
        if not h > 0.0:
            raise ValueError(f"DMRPlant: h must be > 0, got {h}")
        if int(substeps) < 1:
            raise ValueError(f"plant.substeps must be >= 1, got {substeps}")
        self.h = float(h)
        self.substeps = int(substeps)
        self.noise_std = _pair(noise_std)
        if min(self.noise_std) < 0.0:
            raise ValueError(f"plant.noise_std must be >= 0, got {self.noise_std}")
        self._rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._noise = np.zeros((0, 2))
        self._noise_i = 0
        self.initial_pose = tuple(float(x) for x in initial_pose)
        if len(self.initial_pose) != 3:
            raise ValueError("plant.initial_pose needs [x, y, theta]")
        self.disturbance: Pair = (0.0, 0.0)
        self.set_params(params)
        self.reset()

    # --- configuration ------------------------------------------------------------------------
    def set_params(self, params: DMRParams) -> None:
        """Change the physical constants (e.g. a different floor); the state is kept."""
        self.params = params
        hs = self.h / self.substeps
        A, B, G = linear_matrices(params)
        aug = np.zeros((8, 8))
        aug[:4, :4], aug[:4, 4:6], aug[:4, 6:8] = A, B, G
        E = expm(aug * hs)
        # Everything the sub-step loop reads, as one tuple of plain floats: numpy scalars would
        # turn the loop into slow numpy-scalar arithmetic, attribute lookups cost too.
        fl, tl = params.force_law(), params.torque_law()
        kl, kr = params.force_gains()
        self._half = 0.5 * params.wheel_separation
        self._gam_u = tuple(E[:4, 4:6].ravel().tolist())
        self._const = (
            tuple(E[:4, :4].ravel().tolist()) + tuple(E[:4, 6:8].ravel().tolist())
            + (fl.coulomb_pos, fl.coulomb_neg, fl.coulomb_pos - fl.stribeck_pos,
               fl.coulomb_neg - fl.stribeck_neg, fl.stribeck_pos, fl.stribeck_neg, fl.viscous,
               1.0 / fl.stribeck_velocity, fl.stick_band,
               tl.coulomb_pos, tl.coulomb_neg, tl.coulomb_pos - tl.stribeck_pos,
               tl.coulomb_neg - tl.stribeck_neg, tl.stribeck_pos, tl.stribeck_neg, tl.viscous,
               1.0 / tl.stribeck_velocity, tl.stick_band,
               kl, kr, self._half, params.mass / hs, params.inertia / hs, 0.5 * hs))
        self._mode_v = self._mode_w = 2  # no valid friction history: no extrapolation
        self._fprev = self._tprev = 0.0

    def set_disturbance(self, force: float = 0.0, torque: float = 0.0) -> None:
        """External force [N] and torque [N m] added to (33)-(34) from now on."""
        self.disturbance = (float(force), float(torque))

    def set_state(self, state: Sequence[float], pose: Sequence[float] | None = None) -> None:
        """Set [v, w, i_l, i_r] (and optionally [x, y, theta]); for tests and scenarios."""
        self.v, self.w, self.i_l, self.i_r = (float(s) for s in state)
        if pose is not None:
            self.x, self.y, self.theta = (float(s) for s in pose)
        self._mode_v = self._mode_w = 2

    # --- Plant protocol -----------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Rest, zero currents, the initial pose, wheel angles 0, no disturbance; returns the
        measured Y(0). The parameters stay as last set; the noise stream is not rewound."""
        self.v = self.w = self.i_l = self.i_r = 0.0
        self.x, self.y, self.theta = self.initial_pose
        self.wheel_angle_l = self.wheel_angle_r = 0.0
        self.friction_force = self.friction_torque = 0.0
        self.disturbance = (0.0, 0.0)
        self._mode_v = self._mode_w = 2
        return self._measure()

    def step(self, u: Sequence[float]) -> np.ndarray:
        """Hold the voltages ``u = [u_l, u_r]`` over one period h; return the measured Y."""
        ul, ur = float(u[0]), float(u[1])
        u00, u01, u10, u11, u20, u21, u30, u31 = self._gam_u
        (p00, p01, p02, p03, p10, p11, p12, p13, p20, p21, p22, p23, p30, p31, p32, p33,
         g00, g01, g10, g11, g20, g21, g30, g31,
         fsp, fsn, fap, fan, fdp, fdn, fc, fix, fb,
         tsp, tsn, tap, tan, tdp, tdn, tc, tix, tb,
         kl, kr, half, stop_v, stop_w, hs2) = self._const
        dforce, dtorque = self.disturbance
        # constant over the period: the held voltages and the disturbance
        c0 = u00 * ul + u01 * ur + g00 * dforce + g01 * dtorque
        c1 = u10 * ul + u11 * ur + g10 * dforce + g11 * dtorque
        c2 = u20 * ul + u21 * ur + g20 * dforce + g21 * dtorque
        c3 = u30 * ul + u31 * ur + g30 * dforce + g31 * dtorque
        exp = math.exp
        v, w, il, ir = self.v, self.w, self.i_l, self.i_r
        mode_v, mode_w, fprev, tprev = self._mode_v, self._mode_w, self._fprev, self._tprev
        dist = turn = mom = mom2 = 0.0
        fe = te = 0.0
        for _ in range(self.substeps):
            # friction force, mode decided at the sub-step start
            if v > fb:  # slip +: fa = f_s+ - delta+
                f = fap + fdp * exp(-v * fix) + fc * v
                fe = 1.5 * f - 0.5 * fprev if mode_v == 1 else f
                fprev, mode_v = f, 1
            elif v < -fb:
                f = fan + fdn * exp(v * fix) + fc * v
                fe = 1.5 * f - 0.5 * fprev if mode_v == -1 else f
                fprev, mode_v = f, -1
            else:  # stick: stop within the sub-step, up to breakaway
                fe = kl * il + kr * ir + dforce + stop_v * v
                fe = fsp if fe > fsp else (fsn if fe < fsn else fe)
                mode_v = 0
            # friction torque, likewise
            if w > tb:
                t = tap + tdp * exp(-w * tix) + tc * w
                te = 1.5 * t - 0.5 * tprev if mode_w == 1 else t
                tprev, mode_w = t, 1
            elif w < -tb:
                t = tan + tdn * exp(w * tix) + tc * w
                te = 1.5 * t - 0.5 * tprev if mode_w == -1 else t
                tprev, mode_w = t, -1
            else:
                te = half * (kl * il - kr * ir) + dtorque + stop_w * w
                te = tsp if te > tsp else (tsn if te < tsn else te)
                mode_w = 0
            # exact zero-order-hold propagation of the linear part
            v1 = p00 * v + p01 * w + p02 * il + p03 * ir + c0 - g00 * fe - g01 * te
            w1 = p10 * v + p11 * w + p12 * il + p13 * ir + c1 - g10 * fe - g11 * te
            il1 = p20 * v + p21 * w + p22 * il + p23 * ir + c2 - g20 * fe - g21 * te
            ir = p30 * v + p31 * w + p32 * il + p33 * ir + c3 - g30 * fe - g31 * te
            il = il1
            # kinematics (41): sub-step distance ds (trapezoid), heading turned so far, and
            # the first and second moments of ds over the heading offset, for the closure below
            ds = (v + v1) * hs2
            dth = (w + w1) * hs2
            q = turn + 0.5 * dth
            mom += ds * q
            mom2 += ds * q * q
            turn += dth
            dist += ds
            v, w = v1, w1
        self.v, self.w, self.i_l, self.i_r = v, w, il, ir
        # sum of ds_j [cos, sin](theta_c + phi_j), expanded to second order in phi_j around
        # the period's mid-heading theta_c (|phi_j| <= |w| h / 2): the error is
        # sum ds |phi|^3 / 6, ~1e-13 m per period on the circle, and it stays finite when v
        # changes sign (no division by the distance).
        c = 0.5 * turn
        thc = self.theta + c
        m1 = mom - c * dist
        m2 = mom2 - 2.0 * c * mom + c * c * dist
        cth, sth = math.cos(thc), math.sin(thc)
        along = dist - 0.5 * m2
        self.x += along * cth - m1 * sth
        self.y += along * sth + m1 * cth
        self.theta += turn
        r = self.params.wheel_radius
        self.wheel_angle_l += (dist + half * turn) / r
        self.wheel_angle_r += (dist - half * turn) / r
        self.friction_force, self.friction_torque = fe, te
        self._mode_v, self._mode_w, self._fprev, self._tprev = mode_v, mode_w, fprev, tprev
        if self.noise_std == (0.0, 0.0):
            return np.array([v, w])
        return self._measure()

    # --- outputs ------------------------------------------------------------------------------
    # computed on demand: the sub-step loop should not pay for outputs nobody reads
    @property
    def wheel_rate_l(self) -> float:
        """Left wheel rate (v + L w/2)/r [rad/s]; the left wheel is outer in a + turn."""
        return (self.v + self._half * self.w) / self.params.wheel_radius

    @property
    def wheel_rate_r(self) -> float:
        """Right wheel rate (v - L w/2)/r [rad/s]."""
        return (self.v - self._half * self.w) / self.params.wheel_radius

    @property
    def torque_l(self) -> float:
        """Left motor torque at the wheel N_l K_tl i_l [N m]."""
        return self.params.gear_ratio[0] * self.params.torque_constant[0] * self.i_l

    @property
    def torque_r(self) -> float:
        """Right motor torque at the wheel N_r K_tr i_r [N m]."""
        return self.params.gear_ratio[1] * self.params.torque_constant[1] * self.i_r

    @property
    def state(self) -> np.ndarray:
        """The true [v, w, i_l, i_r]."""
        return np.array([self.v, self.w, self.i_l, self.i_r])

    @property
    def pose(self) -> np.ndarray:
        """The true [x, y, theta]."""
        return np.array([self.x, self.y, self.theta])

    def _measure(self) -> np.ndarray:
        sv, sw = self.noise_std
        if sv == 0.0 and sw == 0.0:
            return np.array([self.v, self.w])
        if self._noise_i >= len(self._noise):
            # draw in blocks: one rng call per 1024 steps, same stream for a given seed
            self._noise = self._rng.standard_normal((1024, 2)) * np.array([sv, sw])
            self._noise_i = 0
        n = self._noise[self._noise_i]
        self._noise_i += 1
        return np.array([self.v + n[0], self.w + n[1]])
