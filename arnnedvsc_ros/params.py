"""The one parameter schema of the package.

Every parameter is declared here once: name (the ROS parameter name), type,
default, unit, allowed range, description, whether it may change while a node
runs, and which nodes use it. The ROS nodes declare their parameters from this
table, the offline simulator reads the same ``ros__parameters`` YAML presets,
and ``docs/parameters.md`` is generated from it (``arnnedvsc params --markdown``).

No rclpy here: the ROS descriptor is built in ``arnnedvsc_ros.nodes.ros_params``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from arnnedvsc_ros import limits
from arnnedvsc_ros.limits import brief

# Which processes use a parameter. "sim" is the offline simulator (it reads all).
PLANT, TRAJ, CTRL, REC = "plant_simulator", "trajectory", "controller", "recorder"
# the real robot's nodes (docs/real-robot.md); the robot controller also uses CTRL's
# parameters and the fake robot PLANT's (``USES``)
ROBOT, ODOMETRY, FAKE, WATCHDOG = "robot_controller", "odometry", "fake_robot", "command_watchdog"
ALL_NODES = frozenset({PLANT, TRAJ, CTRL, REC, ROBOT, ODOMETRY, FAKE, WATCHDOG})
USES = {ROBOT: frozenset({CTRL, ROBOT}), FAKE: frozenset({PLANT, FAKE})}

DOUBLE, INT, STR, BOOL, DOUBLES = "double", "integer", "string", "bool", "double_array"
STRS = "string_array"


class ParameterError(ValueError):
    """A parameter value breaks a rule. The message names the parameter, its value and the rule.

    ``partners`` are the other parameters of a rule between several (``n_s1 > n_s2 > S*``):
    :func:`validate` re-words the error on the one of them that was set (``changed``).
    """

    def __init__(self, name: str, value: Any, rule: str,
                 partners: Mapping[str, Any] | None = None) -> None:
        self.name, self.value, self.rule = name, value, rule
        self.partners = dict(partners or {})
        with_ = ", ".join(f"{n} = {v!r}" for n, v in self.partners.items())
        super().__init__(f"parameter '{name}' = {brief(value)}: {rule}"
                         + (f" (with {with_})" if with_ else ""))

    def naming(self, changed: Iterable[str]) -> ParameterError:
        """The same broken rule, told on the first of ``changed`` it involves, with its
        partners' values (a change of ``arnn.ns1`` is refused naming ``arnn.ns1``)."""
        if self.name in changed:
            return self
        involved = {self.name: self.value, **self.partners}
        for name in changed:
            if name in self.partners:
                return ParameterError(name, self.partners[name], self.rule,
                                      {n: v for n, v in involved.items() if n != name})
        return self


@dataclass(frozen=True)
class Param:
    """One parameter. ``lo``/``hi`` bound each element; ``*_open`` makes the bound strict."""

    name: str
    type: str
    default: Any
    unit: str
    description: str
    nodes: frozenset[str]
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    read_only: bool = False

    def range_text(self) -> str:
        """The allowed values as a short human string, e.g. ``(0, 1]`` or ``causal|paper``."""
        if self.choices:
            return "|".join(self.choices)
        if self.lo is None and self.hi is None:
            return ""
        fmt = (lambda x: str(int(x))) if self.type == INT else (lambda x: f"{x:g}")
        lo = "-inf" if self.lo is None else fmt(self.lo)
        hi = "inf" if self.hi is None else fmt(self.hi)
        return f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}" + (
            ")" if self.hi_open or self.hi is None else "]"
        )

    def check(self, value: Any) -> Any:
        """Coerce ``value`` to this parameter's type and check its range; return the clean value."""
        v = _coerce(self, value)
        elems = v if self.type == DOUBLES else [v] if self.type in (DOUBLE, INT) else []
        if self.type == DOUBLES and self.length is not None and len(v) != self.length:
            raise ParameterError(self.name, value, f"needs exactly {self.length} numbers")
        for x in elems:
            if not math.isfinite(x):
                raise ParameterError(self.name, value, "must be finite")
            if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
                raise ParameterError(self.name, value, f"must lie in {self.range_text()}")
            if self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)):
                raise ParameterError(self.name, value, f"must lie in {self.range_text()}")
        if self.choices and v not in self.choices:
            raise ParameterError(self.name, value, f"must be one of {self.range_text()}")
        return v


def _is_number(x: Any) -> bool:
    """An int or a float, never a bool or a string: the one rule for every reader.

    ROS takes an integer for a double parameter (``ros_params`` widens it) but no string and
    no double for an integer, so offline takes the same: ``substeps: 25.0`` and
    ``c3: '400.0'`` are refused by ``sim`` and by every node alike.
    """
    return isinstance(x, int | float | np.integer | np.floating) and not isinstance(
        x, bool | np.bool_)


def _coerce(p: Param, value: Any) -> Any:
    try:
        if p.type == DOUBLE:
            if not _is_number(value):
                raise TypeError
            return float(value)
        if p.type == INT:
            if not _is_number(value) or isinstance(value, float | np.floating):
                raise TypeError
            return int(value)
        if p.type == BOOL:
            if not isinstance(value, bool | np.bool_):
                raise TypeError
            return bool(value)
        if p.type == STR:
            if not isinstance(value, str):
                raise TypeError
            return value
        if p.type == STRS:
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise TypeError
            items = list(value)
            if not items or not all(isinstance(x, str) and x for x in items):
                raise TypeError
            return items
        if p.type == DOUBLES:
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise TypeError
            items = list(value)
            if not all(_is_number(x) for x in items):
                raise TypeError
            return [float(x) for x in items]
    except (TypeError, ValueError):
        raise ParameterError(p.name, value, f"must be of type {p.type}") from None
    raise AssertionError(p.type)


def _p(name: str, type_: str, default: Any, unit: str, description: str,
       nodes: Iterable[str], **kw: Any) -> Param:
    return Param(name, type_, default, unit, description, frozenset(nodes), **kw)


# Physical constants: the plant simulates them, the controller's model uses them.
_PC = (PLANT, CTRL)
_POS = {"lo": 0.0, "lo_open": True}

SCHEMA: tuple[Param, ...] = (
    # --- the loop -----------------------------------------------------------------------------
    _p("sample_time", DOUBLE, 0.0025, "s", "Control period h (the paper's 2.5 ms).",
       ALL_NODES, lo=1e-4, hi=1.0, read_only=True),
    _p("seed", INT, 0, "", "Seed of every random choice (RNN initial weights, noise).",
       (PLANT, CTRL), lo=0, hi=2**32 - 1, read_only=True),
    _p("timing.mode", STR, "realtime", "", "realtime: the plant steps on a wall timer; lockstep: "
       "it publishes /clock and steps when the voltage for the step has arrived.",
       ALL_NODES, choices=("realtime", "lockstep"), read_only=True),
    _p("timing.compute_delay", INT, -1, "samples", "Samples between the measurement Y(k) and "
       "the sample from which the command computed from it acts: 0 as in the paper (the "
       "command acts at once), 1 for a real-time loop whose answer arrives within the period "
       "and is applied at the next tick; -1 (auto): 1 in a real-time ROS run, else 0 "
       "(params.compute_delay_of). The controller predicts that much further ahead; "
       "the plant (offline and lock-step) applies commands that much later.",
       (PLANT, CTRL), lo=-1, hi=1, read_only=True),
    _p("timing.realtime_priority", INT, 20, "", "ROS nodes in real time: 0 ordinary "
       "scheduling; 1-99 run the node's process SCHED_FIFO at this priority (needs "
       "CAP_SYS_NICE or an rtprio limit; without it a warning with the fix, ordinary "
       "scheduling). Lock-step runs are never FIFO.", (PLANT, TRAJ, CTRL), lo=0, hi=99,
       read_only=True),
    # --- the DMR's physical constants (Table I; 'chosen' where the print is illegible) --------
    _p("dmr.mass", DOUBLE, 20.0, "kg", "Robot mass M (chosen).", _PC, hi=1e4, **_POS),
    _p("dmr.inertia", DOUBLE, 0.5, "kg m^2", "Yaw inertia I (chosen).", _PC, hi=1e4, **_POS),
    _p("dmr.wheel_separation", DOUBLE, 0.25, "m", "Wheel separation L.", _PC, hi=10.0, **_POS),
    _p("dmr.wheel_radius", DOUBLE, 0.08, "m", "Wheel radius r_w.", _PC, hi=2.0, **_POS),
    _p("dmr.inductance", DOUBLES, [0.082, 0.082], "H", "Armature inductance [L_l, L_r].",
       _PC, length=2, hi=10.0, **_POS),
    _p("dmr.resistance", DOUBLES, [1.0, 1.0], "ohm", "Armature resistance [R_l, R_r] (chosen).",
       _PC, length=2, hi=1000.0, **_POS),
    _p("dmr.back_emf", DOUBLES, [0.03, 0.03], "V s/rad", "Back-EMF constant [K_bl, K_br] "
       "(chosen); it sets the no-load speed, hence the plausible speeds.", _PC, length=2,
       lo=1e-4, hi=10.0),
    _p("dmr.torque_constant", DOUBLES, [0.03, 0.03], "N m/A", "Torque constant [K_tl, K_tr] "
       "(chosen).", _PC, length=2, hi=10.0, **_POS),
    _p("dmr.gear_ratio", DOUBLES, [30.0, 30.0], "", "Total gear ratio [N_l, N_r].",
       _PC, length=2, lo=0.1, hi=1e4),
    _p("dmr.force_coulomb", DOUBLES, [4.53, -4.26], "N", "Coulomb (breakaway) force "
       "[f_s+, f_s-]; f_s+ > 0 > f_s-.", _PC, length=2, lo=-1e4, hi=1e4),
    _p("dmr.force_stribeck", DOUBLES, [2.07, -1.76], "N", "Stribeck drop [delta_f+, delta_f-]: "
       "the friction magnitude falls by this much at high speed.", _PC, length=2, lo=-1e4,
       hi=1e4),
    _p("dmr.force_viscous", DOUBLE, 0.47, "N s/m", "Viscous force coefficient C_f.", _PC, lo=0.0,
       hi=1e4),
    _p("dmr.torque_coulomb", DOUBLES, [4.66, -4.38], "N m", "Coulomb torque [tau_s+, tau_s-].",
       _PC, length=2, lo=-1e4, hi=1e4),
    _p("dmr.torque_stribeck", DOUBLES, [1.96, -1.78], "N m", "Stribeck torque drop "
       "[delta_tau+, delta_tau-].", _PC, length=2, lo=-1e4, hi=1e4),
    _p("dmr.torque_viscous", DOUBLE, 0.5, "N m s/rad", "Viscous torque coefficient C_tau.",
       _PC, lo=0.0, hi=1e4),
    _p("dmr.stick_band", DOUBLES, [0.25, 0.25], "m/s, rad/s", "Stick bands [delta_v, delta_w]: "
       "inside them friction balances the applied force up to breakaway.",
       _PC, length=2, hi=100.0, **_POS),
    _p("dmr.stribeck_velocity", DOUBLES, [0.1, 0.1], "m/s, rad/s", "Stribeck velocities "
       "[x1, x2] (chosen).", _PC, length=2, hi=100.0, **_POS),
    _p("dmr.rotor_inertia", DOUBLES, [0.0, 0.0], "kg m^2", "Rotor inertia [J_l, J_r] of each "
       "motor at its shaft; the gear reflects it as a mass N^2 J / r^2 at the wheel (not in "
       "the paper: 0).", _PC, length=2, lo=0.0, hi=10.0),
    # --- the plant simulator / motor driver ---------------------------------------------------
    _p("plant.model", STR, "dmr", "", "Which plant: the DMR (33)-(41), or the NARMA "
       "Examples 1-2 (28)-(32).", (PLANT, CTRL), choices=("dmr", "example1", "example2"),
       read_only=True),
    _p("plant.substeps", INT, 25, "", "Integrator sub-steps inside one sample period "
       "(friction is discontinuous).", (PLANT,), lo=1, hi=10000, read_only=True),
    _p("plant.initial_pose", DOUBLES, [0.0, 0.0, math.pi / 2], "m, m, rad",
       "Initial pose [x, y, theta] in the odom frame.", (PLANT, TRAJ), length=3,
       lo=-1e6, hi=1e6, read_only=True),
    _p("plant.initial_output", DOUBLES, [0.0, 0.0], "", "NARMA examples: Y at k0 = -1, -2, -3 "
       "(Fig. 3 uses [2.5, -2.5]).", (PLANT, CTRL), length=2, lo=-1e6, hi=1e6, read_only=True),
    _p("plant.noise_std", DOUBLES, [0.0, 0.0], "m/s, rad/s", "Std-dev of the measurement "
       "noise DeltaX on [v, w].", (PLANT,), length=2, lo=0.0, hi=100.0),
    _p("plant.supply_voltage", DOUBLE, 24.0, "V", "Motor driver supply: commands beyond "
       "+-this are clipped.", (PLANT,), hi=1000.0, **_POS),
    _p("plant.command_timeout", DOUBLE, 0.05, "s", "Motor driver: with no command for this "
       "long it applies 0 V.", (PLANT, CTRL), hi=10.0, **_POS),
    _p("plant.wait_for_peers", BOOL, True, "", "Start stepping only once a controller "
       "(motor_voltages publisher, wheel_states subscriber) and a trajectory (reference "
       "publisher) are connected; false starts at once (tests, a plant driven by hand).",
       (PLANT,), read_only=True),
    _p("plant.wait_for_odom_subscribers", INT, 0, "", "With plant.wait_for_peers: also wait "
       "until odom has this many subscribers (a recorder that must not miss sample 0).",
       (PLANT,), lo=0, hi=100, read_only=True),
    _p("plant.start_delay", DOUBLE, 0.5, "s", "Once the peers are connected, wait this long "
       "before sample 0, so every other subscriber (a recorder, the run monitor) has "
       "matched too.", (PLANT,), lo=0.0, hi=60.0, read_only=True),
    _p("plant.odom_rate", DOUBLE, 50.0, "Hz", "Rate of the odom topic (the true pose; every "
       "round(1/(rate h))-th sample). 0: every sample.", (PLANT,), lo=0.0, hi=1e4,
       read_only=True),
    # --- the reference ------------------------------------------------------------------------
    _p("reference.shape", STR, "circle", "", "Reference path shape.", (TRAJ,),
       choices=("circle", "line", "figure_eight", "narma"), read_only=True),
    _p("reference.radius", DOUBLE, 3.0, "m", "Circle radius r1 (figure-eight: lobe size).",
       (TRAJ,), hi=1e4, **_POS),
    _p("reference.omega", DOUBLE, 0.496, "rad/s", "Circle angular rate r2 (figure-eight: "
       "phase rate).", (TRAJ,), hi=100.0, **_POS),
    _p("reference.speed", DOUBLE, 1.0, "m/s", "Line speed.", (TRAJ,), hi=100.0, **_POS),
    _p("reference.ramp_time", DOUBLE, 3.0, "s", "Smooth ramp from rest; 0 gives the paper's "
       "step.", (TRAJ, CTRL), lo=0.0, hi=3600.0),
    # --- the controller -----------------------------------------------------------------------
    _p("controller.type", STR, "arnnedvsc", "", "Control law; excitation: the open-loop "
       "identification experiment (excitation.*, docs/identification.md).", (CTRL,),
       choices=("arnnedvsc", "dvsc", "pi", "excitation"), read_only=True),
    _p("controller.mode", STR, "causal", "", "causal: predict the unmeasured Y(k+1) (a real "
       "robot); paper: compute U(k-2) after Y(k-1) is known (NARMA simulations only).",
       (CTRL,), choices=("causal", "paper"), read_only=True),
    _p("controller.nominal_form", STR, "exact", "", "DMR nominal model: the printed Euler "
       "(42)-(44) in its exact form or its printed truncation, valid while L/R >> "
       "sample_time; zoh, the motors and body discretised exactly over the sample time (any "
       "motor); reduced, the body alone with the current algebraic (L/R << sample_time).",
       (CTRL,), choices=("exact", "truncated", "zoh", "reduced"), read_only=True),
    _p("controller.voltage_limit", DOUBLE, 24.0, "V", "Saturation of each voltage (1e6: "
       "none, for analysis).", (CTRL,), hi=1e6, **_POS),
    _p("controller.input_timeout", DOUBLE, 0.05, "s", "Hold the last voltage this long "
       "without fresh state/reference, then command 0 V.", (CTRL,), hi=10.0, **_POS),
    _p("surface.h1", DOUBLES, [0.2, 0.2], "", "diag H1 of the switching surface (4).",
       (CTRL,), length=2, lo=-10.0, hi=10.0),
    _p("surface.h2", DOUBLES, [-0.01, -0.01], "", "diag H2 of the switching surface (4).",
       (CTRL,), length=2, lo=-10.0, hi=10.0),
    _p("surface.t1", DOUBLES, [1.0, 1.0], "", "diag T1 (nonsingular).", (CTRL,), length=2,
       lo=-1e3, hi=1e3),
    _p("surface.t2", DOUBLES, [-0.9, -0.9], "", "diag T2, |t2/t1| < 1.", (CTRL,), length=2,
       lo=-1e3, hi=1e3),
    _p("dvsc.alpha", DOUBLE, 0.001, "", "Bound alpha on ||Delta1||_F (8).", (CTRL,),
       lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    _p("dvsc.mu", DOUBLE, 0.003, "", "Convergence rate mu; gamma = 1 - mu(1+a)^2/(1-a)^2.",
       (CTRL,), lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    _p("dvsc.beta", DOUBLE, 0.005, "", "Bound beta on ||Delta2|| (DVSC).", (CTRL,), hi=1e3, **_POS),
    _p("dvsc.c1", DOUBLE, 1.1, "", "Switching gain (15): position in (xi1, xi2).", (CTRL,),
       lo=0.0, hi=2.0, lo_open=True),
    _p("dvsc.c2", DOUBLE, 0.98, "", "Switching gain (15): depth of the exponential.", (CTRL,),
       lo=0.0, hi=1.0, lo_open=True),
    _p("dvsc.c3", DOUBLE, 400.0, "", "Switching gain (15): rate of the exponential in ||S||.",
       (CTRL,), hi=1e6, **_POS),
    _p("dvsc.gain_form", STR, "shifted", "", "shifted: xi = xi1 + c1 r f (equations.md); "
       "literal: xi = g1 + c1 r f as printed.", (CTRL,), choices=("shifted", "literal")),
    _p("arnn.beta_tilde", DOUBLE, 0.005, "", "Bound on the residual uncertainty after "
       "learning (ARNNEDVSC).", (CTRL,), hi=1e3, **_POS),
    _p("arnn.neurons", INT, 6, "", "Hidden neurons m of the RNN.", (CTRL,), lo=1, hi=256,
       read_only=True),
    _p("arnn.rho", DOUBLE, 1.0, "", "Activation slope: phi(s) = tanh(rho s).", (CTRL,), hi=1e3,
       **_POS),
    _p("arnn.bias", DOUBLE, 1.0, "", "Bias input b of the RNN.", (CTRL,), lo=-100.0, hi=100.0),
    _p("arnn.w2_init_scale", DOUBLE, 0.1, "", "Std-dev of the random initial W2 (must not be "
       "0, else nothing learns).", (CTRL,), hi=100.0, **_POS, read_only=True),
    _p("arnn.kappa", DOUBLE, 0.5, "", "Projection constant kappa (20).", (CTRL,), lo=0.0,
       hi=1e3),
    _p("arnn.gamma", DOUBLES, [0.001, 0.002, 0.004, 0.0005], "", "Learning rates "
       "[gamma1..gamma4].", (CTRL,), length=4, hi=10.0, **_POS),
    _p("arnn.eta", DOUBLES, [0.15, 0.15, 0.15, 0.15], "", "e-modification rates "
       "[eta1..eta4].", (CTRL,), length=4, lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    _p("arnn.ns1", DOUBLE, 1.0, "", "||S|| above which learning is off (sigma = 0).", (CTRL,),
       hi=1e6, **_POS),
    _p("arnn.ns2", DOUBLE, 0.9, "", "||S|| below which learning is fully on (sigma = 1).",
       (CTRL,), hi=1e6, **_POS),
    # --- beyond the paper: the robot-ready loop (core/robot_loop.py; docs/design-notes.md) -----
    # Every one of these is off (or neutral) at its default, so the paper presets reproduce the
    # paper exactly; config/dmr_robot.yaml turns them on.
    _p("robot.feedback", STR, "measured", "", "What the law is closed around. measured: the "
       "measured Y (the paper). model: internal-model control: the law drives the nominal "
       "model's output (plus the network's learned correction), and the filtered difference "
       "between the measurement and that model output shifts the reference (smooth, "
       "noise-tolerant feedback; see docs/design-notes.md).", (CTRL,),
       choices=("measured", "model"), read_only=True),
    _p("robot.filter_time_constant", DOUBLE, 0.1, "s", "robot.feedback model: time constant "
       "of the critically damped second-order filter on the model error (the feedback "
       "bandwidth; larger is smoother and slower).", (CTRL,), lo=0.005, hi=10.0, read_only=True),
    _p("robot.input_hold", DOUBLE, 0.0, "", "DMR: solve the equivalent control as if this "
       "fraction of the new input were also the previous one (F2bar + lambda D3). The "
       "regressor form (42) has a zero near -0.97 that the paper's one-step inverse (0) "
       "cancels, leaving a lightly damped alternating input; 1 keeps it.", (CTRL,), lo=0.0,
       hi=1.0, read_only=True),
    _p("robot.surface_decay", DOUBLE, 1.0, "", "The equivalent control aims at S(k') = "
       "lambda S(k'-d) (a linear reaching law): 1 holds S as the paper's (7) does, so only "
       "U_sw reduces it, and only outside S* (a steady error E = S (1 - h1 - h2)/(t1 + t2) "
       "remains); < 1 drives S to 0 smoothly.", (CTRL,), lo=0.0, hi=1.0, read_only=True),
    _p("robot.switching_scale", DOUBLE, 1.0, "", "Multiplies the switching control U_sw "
       "(9)/(23): 1 is the paper's; smaller values soften the start-up bang, 0 removes it.",
       (CTRL,), lo=0.0, hi=1.0, read_only=True),
    _p("robot.friction_band", DOUBLES, [0.0, 0.0], "m/s, rad/s", "The controller's model "
       "only: inside |v| < band (and |w|) the nominal slip friction (40), which jumps by "
       "2 f_s at rest, is replaced by the straight line through 0 that meets it at the band "
       "edges. A one-step inverse of the jump bangs the supply at start-up. [0, 0]: the "
       "paper's model.", (CTRL,), length=2, lo=0.0, hi=10.0, read_only=True),
    _p("robot.estimator_time_constant", DOUBLE, 0.0, "s", "Velocity estimator: first-order "
       "low-pass on the measured [v, w] before the law (encoder rates are quantised); 0: "
       "none.", (CTRL,), lo=0.0, hi=1.0, read_only=True),
    _p("robot.learning_law", STR, "paper", "", "How the network learns. paper: the "
       "Lyapunov laws (17)-(21) driven by S(k-d), with Psi (27) in the control; innovation: "
       "normalised gradient descent of the network's estimate on the model error (with "
       "robot.feedback model), Psi off.", (CTRL,), choices=("paper", "innovation"),
       read_only=True),
    _p("robot.input_scale", DOUBLES, [1.0, 1.0, 1.0, 1.0], "m/s, rad/s, V, V", "The network "
       "input x = [Y(k-1); U(k-d-1); b] is divided by these per element (volts and m/s "
       "differ by 100x); [1, 1, 1, 1] is the paper's raw x.", (CTRL,), length=4, lo=1e-6,
       hi=1e6, read_only=True),
    _p("robot.learn_when_saturated", BOOL, True, "", "false: freeze the network while a "
       "command is saturated (the model error then is the clipping, not the plant).",
       (CTRL,), read_only=True),
    _p("robot.learn_in_stick_band", BOOL, True, "", "false: no learning on a channel (v or "
       "w) whose measured rate is inside its stick band (dmr.stick_band), where the true "
       "friction is set-valued and stick-slip makes the model error noise.", (CTRL,),
       read_only=True),
    _p("robot.learning_filter_time_constant", DOUBLE, 0.1, "s", "robot.learning_law "
       "innovation: the one-step model error the network learns is computed on the measured "
       "Y and the inputs through the same first-order low-pass of this time constant (it "
       "commutes with the model's linear part, so it removes encoder noise without bias).",
       (CTRL,), lo=0.0025, hi=10.0, read_only=True),
    _p("robot.learning_noise_level", DOUBLES, [0.0, 0.0], "m/s, rad/s", "robot.learning_law "
       "innovation: per channel, the learning step is scaled by 1 / (1 + (v / s^2)^2), v the "
       "running mean over 0.2 s of half the squared sample-to-sample change of the one-step "
       "model error (the variance of white noise; ~0 for a bias, a drift or a step): full "
       "rate for a model error or a disturbance, almost none for encoder noise. [0, 0]: "
       "unscaled.", (CTRL,),
       length=2, lo=0.0, hi=100.0, read_only=True),
    _p("robot.model_correction_time_constant", DOUBLE, 0.0, "s", "robot.feedback model: "
       "the model's state is pulled to the robot's, at this time constant, by the part of "
       "the model error faster than robot.model_correction_slow_time_constant (target and "
       "model move together, so the move itself does not act on the command). Without it "
       "the model runs open loop and an offset from an event it does not know (a wheel "
       "slip, a breakaway) decays only at its mechanical rate. 0: none.", (CTRL,),
       lo=0.0, hi=10.0, read_only=True),
    _p("robot.model_correction_slow_time_constant", DOUBLE, 0.1, "s", "The part of the "
       "model error slower than this is left to the filter (its unit gain at rest removes a "
       "constant model error; moving it into the model would leave a steady-state error).",
       (CTRL,), lo=0.0025, hi=100.0, read_only=True),
    _p("pose_loop.enabled", BOOL, False, "", "Outer kinematic loop (Kanayama et al. 1990): "
       "turn the pose error into the [v_d, w_d] the inner law tracks. The pose is the "
       "wheel odometry (the measured rates integrated), the desired pose the reference "
       "rates integrated from the same start.", (CTRL,), read_only=True),
    _p("pose_loop.k_x", DOUBLE, 2.0, "1/s", "Kanayama gain on the along-track error.",
       (CTRL,), lo=0.0, hi=100.0, read_only=True),
    _p("pose_loop.k_y", DOUBLE, 4.0, "1/m^2", "Kanayama gain on the cross-track error.",
       (CTRL,), lo=0.0, hi=1000.0, read_only=True),
    _p("pose_loop.k_theta", DOUBLE, 3.0, "1/m", "Kanayama gain on the heading error.",
       (CTRL,), lo=0.0, hi=100.0, read_only=True),
    # --- overload: holds, stalls and their recovery (docs/ros.md) -----------------------------
    _p("pose_loop.speed_limit", DOUBLE, 0.0, "", "Bound of the pose loop's correction: "
       "it is scaled so that no wheel runs faster than this fraction of its no-load speed "
       "at controller.voltage_limit (or than the reference itself asks); a large pose error "
       "is closed at a speed the motors can give, never at full voltage. 0: unbounded.",
       (CTRL,), lo=0.0, hi=1.0, read_only=True),
    _p("controller.hold_recovery", BOOL, False, "", "Real time: after the robot was held "
       "(a stall longer than plant.command_timeout, when the driver applied 0 V), the law "
       "restarts from the measured state instead of replaying the samples it missed, and a "
       "timed path's progress follows the robot's own along the path while it is held, then "
       "returns to full pace over reference.ramp_time (a path does not run away from a "
       "braked robot). false: the paper's timing.", (CTRL,), read_only=True),
    _p("plant.encoder_counts", INT, 0, "counts/rev", "Wheel encoders: wheel angles quantised "
       "to 2 pi / N and the rates the driver derives from them (difference over one "
       "period); 0: exact rates.", (PLANT,), lo=0, hi=10_000_000, read_only=True),
    # --- the PI baseline (controller.type: pi; core/baseline.py) ------------------------------
    _p("pi.kp", DOUBLE, 0.1, "V s/rad", "Wheel PI proportional gain, volts per rad/s of "
       "wheel-rate error (NARMA: per unit of output error).", (CTRL,), lo=0.0, hi=1e4),
    _p("pi.ki", DOUBLE, 3.0, "V/rad", "Wheel PI integral gain, volts per rad of integrated "
       "wheel-rate error.", (CTRL,), lo=0.0, hi=1e5),
    _p("pi.kaw", DOUBLE, 30.0, "1/s", "Back-calculation anti-windup gain (1/T_t).", (CTRL,),
       lo=0.0, hi=1e5),
    _p("pi.anti_windup", STR, "back_calculation", "", "Anti-windup: back-calculation, "
       "conditional integration, or none (plain integrator).", (CTRL,),
       choices=("back_calculation", "conditional", "none")),
    _p("pi.feedforward", STR, "back_emf", "", "Voltage feed-forward: the motors' back-EMF "
       "K_b N phi_ref at the reference wheel rates, or none.", (CTRL,),
       choices=("back_emf", "none")),
    # --- the identification experiment (controller.type: excitation; core/excitation.py) -----
    _p("excitation.max_voltage", DOUBLE, 12.0, "V", "Largest voltage of the sequence (its "
       "levels are fractions of it); at most controller.voltage_limit.", (CTRL,), hi=1000.0,
       **_POS, read_only=True),
    _p("excitation.max_speed", DOUBLE, 3.0, "m/s", "Safety: a measured wheel rim speed "
       "|v +- L w/2| above this ends the experiment at 0 V.", (CTRL,), hi=100.0, **_POS,
       read_only=True),
    _p("excitation.max_duration", DOUBLE, 60.0, "s", "The sequence fills this time; past it "
       "the experiment ends at 0 V.", (CTRL,), hi=3600.0, **_POS, read_only=True),
    _p("excitation.chirp", BOOL, True, "", "End the sequence with a chirp of both wheels "
       "(0.4-8 Hz; false: 0 V instead).", (CTRL,), read_only=True),
    # --- plant scenarios (core/scenarios.py): the true plant only, never the nominal model --
    _p("plant.scenario", STR, "nominal", "", "Robustness scenario of the true plant: "
       "nominal; mismatch (scenario.*_scale from the start); floor_change (friction x "
       "scenario.floor_friction_scale from scenario.floor_time); noise (scenario.noise_std); "
       "disturbance (a force/torque pulse); slip (wheel traction limit, encoder odometry); "
       "payload (+scenario.payload_mass from scenario.payload_time); timing (a command "
       "acts scenario.extra_delay samples late, scenario.command_loss of them lost); "
       "uncertainty (NARMA only: scenario.uncertainty_scale x the paper's).", (PLANT,),
       choices=("nominal", "mismatch", "floor_change", "noise", "disturbance", "slip",
                "payload", "timing", "uncertainty"), read_only=True),
    _p("scenario.mass_scale", DOUBLE, 1.0, "", "mismatch: true mass / dmr.mass.", (PLANT,),
       read_only=True, hi=100.0, **_POS),
    _p("scenario.inertia_scale", DOUBLE, 1.0, "", "mismatch: true inertia / dmr.inertia.",
       (PLANT,), read_only=True, hi=100.0, **_POS),
    _p("scenario.friction_scale", DOUBLE, 1.0, "", "mismatch: every friction constant "
       "(Coulomb, Stribeck drop, viscous; force and torque) x this.", (PLANT,),
       read_only=True, lo=0.0, hi=100.0),
    *(_p(f"scenario.{name}_scale", DOUBLE, 1.0, "", f"mismatch: true dmr.{name} / the "
         "model's (both sides).", (PLANT,), read_only=True, hi=100.0, **_POS)
      for name in ("inductance", "back_emf", "torque_constant", "gear_ratio", "wheel_radius",
                   "wheel_separation", "stick_band", "stribeck_velocity", "rotor_inertia")),
    _p("scenario.resistance_scale", DOUBLE, 1.0, "", "mismatch: true armature resistance / "
       "dmr.resistance.", (PLANT,), read_only=True, hi=100.0, **_POS),
    _p("scenario.floor_time", DOUBLE, 7.5, "s", "floor_change: the friction changes from the "
       "period starting at round(this / h) h.", (PLANT,), read_only=True, lo=0.0,
       hi=86400.0),
    _p("scenario.floor_friction_scale", DOUBLE, 2.0, "", "floor_change: every friction "
       "constant x this from scenario.floor_time on.", (PLANT,), read_only=True, lo=0.0,
       hi=100.0),
    _p("scenario.noise_std", DOUBLES, [0.005, 0.005], "m/s, rad/s", "noise: std of the "
       "measurement noise on [v, w] (in quadrature with plant.noise_std).", (PLANT,),
       length=2, lo=0.0, hi=100.0, read_only=True),
    _p("scenario.disturbance_start", DOUBLE, 6.0, "s", "disturbance: pulse start.", (PLANT,),
       read_only=True, lo=0.0, hi=86400.0),
    _p("scenario.disturbance_length", DOUBLE, 1.0, "s", "disturbance: pulse length.",
       (PLANT,), read_only=True, lo=0.0, hi=86400.0),
    _p("scenario.disturbance_force", DOUBLE, 15.0, "N", "disturbance: external force on the "
       "body during the pulse.", (PLANT,), read_only=True, lo=-1e4, hi=1e4),
    _p("scenario.disturbance_torque", DOUBLE, 3.0, "N m", "disturbance: external torque on "
       "the body during the pulse.", (PLANT,), read_only=True, lo=-1e4, hi=1e4),
    _p("scenario.traction_force", DOUBLE, 30.0, "N", "slip: the most force one wheel "
       "transmits to the ground (mu x its normal load); 1e6: no slip.", (PLANT,),
       read_only=True, hi=1e6, **_POS),
    _p("scenario.payload_mass", DOUBLE, 10.0, "kg", "payload: mass added to the body (at "
       "its centre: the inertia is unchanged).", (PLANT,), read_only=True, lo=0.0, hi=1000.0),
    _p("scenario.payload_time", DOUBLE, 7.5, "s", "payload: the mass is added from the "
       "period starting at round(this / h) h.", (PLANT,), read_only=True, lo=0.0,
       hi=86400.0),
    _p("scenario.extra_delay", INT, 1, "samples", "timing: every command acts this many "
       "samples later than the controller expects.", (PLANT,), read_only=True, lo=0, hi=100),
    _p("scenario.command_loss", DOUBLE, 0.05, "", "timing: the fraction of commands lost "
       "(the driver holds the last one it received).", (PLANT,), read_only=True, lo=0.0,
       hi=1.0),
    _p("scenario.uncertainty_scale", DOUBLE, 1.0, "", "uncertainty (NARMA): true plant = "
       "nominal + this x (the paper's Delta f, Omega); 0 = the nominal model, 1 = the "
       "paper's.", (PLANT,), read_only=True, lo=0.0, hi=100.0),
    # --- the real robot (docs/real-robot.md): wheels, cmd_vel, odometry, hardware, watchdog ----
    _p("left_wheel_names", STRS, ["left_wheel_joint"], "", "Joint names of the robot's left "
       "wheels (REP-103: the robot's own left, seen from behind), as in diff_drive_controller; "
       "several: their mean. The simulator and the fake robot publish the first one.",
       (PLANT, CTRL, ROBOT, ODOMETRY, FAKE), read_only=True),
    _p("right_wheel_names", STRS, ["right_wheel_joint"], "", "Joint names of the robot's "
       "right wheels (REP-103).", (PLANT, CTRL, ROBOT, ODOMETRY, FAKE), read_only=True),
    _p("reference.source", STR, "trajectory", "", "The robot controller's reference: "
       "trajectory (the paper's path, reference.shape, from the node's start) or cmd_vel "
       "(velocity commands, e.g. Nav2 or a teleop, through the linear.x/angular.z limits).",
       (ROBOT,), choices=("trajectory", "cmd_vel"), read_only=True),
    _p("cmd_vel.stamped", BOOL, True, "", "cmd_vel is geometry_msgs/TwistStamped "
       "(diff_drive_controller's Jazzy input); false: geometry_msgs/Twist (Nav2's Jazzy "
       "default, enable_stamped_cmd_vel false), taken as stamped now.", (ROBOT,),
       read_only=True),
    _p("cmd_vel_timeout", DOUBLE, 0.5, "s", "A command older than this (by its stamp; a "
       "zero stamp is the time it arrived) brakes to 0 within the deceleration limits; a "
       "message already this old when it arrives is ignored. 0: no timeout.", (ROBOT,),
       lo=0.0, hi=60.0),
    *(_p(f"{axis}.{kind}", DOUBLE, 0.0, unit, f"{what} of the commanded {name} "
         f"(diff_drive_controller's {axis}.{kind}; symmetric in both directions). 0: no "
         "limit.", (ROBOT,), lo=0.0, hi=1e4)
      for axis, name, u in (("linear.x", "speed v", "m"), ("angular.z", "turn rate w", "rad"))
      for kind, what, unit in (("max_velocity", "Largest magnitude", f"{u}/s"),
                               ("max_acceleration", "Largest rise of the magnitude",
                                f"{u}/s^2"),
                               ("max_deceleration", "Largest fall of the magnitude (braking)",
                                f"{u}/s^2"),
                               ("max_jerk", "Largest change of the acceleration",
                                f"{u}/s^3"))),
    _p("cmd_vel.stop_speed", DOUBLE, 0.01, "m/s", "With the limited command at 0, the "
       "robot is at rest below this wheel speed (|v| + L/2 |w|): 0 is commanded and the law "
       "restarts from rest at the next command.", (ROBOT,), lo=0.0, hi=10.0),
    _p("hardware.state_topic", STR, "/joint_states", "", "sensor_msgs/JointState of the "
       "wheels (joint_state_broadcaster's).", (ROBOT, ODOMETRY, FAKE), read_only=True),
    _p("hardware.feedback", STR, "velocity", "", "Which JointState field gives the wheel "
       "rates: velocity, or position (differenced over the states' own stamps).",
       (ROBOT, ODOMETRY), choices=("velocity", "position"), read_only=True),
    _p("hardware.command_topic", STR, "/wheel_controller/commands", "", "std_msgs/"
       "Float64MultiArray for a forward_command_controller (/<controller>/commands), one value "
       "per joint of hardware.command_joints.", (ROBOT, FAKE, WATCHDOG), read_only=True),
    _p("hardware.command_joints", STRS, ["left_wheel_joint", "right_wheel_joint"], "",
       "The forward_command_controller's joints, in its order; each must be one of "
       "left_wheel_names or right_wheel_names.", (ROBOT, FAKE), read_only=True),
    _p("hardware.command_scale", DOUBLE, 1.0, "1/V", "Command value per volt of the law: "
       "1 for a voltage interface, 1/supply for a duty cycle in [-1, 1].", (ROBOT, FAKE),
       lo=1e-6, hi=1e3, read_only=True),
    _p("hardware.command_limit", DOUBLE, 0.0, "", "Clip each command value to +-this "
       "(a duty cycle: 1). 0: none beyond controller.voltage_limit.", (ROBOT,), lo=0.0,
       hi=1e6, read_only=True),
    _p("odometry.odom_frame_id", STR, "odom", "", "Odometry's frame (header.frame_id).",
       (ODOMETRY,), read_only=True),
    _p("odometry.base_frame_id", STR, "base_link", "", "The robot's frame (child_frame_id).",
       (ODOMETRY,), read_only=True),
    _p("odometry.tf_frame_prefix_enable", BOOL, True, "", "Prefix both frame ids with "
       "odometry.tf_frame_prefix (empty: the node's namespace) and '/'.", (ODOMETRY,),
       read_only=True),
    _p("odometry.tf_frame_prefix", STR, "", "", "The frame prefix; empty: the namespace.",
       (ODOMETRY,), read_only=True),
    _p("odometry.pose_covariance_diagonal", DOUBLES, [0.0] * 6, "", "Diagonal of the pose "
       "covariance (x, y, z, roll, pitch, yaw).", (ODOMETRY,), length=6, lo=0.0, hi=1e9,
       read_only=True),
    _p("odometry.twist_covariance_diagonal", DOUBLES, [0.0] * 6, "", "Diagonal of the twist "
       "covariance.", (ODOMETRY,), length=6, lo=0.0, hi=1e9, read_only=True),
    _p("odometry.publish_rate", DOUBLE, 50.0, "Hz", "Rate of odom and of the TF.",
       (ODOMETRY,), lo=0.1, hi=1000.0, read_only=True),
    _p("odometry.enable_odom_tf", BOOL, True, "", "Also publish TF odom -> base_link on /tf "
       "(needs tf2_msgs: a ROS install, or the ros-jazzy-tf2-msgs wheel).", (ODOMETRY,),
       read_only=True),
    _p("odometry.open_loop", BOOL, False, "", "Integrate the commanded velocity "
       "(the robot controller's limited cmd_vel, robot_controller/limited_cmd_vel) instead "
       "of the wheels.", (ODOMETRY,), read_only=True),
    _p("odometry.wheel_separation_multiplier", DOUBLE, 1.0, "", "Correction of "
       "dmr.wheel_separation for odometry.", (ODOMETRY,), lo=0.5, hi=2.0, read_only=True),
    _p("odometry.left_wheel_radius_multiplier", DOUBLE, 1.0, "", "Correction of "
       "dmr.wheel_radius for the left wheels.", (ODOMETRY,), lo=0.5, hi=2.0, read_only=True),
    _p("odometry.right_wheel_radius_multiplier", DOUBLE, 1.0, "", "Correction of "
       "dmr.wheel_radius for the right wheels.", (ODOMETRY,), lo=0.5, hi=2.0, read_only=True),
    _p("fake_robot.state_rate", DOUBLE, 100.0, "Hz", "Rate of its /joint_states.", (FAKE,),
       lo=1.0, hi=1000.0, read_only=True),
    _p("fake_robot.jitter", DOUBLE, 0.1, "", "Each state period is 1/state_rate times a "
       "uniform factor in [1 - jitter, 1 + jitter].", (FAKE,), lo=0.0, hi=0.5,
       read_only=True),
    _p("fake_robot.loss", DOUBLE, 0.0, "", "Probability that a joint state is not published "
       "(a lost sample).", (FAKE,), lo=0.0, hi=0.9, read_only=True),
    _p("watchdog.timeout", DOUBLE, 0.05, "s", "No command from the controller for this long: "
       "the watchdog publishes 0 on hardware.command_topic and holds it (republishes every "
       "timeout/2) until commands return.", (WATCHDOG,), lo=0.005, hi=10.0),
    _p("watchdog.joints", INT, 2, "", "Values in the watchdog's zero command (the "
       "forward_command_controller's joints).", (WATCHDOG,), lo=1, hi=64, read_only=True),
    # --- the offline run ----------------------------------------------------------------------
    _p("sim.duration", DOUBLE, 15.0, "s", "Length of an offline or launched run "
       "(NARMA examples: steps x sample_time); 0: the ROS nodes run until stopped.",
       (PLANT,), lo=0.0, hi=86400.0),
    # --- the recorder (nodes/recorder.py; docs/bags.md) ---------------------------------------
    _p("recorder.output", STR, "", "", "Bag directory to create (must not exist); empty: "
       "arnnedvsc_<date>-<time> in the working directory.", (REC,), read_only=True),
    _p("recorder.topics", STR, "wheel_states,motor_voltages,reference,reference_path,odom,"
       "ground_truth/odom,controller/state,plant/epoch,/diagnostics,/clock,"
       "/parameter_events,/rosout", "",
       "Comma-separated topics to record; relative names follow the namespace.", (REC,),
       read_only=True),
    _p("recorder.all_topics", BOOL, False, "", "Also record every other topic that appears "
       "(like ros2 bag record -a).", (REC,), read_only=True),
    _p("recorder.discovery_period", DOUBLE, 0.5, "s", "How often to look for new topics.",
       (REC,), read_only=True, hi=60.0, **_POS),
    _p("recorder.compression", STR, "none", "", "MCAP chunk compression.", (REC,),
       choices=("none", "zstd", "lz4"), read_only=True),
    _p("recorder.split_size", INT, 0, "bytes", "Start a new .mcap file beyond this size "
       "(0: never; else at least 1024).", (REC,), lo=0, hi=2**53, read_only=True),
    _p("recorder.split_duration", DOUBLE, 0.0, "s", "Start a new .mcap file after this much "
       "message time (0: never).", (REC,), lo=0.0, hi=86400.0, read_only=True),
    _p("recorder.flush_interval", DOUBLE, 0.25, "s", "Hand the open chunk to the OS this "
       "often: the most a SIGKILL can lose.", (REC,), read_only=True, hi=60.0, **_POS),
    _p("recorder.queue_depth", INT, 1000, "", "Depth of each (reliable, keep-last) "
       "subscription queue.", (REC,), lo=1, hi=1000000, read_only=True),
    _p("recorder.params_from_nodes", BOOL, True, "", "Ask plant_simulator, trajectory and "
       "controller for their parameters (get_parameters) and store the merged set in the bag.",
       (REC,), read_only=True),
)

BY_NAME: dict[str, Param] = {p.name: p for p in SCHEMA}


def defaults() -> dict[str, Any]:
    """Every parameter at its default."""
    return {p.name: (list(p.default) if isinstance(p.default, list) else p.default) for p in SCHEMA}


def compute_delay_of(values: Mapping[str, Any], ros: bool = False) -> int:
    """The effective ``timing.compute_delay``, decided here only: an explicit 0 or 1 as given;
    -1 (auto) is 1 for the ROS nodes in real time (a motor driver applies the answer to Y(k)
    at the next tick; the law predicts one step more, which keeps that loop stable), else 0
    (offline, lock-step, paper mode: the paper's timing)."""
    delay = int(values["timing.compute_delay"])
    if delay >= 0:
        return delay
    realtime = ros and values["timing.mode"] == "realtime"
    return 1 if realtime and values["controller.mode"] != "paper" else 0


def for_node(node: str) -> tuple[Param, ...]:
    """The parameters a node may use (the docs' nodes column; the recorder asks for these)."""
    uses = USES.get(node, frozenset({node}))
    return tuple(p for p in SCHEMA if uses & p.nodes)


# The controller's law-specific groups: a node declares a group only if its law uses it, so
# ``pi.kp`` cannot be set, to no effect, on a controller that runs ARNNEDVSC.
_LAW_GROUPS = {"pi.": ("pi",), "arnn.": ("arnnedvsc",), "dvsc.": ("dvsc", "arnnedvsc"),
               "surface.": ("dvsc", "arnnedvsc"), "excitation.": ("excitation",)}


def declared_by(node: str, controller_type: str) -> tuple[Param, ...]:
    """The parameters ``node`` declares: those it uses with this ``controller.type``."""
    def used(p: Param) -> bool:
        if CTRL not in USES.get(node, frozenset({node})):
            return True
        group = next((g for g in _LAW_GROUPS if p.name.startswith(g)), None)
        return group is None or controller_type in _LAW_GROUPS[group]
    return tuple(p for p in for_node(node) if used(p))


# A measured or desired speed beyond this many times the no-load speed is not physical (noise
# and slip included): such a message is dropped like a NaN, before it reaches the law.
PLAUSIBLE_SPEED_FACTOR = 5.0


def plausible_wheel_rate(values: Mapping[str, Any], voltage: str = "controller.voltage_limit"
                         ) -> float:
    """The largest plausible wheel rate [rad/s]: PLAUSIBLE_SPEED_FACTOR x the no-load rate
    V / (K_b N) of the faster motor at the ``voltage`` parameter's value."""
    no_load = max(values[voltage] / (kb * n) for kb, n in
                  zip(values["dmr.back_emf"], values["dmr.gear_ratio"], strict=True))
    return PLAUSIBLE_SPEED_FACTOR * no_load


def plausible_body_rates(values: Mapping[str, Any]) -> tuple[float, float]:
    """The largest plausible |v| [m/s] and |w| [rad/s] (both wheels at the plausible rate)."""
    wheel = plausible_wheel_rate(values) * values["dmr.wheel_radius"]
    return wheel, 2.0 * wheel / values["dmr.wheel_separation"]


def schur_roots(h1: float, h2: float) -> np.ndarray:
    """Roots of z^2 - h1 z - h2, the characteristic polynomial of the surface (4) with d = 2."""
    return np.roots([1.0, -h1, -h2])


def gamma_of(alpha: float, mu: float) -> float:
    """gamma = 1 - mu (1+alpha)^2 / (1-alpha)^2 (Theorem 1)."""
    return 1.0 - mu * (1.0 + alpha) ** 2 / (1.0 - alpha) ** 2


def s_star(alpha: float, mu: float, beta: float) -> float:
    """S* = 2 (1+alpha) beta / ((1-alpha) gamma): the DVSC convergent set radius (14)."""
    return 2.0 * (1.0 + alpha) * beta / ((1.0 - alpha) * gamma_of(alpha, mu))


def surface_lines(values: Mapping[str, Any]) -> dict[str, float]:
    """The levels plotted with ||S||: S* (14), and n_s1, n_s2 for ARNNEDVSC (shared by the
    offline run's plots and the analysis of a bag, so both draw the same lines)."""
    beta = values["arnn.beta_tilde"] if values["controller.type"] == "arnnedvsc" \
        else values["dvsc.beta"]
    lines = {"S*": s_star(values["dvsc.alpha"], values["dvsc.mu"], beta)}
    if values["controller.type"] == "arnnedvsc":
        lines.update({"n_s1": values["arnn.ns1"], "n_s2": values["arnn.ns2"]})
    return lines


def validate(values: Mapping[str, Any], changed: Iterable[str] | None = None
             ) -> dict[str, Any]:
    """Check every parameter and every rule between them; return the cleaned full set.

    ``values`` may be partial: missing names take their defaults. Unknown names are an error.
    Raises :class:`ParameterError` naming the parameter, its value and the rule broken; a rule
    between parameters is told on the first of ``changed`` it involves (default: the names
    given), so a live change of ``arnn.ns1`` is refused naming ``arnn.ns1``.
    """
    for name in values:
        if name not in BY_NAME:
            raise ParameterError(name, values[name], "unknown parameter (see docs/parameters.md)")
    v = defaults()
    for name, value in values.items():
        v[name] = BY_NAME[name].check(value)
    try:
        _check_rules(v)
    except ParameterError as exc:
        raise exc.naming(list(values) if changed is None else list(changed)) from None
    return v


# Offline runs preallocate every sample (core/simulate.py): bound the count, so a typo such
# as sample_time 1e-9 is refused in one line instead of a MemoryError.
MAX_STEPS = 4_000_000  # 2.8 h at 400 Hz, about 1 GB of offline trace


def _check_rules(v: Mapping[str, Any]) -> None:
    for i, (t1, t2) in enumerate(zip(v["surface.t1"], v["surface.t2"], strict=True)):
        if t1 == 0.0:
            raise ParameterError("surface.t1", v["surface.t1"], "T1 must be nonsingular (no 0)")
        if abs(t2 / t1) >= 1.0:
            raise ParameterError("surface.t2", v["surface.t2"],
                                 f"|t2/t1| < 1 is required (element {i}: {abs(t2 / t1):.4g})",
                                 {"surface.t1": v["surface.t1"]})
    for i, (h1, h2) in enumerate(zip(v["surface.h1"], v["surface.h2"], strict=True)):
        r = float(np.max(np.abs(schur_roots(h1, h2))))
        if r >= 1.0:
            raise ParameterError("surface.h1", v["surface.h1"],
                                 f"H must be Schur stable: roots of z^2 - h1 z - h2 inside the "
                                 f"unit circle (element {i}: largest |root| {r:.4g})",
                                 {"surface.h2": v["surface.h2"]})
    a, mu = v["dvsc.alpha"], v["dvsc.mu"]
    if not 0.0 < gamma_of(a, mu) < 1.0:
        raise ParameterError("dvsc.mu", mu, f"0 < gamma < 1 needs mu < (1-alpha)^2/(1+alpha)^2 "
                             f"= {(1 - a) ** 2 / (1 + a) ** 2:.6g}", {"dvsc.alpha": a})
    sd = s_star(a, mu, v["arnn.beta_tilde"])
    if not v["arnn.ns1"] > v["arnn.ns2"] > sd:
        raise ParameterError("arnn.ns2", v["arnn.ns2"],
                             f"n_s1 > n_s2 > S* is required (S* = {sd:.6g})",
                             {"arnn.ns1": v["arnn.ns1"], "arnn.beta_tilde": v["arnn.beta_tilde"],
                              "dvsc.alpha": a, "dvsc.mu": mu})
    for name in ("dmr.force_coulomb", "dmr.torque_coulomb"):
        pos, neg = v[name]
        if not pos > 0.0 > neg:
            raise ParameterError(name, v[name], "needs [positive, negative] breakaway values")
    for name, coul in (("dmr.force_stribeck", "dmr.force_coulomb"),
                       ("dmr.torque_stribeck", "dmr.torque_coulomb")):
        for i in range(2):
            drop, fs = v[name][i], v[coul][i]
            if drop * fs < 0.0 or abs(drop) > abs(fs):
                raise ParameterError(name, v[name], f"element {i} must have the sign of {coul} "
                                     "and a magnitude at most its magnitude", {coul: v[coul]})
    narma = v["plant.model"] != "dmr"
    if narma and v["plant.scenario"] not in ("nominal", "uncertainty"):
        raise ParameterError("plant.scenario", v["plant.scenario"], "the NARMA examples take "
                             "nominal|uncertainty (the other scenarios are the DMR's)",
                             {"plant.model": v["plant.model"]})
    if not narma and v["plant.scenario"] == "uncertainty":
        raise ParameterError("plant.scenario", "uncertainty", "is for the NARMA examples; the "
                             "DMR's model uncertainty is 'mismatch'", {"plant.model": "dmr"})
    if v["controller.mode"] == "paper" and v["timing.compute_delay"] == 1:
        raise ParameterError("timing.compute_delay", v["timing.compute_delay"],
                             "paper mode computes U(k+1-d) for an immediate plant step: needs 0",
                             {"controller.mode": "paper"})
    if v["robot.input_hold"] and v["plant.model"] != "dmr":
        raise ParameterError("robot.input_hold", v["robot.input_hold"], "is for the DMR's "
                             "nominal model (plant.model dmr); the NARMA examples take 0",
                             {"plant.model": v["plant.model"]})
    if v["robot.learning_law"] == "innovation" and v["robot.feedback"] != "model":
        raise ParameterError("robot.learning_law", "innovation", "learns the model error of "
                             "the internal model: needs robot.feedback model",
                             {"robot.feedback": v["robot.feedback"]})
    if v["controller.mode"] == "paper" and v["plant.model"] == "dmr":
        raise ParameterError("controller.mode", "paper", "paper mode needs a NARMA plant "
                             "(plant.model example1|example2); a physical plant runs causal",
                             {"plant.model": "dmr"})
    wheels = set(v["left_wheel_names"]) | set(v["right_wheel_names"])
    if set(v["left_wheel_names"]) & set(v["right_wheel_names"]):
        raise ParameterError("right_wheel_names", v["right_wheel_names"], "a joint cannot be "
                             "on both sides", {"left_wheel_names": v["left_wheel_names"]})
    stray = [j for j in v["hardware.command_joints"] if j not in wheels]
    if stray:
        raise ParameterError("hardware.command_joints", v["hardware.command_joints"],
                             f"{', '.join(stray)} is not one of left_wheel_names or "
                             "right_wheel_names", {"left_wheel_names": v["left_wheel_names"],
                                                   "right_wheel_names": v["right_wheel_names"]})
    steps = v["sim.duration"] / v["sample_time"]
    if v["sim.duration"] > 0 and steps > MAX_STEPS:
        raise ParameterError("sim.duration", v["sim.duration"],
                             f"sim.duration / sample_time = {steps:.4g} samples; at most "
                             f"{MAX_STEPS:g} per run", {"sample_time": v["sample_time"]})


# --- YAML presets -----------------------------------------------------------------------------

def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested YAML dicts to dotted ROS parameter names, as rcl's YAML parser does."""
    out: dict[str, Any] = {}
    for key, val in tree.items():
        name = f"{prefix}{key}"
        if isinstance(val, Mapping):
            out.update(flatten(val, name + "."))
        else:
            out[name] = val
    return out


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last one
    silently) and reads ``1e-3`` as the number rcl's parser makes of it, not a string.
    Merge keys (``<<: *anchor``) work as in YAML 1.1: a key given beside one overrides it."""

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # resolved by SafeConstructor.flatten_mapping below
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first at line {seen[key] + 1})",
                    key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)$"),
    list("-+0123456789."))


def load_yaml(text: str, what: str = "YAML") -> Any:
    """YAML text as every reader of the package reads it (:class:`StrictLoader`), within
    :mod:`~arnnedvsc_ros.limits` (LimitError, before any work on it)."""
    limits.check_yaml(text, what)
    return yaml.load(text, Loader=StrictLoader)  # a SafeLoader subclass: no object tags


def read_yaml_mapping(path: Path, name: str, what: str, shape: str) -> Mapping[str, Any]:
    """A YAML file that must hold a mapping; errors name ``name`` (the option) and the file."""
    try:
        size = path.stat().st_size  # a FIFO would block read_text, a huge file fill memory
        if not path.is_file():
            raise limits.LimitError(f"the {what} is not a regular file")
        if size > limits.MAX_YAML_BYTES:
            raise limits.LimitError(f"a {what} of {size} bytes; at most "
                                    f"{limits.MAX_YAML_BYTES} bytes")
        doc = load_yaml(path.read_text(), f"the {what}")
    except limits.LimitError as exc:
        raise ParameterError(name, str(path), str(exc)) from None
    except yaml.MarkedYAMLError as exc:  # one line: what and where
        where = exc.problem_mark
        at = f" at line {where.line + 1}, column {where.column + 1}" if where else ""
        raise ParameterError(name, str(path), f"cannot read the {what}: {exc.problem}{at}"
                             ) from None
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(name, str(path), f"cannot read the {what}: {exc}") from None
    if not isinstance(doc, Mapping):
        raise ParameterError(name, str(path), f"a {what} is {shape}")
    return doc


def section_nodes(section: str) -> frozenset[str] | None:
    """The nodes a ``ros__parameters`` section applies to, as rcl matches node names
    (``/**``, ``controller``, ``/robot1/controller``, ``/**/controller``); None if none."""
    last = section.strip("/").split("/")[-1]
    if last in ("**", "*"):
        return ALL_NODES
    return frozenset({last}) if last in ALL_NODES else None


def read_preset(path: str | Path) -> dict[str, Any]:
    """Read a ``ros__parameters`` YAML file into one flat dict of parameter values.

    The offline tools run every node's part at once, so the file must give every node the
    same values, as the nodes would see them: a section that matches no node, a value that
    two nodes using the parameter would see differently (two sections, or one section and
    the default), or one given in a section of a node that does not use it, is an error
    naming the parameter and the sections; put such a value once under ``/**``.
    ``use_sim_time`` and other ROS-owned names are dropped. Values are not validated here.
    """
    path = Path(path)
    doc = read_yaml_mapping(path, "--config", "YAML preset",
                            "a mapping of node names to {ros__parameters: ...}")
    views: dict[str, dict[str, tuple[Any, str]]] = {n: {} for n in ALL_NODES}
    given: dict[str, tuple[Any, str]] = {}
    for section, body in doc.items():
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ParameterError("--config", str(path), f"section '{section}' has no "
                                 "ros__parameters")
        targets = section_nodes(str(section))
        if targets is None:
            raise ParameterError("--config", str(path), f"section '{section}' matches no node "
                                 f"(one of {', '.join(sorted(ALL_NODES))}, or /** for all)")
        for name, value in flatten(body["ros__parameters"] or {}).items():
            p = BY_NAME.get(name)
            if p is not None and targets is not ALL_NODES and not targets & p.nodes:
                raise ParameterError(name, value, f"set in section '{section}', whose node "
                                     f"does not use it (used by {', '.join(sorted(p.nodes))});"
                                     " put it under /** or that node's section")
            for n in targets:  # later sections win for a node, as in rcl
                views[n][name] = (value, str(section))
            given[name] = (value, str(section))
    for name in given:
        p = BY_NAME.get(name)
        if p is None:
            continue  # unknown names: validate() refuses them, by name
        seen = {n: views[n].get(name, (p.default, "the default")) for n in sorted(p.nodes)}
        if len({repr(v) for v, _ in seen.values()}) > 1:
            told = "; ".join(f"{n} gets {v!r} ({src})" for n, (v, src) in seen.items())
            raise ParameterError(name, given[name][0], f"the nodes would disagree: {told}; "
                                 "put it once under /**")
    merged = {name: v for name, (v, _) in given.items()}
    merged.pop("use_sim_time", None)
    return merged


def parse_set(items: Iterable[str]) -> dict[str, Any]:
    """``NAME=VALUE`` strings (VALUE in YAML syntax) to a dict."""
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ParameterError(item, item, "--set takes NAME=VALUE")
        try:
            out[name.strip()] = load_yaml(text, "the value")
        except limits.LimitError as exc:
            raise ParameterError(name.strip(), text, str(exc)) from None
        except yaml.YAMLError as exc:
            # the parser's problem says what (e.g. "expected ',' or ']'"), without its dump
            why = " ".join(str(getattr(exc, "problem", None) or exc).split())
            raise ParameterError(name.strip(), text, f"not a YAML value ({why}); e.g. "
                                 "arnn.eta=[0.1,0.1,0.1,0.1] or dvsc.c1=0.8") from None
    return out


def load(config: str | Path | None = None, overrides: Mapping[str, Any] | None = None
         ) -> dict[str, Any]:
    """Defaults, then a preset file, then overrides; validated."""
    values: dict[str, Any] = {}
    if config is not None:
        values.update(read_preset(config))
    values.update(overrides or {})
    return validate(values)


def to_preset(values: Mapping[str, Any], node: str = "/**") -> str:
    """A ``ros__parameters`` YAML text holding ``values`` (flat names), loadable by every node."""
    return yaml.safe_dump({node: {"ros__parameters": dict(values)}}, sort_keys=False)


def markdown_table() -> str:
    """The docs table of every parameter."""
    rows = ["| name | type | default | unit | range | live | nodes | description |",
            "|---|---|---|---|---|---|---|---|"]
    for p in SCHEMA:
        nodes = ", ".join(sorted(p.nodes))
        rows.append(f"| `{p.name}` | {p.type} | `{p.default}` | {p.unit} | {p.range_text()} | "
                    f"{'no' if p.read_only else 'yes'} | {nodes} | {p.description} |")
    return "\n".join(rows) + "\n"
