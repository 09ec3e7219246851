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

Rotor inertia (``dmr.rotor_inertia`` J_m, not in the paper: 0 there). A motor's rotor turns
N times as fast as its wheel, phi_m = N phi, so its kinetic energy J_m N^2 phi^2 / 2 is that
of a mass J_m N^2 / r^2 moving with the wheel's contact point: the gear multiplies the
rotor's inertia by N^2 on the way to the wheel (a TurtleBot3-class N = 258.5 turns a 1e-7
kg m^2 rotor into 6 kg at r = 0.033 m, against a 1 kg body). With m_l = J_l N_l^2 / r^2 and
m_r alike, the wheel speeds v +- (L/2) w give the kinetic energy
[M v^2 + I w^2 + m_l (v + L w/2)^2 + m_r (v - L w/2)^2] / 2, so M and I of (33)-(34) become
the mass matrix (:meth:`DMRParams.mass_matrix`)

    [[M + m_l + m_r,        (L/2)(m_l - m_r)],
     [(L/2)(m_l - m_r),  I + (L/2)^2 (m_l + m_r)]]

applied to [v', w']: the force gains, the friction and the disturbance act through its
inverse. The motor torque N K_t i is the torque at the wheel before the rotors are
accelerated; the gear's losses are in the friction.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from . import dmr_kernel as dk
from .friction import FrictionLaw, karnopp_friction

Pair = tuple[float, float]
# No robot's supply comes near this: a state beyond what it could drive is a runaway
RUNAWAY_VOLTAGE = 1.0e4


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
    rotor_inertia: Pair = (0.0, 0.0)  # J_m of each motor at its shaft (module docstring)

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "wheel_separation", "wheel_radius"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"dmr.{name} must be > 0, got {getattr(self, name)}")
        for name in ("inductance", "resistance", "back_emf", "torque_constant", "gear_ratio"):
            if not all(x > 0.0 for x in getattr(self, name)):
                raise ValueError(f"dmr.{name} must be > 0, got {getattr(self, name)}")
        if not all(x >= 0.0 for x in self.rotor_inertia):
            raise ValueError(f"dmr.rotor_inertia must be >= 0, got {self.rotor_inertia}")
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

    def runaway_bounds(self) -> np.ndarray:
        """(v_max, w_max, i_max) of the divergence check (``dmr_kernel.runaway_of``): the
        no-load speeds at RUNAWAY_VOLTAGE (wheel rate V / (K_b N)) and twice its stall current
        V / R (a reversal at full speed), far beyond any supply a robot carries."""
        emf = min(k * n for k, n in zip(self.back_emf, self.gear_ratio, strict=True))
        v = RUNAWAY_VOLTAGE * self.wheel_radius / emf
        return np.array([v, 2.0 * v / self.wheel_separation,
                         2.0 * RUNAWAY_VOLTAGE / min(self.resistance)])

    def force_gains(self) -> Pair:
        """Wheel-force per ampere N K_t / r of (left, right)."""
        r = self.wheel_radius
        return (self.gear_ratio[0] * self.torque_constant[0] / r,
                self.gear_ratio[1] * self.torque_constant[1] / r)

    def emf_gains(self) -> Pair:
        """Back-EMF per unit wheel speed K_b N / r of (left, right), (35)-(36)."""
        return (self.back_emf[0] * self.gear_ratio[0] / self.wheel_radius,
                self.back_emf[1] * self.gear_ratio[1] / self.wheel_radius)

    def mass_matrix(self) -> np.ndarray:
        """The body's mass matrix on [v', w'] with the reflected rotor inertias (module
        docstring); diag(M, I) exactly when ``rotor_inertia`` is 0."""
        r2 = self.wheel_radius * self.wheel_radius
        ml = self.rotor_inertia[0] * self.gear_ratio[0] ** 2 / r2
        mr = self.rotor_inertia[1] * self.gear_ratio[1] ** 2 / r2
        half = 0.5 * self.wheel_separation
        return np.array([[self.mass + ml + mr, half * (ml - mr)],
                         [half * (ml - mr), self.inertia + half * half * (ml + mr)]])

    def body_acceleration(self, force: float, torque: float) -> tuple[float, float]:
        """[v', w'] under a net force and torque: the mass matrix solved (force / M,
        torque / I without rotor inertia)."""
        m = self.mass_matrix()
        if m[0, 1] == 0.0:
            return force / m[0, 0], torque / m[1, 1]
        a = np.linalg.solve(m, [force, torque])
        return float(a[0]), float(a[1])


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


class NoiseStream:
    """A measurement-noise stream drawn from ``self._rng`` in blocks of 1024 pairs (one rng
    call per 1024 steps, the same stream for a given seed)."""

    _rng: np.random.Generator
    _noise: np.ndarray
    _noise_i: int

    def next_noise(self) -> np.ndarray:
        """The next standard-normal pair of the stream."""
        if self._noise_i >= len(self._noise):
            self._noise = self._rng.standard_normal((1024, 2))
            self._noise_i = 0
        z = self._noise[self._noise_i]
        self._noise_i += 1
        return z

    def noise_ahead(self, count: int) -> np.ndarray:
        """The next ``count`` pairs of the noise stream as one array, consumed (the stream and
        its blocks are what ``count`` measurements would have drawn)."""
        out = np.empty((count, 2))
        got = 0
        while got < count:
            if self._noise_i >= len(self._noise):
                self._noise = self._rng.standard_normal((1024, 2))
                self._noise_i = 0
            take = min(count - got, len(self._noise) - self._noise_i)
            out[got:got + take] = self._noise[self._noise_i:self._noise_i + take]
            self._noise_i += take
            got += take
        return out


@functools.lru_cache(maxsize=64)
def period_constants(params: DMRParams, h: float, substeps: int) -> dk.PlantParams:
    """The constants of ``dmr_kernel.dmr_period`` for a period h of ``substeps`` sub-steps:
    the zero-order-hold matrices expm of the augmented linear system over one sub-step.

    Cached (a sweep builds the same few plants over and over) and read-only: shared."""
    hs = h / substeps
    A, B, G = linear_matrices(params)
    aug = np.zeros((8, 8))
    aug[:4, :4], aug[:4, 4:6], aug[:4, 6:8] = A, B, G
    m = params.mass_matrix()  # its diagonal stops a sticking axis (exact for equal motors)
    c = dk.period_constants(expm(aug * hs), params.force_law(), params.torque_law(),
                            params.force_gains(), 0.5 * params.wheel_separation,
                            float(m[0, 0]), float(m[1, 1]), hs, params.wheel_radius)
    return c


class DMRPlant(NoiseStream):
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
    The exact linear step is what makes it valid for any motor: a 1 mH, 8.6 ohm motor
    (L/R = 0.12 ms, a twentieth of h) is as exact as the paper's 82 ms one
    (test/test_plants_motors.py, against Radau).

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
        self._st = np.zeros(dk.STATE_SIZE)  # the state the kernel steps (dmr_kernel.py)
        self.set_params(params)
        self.reset()

    # --- configuration ------------------------------------------------------------------------
    def set_params(self, params: DMRParams) -> None:
        """Change the physical constants (e.g. a different floor); the state is kept."""
        self.params = params
        self._c = period_constants(params, self.h, self.substeps)
        self.bounds = params.runaway_bounds()
        self._half = 0.5 * params.wheel_separation
        st = self._st
        st[dk.MODE_V] = st[dk.MODE_W] = 2.0  # no valid friction history: no extrapolation
        st[dk.F_PREV] = st[dk.T_PREV] = 0.0

    def set_disturbance(self, force: float = 0.0, torque: float = 0.0) -> None:
        """External force [N] and torque [N m] added to (33)-(34) from now on."""
        self.disturbance = (float(force), float(torque))

    def set_state(self, state: Sequence[float], pose: Sequence[float] | None = None) -> None:
        """Set [v, w, i_l, i_r] (and optionally [x, y, theta]); for tests and scenarios."""
        self.v, self.w, self.i_l, self.i_r = (float(s) for s in state)
        if pose is not None:
            self.x, self.y, self.theta = (float(s) for s in pose)
        self._st[dk.MODE_V] = self._st[dk.MODE_W] = 2.0

    # --- Plant protocol -----------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Rest, zero currents, the initial pose, wheel angles 0, no disturbance; returns the
        measured Y(0). The parameters stay as last set; the noise stream is not rewound."""
        st = self._st
        st[:] = 0.0
        st[dk.X:dk.TH + 1] = self.initial_pose
        st[dk.MODE_V] = st[dk.MODE_W] = 2.0
        self.disturbance = (0.0, 0.0)
        return self._measure()

    def step(self, u: Sequence[float]) -> np.ndarray:
        """Hold the voltages ``u = [u_l, u_r]`` over one period h; return the measured Y."""
        dk.dmr_period(self._st, self._c, float(u[0]), float(u[1]), self.disturbance[0],
                      self.disturbance[1], self.substeps)
        return self._measure()

    def divergence(self) -> str | None:
        """What is unsound in the true state (non-finite, or v, w, a current beyond
        ``runaway_bounds``), or None: the check the whole-run kernel makes after each period."""
        j = dk.runaway_of(self._st, self.bounds)
        if j == 0:
            return None
        name, x = dk.CHECKED_STATES[j - 1], self._st[j - 1]
        if not math.isfinite(x):
            return f"plant state {name} is not finite ({x})"
        return (f"plant state {name} = {x:.3g} beyond its runaway bound "
                f"{self.bounds[min(j - 1, 2)]:.3g}")

    # --- the state, in the kernel's vector -----------------------------------------------------
    def _slot(index: int, doc: str):  # noqa: N805 - a property over one state-vector slot
        def fget(self) -> float:
            return float(self._st[index])

        def fset(self, value: float) -> None:
            self._st[index] = value
        return property(fget, fset, doc=doc)

    v = _slot(dk.V, "forward velocity [m/s]")
    w = _slot(dk.W, "yaw rate [rad/s]")
    i_l = _slot(dk.IL, "left armature current [A]")
    i_r = _slot(dk.IR, "right armature current [A]")
    x = _slot(dk.X, "x [m]")
    y = _slot(dk.Y, "y [m]")
    theta = _slot(dk.TH, "heading [rad]")
    wheel_angle_l = _slot(dk.ANG_L, "left wheel angle [rad]")
    wheel_angle_r = _slot(dk.ANG_R, "right wheel angle [rad]")
    friction_force = _slot(dk.F_FORCE, "friction force of the last sub-step [N]")
    friction_torque = _slot(dk.F_TORQUE, "friction torque of the last sub-step [N m]")
    del _slot

    # --- outputs ------------------------------------------------------------------------------
    # computed on demand: the sub-step loop should not pay for outputs nobody reads
    @property
    def wheel_angles(self) -> tuple[float, float]:
        """The measured wheel angles [rad]: exact here (a scenario plant with
        ``plant.encoder_counts`` quantises them)."""
        return (self.wheel_angle_l, self.wheel_angle_r)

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
        return self._st[dk.V:dk.IR + 1].copy()

    @property
    def pose(self) -> np.ndarray:
        """The true [x, y, theta]."""
        return self._st[dk.X:dk.TH + 1].copy()

    def _measure(self) -> np.ndarray:
        sv, sw = self.noise_std
        if sv == 0.0 and sw == 0.0:
            return np.array([self.v, self.w])
        z = self.next_noise()
        return np.array([self.v + z[0] * sv, self.w + z[1] * sw])
