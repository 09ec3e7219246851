"""The one parameter schema of the package: the table.

Every parameter is declared here once: name (the ROS parameter name), type,
default, unit, allowed range, description, whether it may change while a node
runs, and which nodes use it. The ROS nodes declare their parameters from this
table, the offline simulator reads the same ``ros__parameters`` YAML presets,
and ``docs/parameters.md`` is generated from it (``arnnedvsc params --markdown``).

The file is longer than the package's 400 lines because it is the table: one entry per
parameter, kept in one place so a new parameter is one entry.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from arnnedvsc_ros.params.param import (
    ALL_NODES,
    BOOL,
    CTRL,
    DOUBLE,
    DOUBLES,
    FAKE,
    INT,
    ODOMETRY,
    PLANT,
    REC,
    ROBOT,
    STR,
    STRS,
    TRAJ,
    USES,
    WATCHDOG,
    Param,
)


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
       "step.", (TRAJ,), lo=0.0, hi=3600.0),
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
       "motor); reduced, the body alone with the current algebraic (L/R << sample_time); "
       "auto: exact while every L/R >= 4 sample times (the Euler a0 = 1 - h R/L >= 0.75), "
       "else zoh (params.nominal_form_of).",
       (CTRL,), choices=("exact", "truncated", "zoh", "reduced", "auto"), read_only=True),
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
       "[gamma1..gamma4].", (CTRL,), length=4, hi=1000.0, **_POS),
    _p("arnn.eta", DOUBLES, [0.15, 0.15, 0.15, 0.15], "", "e-modification rates "
       "[eta1..eta4].", (CTRL,), length=4, lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    _p("arnn.ns1", DOUBLE, 1.0, "", "||S|| above which learning is off (sigma = 0).", (CTRL,),
       hi=1e6, **_POS),
    _p("arnn.ns2", DOUBLE, 0.9, "", "||S|| below which learning is fully on (sigma = 1).",
       (CTRL,), hi=1e6, **_POS),
    # --- beyond the paper: the robot-ready loop (core/loops/robot_loop.py; docs/design-notes.md) --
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
    _p("robot.velocity_estimator", STR, "lowpass", "", "The rates the robot loop's model "
       "error is taken on. lowpass: the measured [v, w] through robot.estimator_time_constant; "
       "observer: a position-velocity observer on the encoder counts that predicts the rate "
       "with the nominal model and the applied voltage (core/loops/velocity_observer.py).",
       (CTRL,), choices=("lowpass", "observer"), read_only=True),
    _p("robot.observer_time_constant", DOUBLE, 0.01, "s", "The velocity observer's two "
       "error poles at exp(-h / this) (robot.velocity_estimator observer, or "
       "robot.learning_source observer).", (CTRL,), lo=0.0025, hi=1.0, read_only=True),
    _p("robot.learning_source", STR, "measured", "", "robot.learning_law innovation: the "
       "rates the network's one-step model error is computed on. measured: the measured "
       "[v, w]; observer: the velocity observer's estimate; truth: the simulated robot's "
       "true rates (offline only, `sim`/`sweep`: the most any velocity estimate could give "
       "the learning).", (CTRL,), choices=("measured", "observer", "truth"), read_only=True),
    _p("robot.learned_preview", STR, "off", "", "robot.learning_law innovation: on: the "
       "law's one-step preview of the model's output carries the network's learned "
       "correction, as the model's output does (off: a constant learned correction leaves a "
       "steady error, the law aiming from a preview delta_hat off the model it steers; "
       "docs/design-notes.md, issue 17); auto: on with the zoh and reduced "
       "controller.nominal_form, off with the Euler forms (params.learned_preview_of).",
       (CTRL,), choices=("off", "on", "auto"), read_only=True),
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
    # --- the same robot-specific settings relative to the robot (core/loops/robot_scales.py) ------
    # Their defaults give config/dmr_robot.yaml's tuned gains on the paper's constants.
    _p("robot.gains", STR, "explicit", "", "explicit: robot.friction_band, robot.input_scale, "
       "arnn.gamma, robot.learning_noise_level and pose_loop.k_* as given; derived: each "
       "computed from its relative parameter below and the robot's constants (dmr.*, "
       "controller.voltage_limit, sample_time), so one preset fits any robot; setting one "
       "of them then is an error (docs/design-notes.md, `arnnedvsc params --check`).",
       (CTRL,), choices=("explicit", "derived"), read_only=True),
    _p("robot.friction_band_per_stick_band", DOUBLES, [3.778084, 3.778084], "",
       "robot.gains derived: robot.friction_band = this x dmr.stick_band, per channel.",
       (CTRL,), length=2, lo=0.0, hi=1000.0, read_only=True),
    _p("robot.input_scale_relative", DOUBLES,
       [2.2906078125000002, 0.145892578125, 10.0, 10.0], "", "robot.gains derived: "
       "robot.input_scale = this x [v_max, w_max, V, V]: v_max = r V / (K_b N) the no-load "
       "speed, w_max = 2 v_max / L, V = controller.voltage_limit.", (CTRL,), length=4,
       lo=1e-6, hi=1e6, lo_open=True, read_only=True),
    _p("arnn.gamma_relative", DOUBLES, [9.5802, 0.0010916386133333334, 0.39083167288888887,
                                        0.0005], "", "robot.gains derived: arnn.gamma = "
       "[g1, g2 / v_max^2, g3 / v_max^2, g4] (gamma1 and gamma4 are dimensionless; gamma2 "
       "and gamma3 multiply the squared output units into the hidden weights).", (CTRL,),
       length=4, lo=0.0, hi=10.0, lo_open=True, read_only=True),
    _p("robot.learning_noise_level_relative", DOUBLES, [1.111459375e-05, 1.38932421875e-06],
       "", "robot.gains derived: robot.learning_noise_level = this x [r / h, 2 r / (L h)] "
       "(an encoder's noise on a rate is its count quantum times r / h; derived for the "
       "preset's 4096 counts/rev: scale it by 4096 / counts for other encoders).", (CTRL,),
       length=2, lo=0.0, hi=1.0, read_only=True),
    _p("pose_loop.k_x_relative", DOUBLE, 0.853958203125, "", "robot.gains derived: "
       "pose_loop.k_x = this x v_max / L.", (CTRL,), lo=0.0, hi=100.0, read_only=True),
    _p("pose_loop.k_y_relative", DOUBLE, 0.090903125, "", "robot.gains derived: "
       "pose_loop.k_y = this / L^2.", (CTRL,), lo=0.0, hi=100.0, read_only=True),
    _p("pose_loop.k_theta_relative", DOUBLE, 0.2779125, "", "robot.gains derived: "
       "pose_loop.k_theta = this / L.", (CTRL,), lo=0.0, hi=100.0, read_only=True),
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
       "returns to full pace over controller.resume_time (a path does not run away from a "
       "braked robot). false: the paper's timing.", (CTRL,), read_only=True),
    _p("controller.resume_time", DOUBLE, 3.0, "s", "With controller.hold_recovery: after a "
       "hold the path's pace returns to 1, and the restarted law's reference (which starts at "
       "the measured rates) joins the path's, over this long.", (CTRL,), lo=0.0, hi=60.0,
       read_only=True),
    _p("plant.encoder_counts", INT, 0, "counts/rev", "Wheel encoders: wheel angles quantised "
       "to 2 pi / N and the rates the driver derives from them (difference over one "
       "period); 0: exact rates.", (PLANT,), lo=0, hi=10_000_000, read_only=True),
    # --- the PI baseline (controller.type: pi; core/loops/baseline.py) --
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
    # --- the identification experiment (controller.type: excitation; core/references/excitation.py)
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
    _p("excitation.ramp_peak", DOUBLE, 0.0, "", "Peak of the slow ramps and of the slow "
       "turn, a fraction of max_voltage; 0: from the robot's dmr.* guess, the voltage of 8 "
       "Stribeck velocities (within 0.25-0.8; docs/identification.md).", (CTRL,), lo=0.0,
       hi=1.0, read_only=True),
    # --- plant scenarios (core/simulation/scenarios.py): the true plant only, never the nominal mod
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
    _p("hardware.max_voltage_step", DOUBLE, 0.0, "V", "Each published command moves at most "
       "this far from the last one (per sample_time and wheel; a stop to 0 is never "
       "delayed): bounds the law's steps at a new cmd_vel target and at a restart after a "
       "joint-state timeout. 0: unlimited.", (ROBOT,), lo=0.0, hi=1e4),
    _p("hardware.friction_feedforward", DOUBLE, 0.0, "", "Gain of the feedforward of the "
       "friction the law's model lacks at the reference rate (the slip law with a narrow "
       "band minus the model's robot.friction_band line), added to the law's command: the "
       "breakaway through the stick band at a reversal. 0: off; 1: the nominal constants'.",
       (ROBOT,), lo=0.0, hi=2.0),
    _p("hardware.friction_feedforward_band", DOUBLE, 0.2, "", "The feedforward's friction "
       "crosses 0 on a straight line within +-this x dmr.stick_band of the reference rate "
       "(narrow: a quick breakaway; wide: small steps).", (ROBOT,), lo=0.01, hi=10.0,
       read_only=True),
    _p("hardware.friction_feedforward_lead", DOUBLE, 0.0, "s", "The feedforward is read "
       "this far ahead on the reference (the current lags the voltage by L/R; measured: "
       "0.12 s on the paper's DMR reverses faster but can stick-slip, design-notes).",
       (ROBOT,), lo=0.0, hi=1.0, read_only=True),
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
    _p("fake_robot.pause_period", DOUBLE, 0.0, "s", "Every this long after the first "
       "non-zero command, no joint state is published for fake_robot.pause_duration (the plant "
       "runs on): the controller's input timeout and its restart. 0: never.", (FAKE,),
       lo=0.0, hi=3600.0, read_only=True),
    _p("fake_robot.pause_duration", DOUBLE, 0.8, "s", "Length of each pause of "
       "fake_robot.pause_period.", (FAKE,), lo=0.0, hi=3600.0, read_only=True),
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


def markdown_table() -> str:
    """The docs table of every parameter."""
    rows = ["| name | type | default | unit | range | live | nodes | description |",
            "|---|---|---|---|---|---|---|---|"]
    for p in SCHEMA:
        nodes = ", ".join(sorted(p.nodes))
        rows.append(f"| `{p.name}` | {p.type} | `{p.default}` | {p.unit} | {p.range_text()} | "
                    f"{'no' if p.read_only else 'yes'} | {nodes} | {p.description} |")
    return "\n".join(rows) + "\n"
