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

The constants are :class:`~.dmr_params.DMRParams` (core/plants/dmr_params.py), the
continuous model's functions core/plants/dmr_model.py; here the simulator.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from scipy.linalg import expm

from . import dmr_kernel as dk
from .dmr_model import linear_matrices
from .dmr_params import DMRParams, Pair, pair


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
        self.noise_std = pair(noise_std)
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
