"""The baseline a ROS user would reach for: wheel-velocity PI loops behind a [v, w] mapping.

This is what ``diff_drive_controller`` plus one PID per wheel (``ros2_control``) does on the
DMR: the body command [v, w] is mapped to wheel rates with the paper's convention
(dmr.py: the left wheel is the outer wheel of a positive turn)

    phi_l = (v + L w / 2) / r,    phi_r = (v - L w / 2) / r,

and each wheel has its own discrete PI on its rate error, in volts:

    e(k)  = phi_ref(k) - phi(k)                   (phi from the measured [v, w])
    u*(k) = u_ff(k) + kp e(k) + z(k)              (u_ff: back-EMF feed-forward)
    u(k)  = clip(u*(k), -u_max, u_max)
    z(k+1) = z(k) + h (ki e(k) + kaw (u(k) - u*(k)))          back-calculation anti-windup

(``conditional`` integrates only when that does not push further into saturation; ``none``
is the plain integrator, kept for the anti-windup test). The feed-forward is the motor's
back-EMF at the reference wheel rate, u_ff = K_b N phi_ref: the voltage that holds the wheel
at that rate with zero current; the integrator supplies the friction's share. It uses the
reference one sample ahead, Y_d(k+1), because U(k) acts over the coming period.

Gains (stated, and re-checkable with :func:`closed_loop_poles`): kp = 0.1 V/(rad/s),
ki = 3.0 V/rad, kaw = 30 1/s (= 1/T_i, T_i = kp/ki). Tuned on the friction-free linear
model of the nominal DMR (``dmr.linear_matrices``) discretised with a zero-order hold at
h = 2.5 ms: a grid search over (kp, ki) that maximises the decay rate of the slowest
closed-loop pole subject to a damping ratio >= 0.35 on every pole (the open-loop
electro-mechanical poles are only damped 0.49/0.62, and more kp takes damping away from
them, so the achievable decay rate is ~3.8 1/s). Result: slowest poles -3.8 and -4.6 1/s
(real), the rest -3.8..-4.2 +- 7.6..11 j 1/s.

For the NARMA examples (no wheels) the mapping is the identity and there is no
feed-forward: a decoupled PI on each output.

A fair comparison with the robot preset: with ``pose`` (``pose_loop.*``) and
``estimator_time_constant`` (``robot.estimator_time_constant``) the PI gets the very pose
loop and velocity estimator the robot loop puts around ARNNEDVSC (core/loops/pi_kernel.py): it
tracks the reference rates plus Kanayama's correction, on the measured rates through the
first-order estimator. Both are off in the paper presets, where the PI is the one above.

Same interface as :class:`~arnnedvsc_ros.core.law.dvsc.DVSC`: ``step(y, yd) -> ControlOutput``,
``sample_offsets()``, ``reset()``, and a ``gains`` attribute that may be replaced live.
Each step is one call of the compiled ``pi_kernel.pi_step`` (the same kernel the whole-run
path of core/simulation/fast.py runs), so this class only holds the state and the gains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from arnnedvsc_ros.core.law.control_out import ControlOut, control_out
from arnnedvsc_ros.core.law.dvsc import ControlOutput, control_output
from arnnedvsc_ros.core.loops import pi_kernel as pk
from arnnedvsc_ros.core.loops.pose_loop import KanayamaGains

ANTI_WINDUP = ("back_calculation", "conditional", "none")
FEEDFORWARD = ("back_emf", "none")


@dataclass
class PIGains:
    """Wheel PI gains (the same for both wheels) and its saturation."""

    kp: float = 0.1                 # V per rad/s of wheel-rate error
    ki: float = 3.0                 # V per rad of integrated wheel-rate error
    kaw: float = 30.0               # back-calculation gain, 1/s
    anti_windup: str = "back_calculation"
    feedforward: str = "back_emf"
    u_max: float = math.inf

    def __post_init__(self) -> None:
        if self.anti_windup not in ANTI_WINDUP:
            raise ValueError(f"pi.anti_windup must be one of {ANTI_WINDUP}, not "
                             f"{self.anti_windup!r}")
        if self.feedforward not in FEEDFORWARD:
            raise ValueError(f"pi.feedforward must be one of {FEEDFORWARD}, not "
                             f"{self.feedforward!r}")


def wheel_mapping(wheel_radius: float, wheel_separation: float) -> np.ndarray:
    """W with [phi_l, phi_r] = W [v, w] (left = (v + L w/2)/r, right = (v - L w/2)/r)."""
    r, half = float(wheel_radius), 0.5 * float(wheel_separation)
    return np.array([[1.0 / r, half / r], [1.0 / r, -half / r]])


def back_emf_gains(params) -> np.ndarray:
    """Volts per rad/s of wheel rate of each motor's back-EMF: K_b N (left, right)."""
    return np.array([params.back_emf[0] * params.gear_ratio[0],
                     params.back_emf[1] * params.gear_ratio[1]])


class PIController:
    """Wheel-velocity PI with anti-windup (see the module docstring).

    ``params`` is a :class:`~arnnedvsc_ros.core.plants.dmr.DMRParams` (the nominal robot the
    mapping and feed-forward use) or ``None`` for a plain PI on the outputs (NARMA).
    """

    n = 2

    def __init__(self, gains: PIGains, params=None, h: float = 0.0025,
                 pose: KanayamaGains | None = None, estimator_time_constant: float = 0.0
                 ) -> None:
        if not h > 0.0:
            raise ValueError(f"PIController: h must be > 0, got {h}")
        self.h = float(h)
        a_e = 1.0 - math.exp(-self.h / estimator_time_constant) \
            if estimator_time_constant > 0.0 else 1.0
        k = (0.0, 0.0, 0.0) if pose is None else (pose.k_x, pose.k_y, pose.k_theta)
        self.pi_params = pk.PiParams(0.0, 0.0, 0.0, 0, 0, 0.0, self.h, np.eye(2), np.zeros(2),
                                     pose is not None, *(float(x) for x in k), float(a_e))
        self._out = control_out(1, 2)
        self.gains = gains
        self.params = params
        self._model = None
        self.reset()

    @property
    def gains(self) -> PIGains:
        return self._gains

    @gains.setter
    def gains(self, g: PIGains) -> None:
        """Replace the gains (the next step uses them)."""
        self._gains = g
        self.pi_params = self.pi_params._replace(
            kp=float(g.kp), ki=float(g.ki), kaw=float(g.kaw), u_max=float(g.u_max),
            anti_windup=ANTI_WINDUP.index(g.anti_windup),
            feedforward=FEEDFORWARD.index(g.feedforward))

    # the controller node assigns ``law.model = factory.build_nominal(values)`` when dmr.*
    # parameters change: take the new physical constants from it.
    @property
    def model(self):
        return self._model

    @model.setter
    def model(self, model) -> None:
        self._model = model
        params = getattr(model, "params", None)
        if params is not None:
            self.params = params

    @property
    def params(self):
        return self._params

    @params.setter
    def params(self, params) -> None:
        self._params = params
        if params is None:
            self.mapping = np.eye(2)
            self.emf = np.zeros(2)
        else:
            self.mapping = wheel_mapping(params.wheel_radius, params.wheel_separation)
            self.emf = back_emf_gains(params)
        self.pi_params = self.pi_params._replace(w=np.array(self.mapping, float).reshape(2, 2),
                                                 emf=np.array(self.emf, float).reshape(2))

    def reset(self) -> None:
        """Integrators to zero; the estimator and the pose loop start again."""
        self.z = pk.pi_state()
        self.k = 0

    def sample_offsets(self) -> int:
        """``step`` reads Y_d(k) and Y_d(k+1)."""
        return 1

    def wheel_rates(self, y: np.ndarray) -> np.ndarray:
        """[phi_l, phi_r] of a body velocity [v, w] (the identity for NARMA)."""
        return self.mapping @ np.asarray(y, dtype=float)

    def out_record(self) -> ControlOut:
        return self._out

    def step(self, y: np.ndarray, yd: np.ndarray) -> ControlOutput:
        """One sample: ``y`` = Y(k) measured, ``yd[i]`` = Y_d(k+i)."""
        pk.pi_step(self.pi_params, self.z, np.asarray(y, dtype=float), np.asarray(yd, dtype=float),
                   self._out)
        self.k += 1
        return control_output(self._out, 0, False)


def closed_loop_poles(params, h: float, kp: float, ki: float) -> np.ndarray:
    """Continuous-equivalent poles ln(lambda)/h of the nominal DMR's friction-free linear
    model (ZOH at ``h``) in closed loop with the wheel PI (no saturation, no feed-forward)."""
    from arnnedvsc_ros.core.plants.dmr_model import linear_matrices

    A, B, _ = linear_matrices(params)
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[:4, 4:] = A, B
    E = expm(aug * h)
    Ad, Bd = E[:4, :4], E[:4, 4:]
    WC = wheel_mapping(params.wheel_radius, params.wheel_separation) @ np.eye(4)[:2]
    top = np.hstack([Ad - kp * Bd @ WC, Bd])
    bot = np.hstack([-h * ki * WC, np.eye(2)])
    lam = np.linalg.eigvals(np.vstack([top, bot])).astype(complex)
    return np.log(lam) / h


def tune(params, h: float, min_damping: float = 0.35,
         kp_grid: np.ndarray | None = None, ki_grid: np.ndarray | None = None
         ) -> tuple[float, float, float]:
    """The grid search behind the stated gains: (kp, ki, decay rate 1/s) maximising the
    slowest pole's decay rate with every pole's damping >= ``min_damping``."""
    kp_grid = np.linspace(0.05, 3.0, 60) if kp_grid is None else kp_grid
    ki_grid = np.geomspace(0.5, 200.0, 80) if ki_grid is None else ki_grid
    best = (math.nan, math.nan, -math.inf)
    for kp in kp_grid:
        for ki in ki_grid:
            s = closed_loop_poles(params, h, float(kp), float(ki))
            if np.max(s.real) >= 0.0:
                continue
            zeta = -s.real / np.abs(s)
            if zeta.min() < min_damping:
                continue
            rate = float(-s.real.max())
            if rate > best[2]:
                best = (float(kp), float(ki), rate)
    return best
