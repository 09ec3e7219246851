"""From a validated parameter dict (params.py names) to the core objects.

The nodes and the offline commands both build their plant, reference and controller here,
so a preset means the same thing everywhere. No rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.core.law.arnnedvsc import ARNNEDVSC
from arnnedvsc_ros.core.law.dvsc import DVSC, Gains
from arnnedvsc_ros.core.loops.baseline import PIController, PIGains
from arnnedvsc_ros.core.network.rnn import RNN, LearningRates
from arnnedvsc_ros.core.plants.base import NominalModel, Plant
from arnnedvsc_ros.core.references.reference import (
    Circle,
    FigureEight,
    Line,
    NarmaReference,
    Reference,
)

D = 2  # the delay of every example (two H_j are given; U(k-d-1) = U(k-3) appears in X)


def is_narma(values: Mapping[str, Any]) -> bool:
    return values["plant.model"] in ("example1", "example2")


def dmr_params(values: Mapping[str, Any]):
    from arnnedvsc_ros.core.plants.dmr_params import DMRParams

    return DMRParams.from_values(values)


def build_nominal(values: Mapping[str, Any]) -> NominalModel:
    """The controller's model: Example 1's f's (for both examples) or the DMR's (42)-(44)."""
    values = params.with_derived_gains(values)
    if is_narma(values):
        from arnnedvsc_ros.core.plants.narma import Example1Nominal

        return Example1Nominal()
    from arnnedvsc_ros.core.plants.dmr_nominal import DMRNominal

    return DMRNominal(dmr_params(values), h=values["sample_time"],
                      form=params.nominal_form_of(values),
                      friction_band=tuple(values["robot.friction_band"]))


def build_plant(values: Mapping[str, Any]) -> Plant:
    """The true plant the simulator steps."""
    if is_narma(values):
        from arnnedvsc_ros.core.plants.narma import NarmaPlant

        lag = D - 1 if values["controller.mode"] == "causal" else 0
        plant = NarmaPlant(example=1 if values["plant.model"] == "example1" else 2, d=D,
                           input_lag=lag, initial_output=tuple(values["plant.initial_output"]))
    else:
        from arnnedvsc_ros.core.plants.dmr import DMRPlant

        plant = DMRPlant(dmr_params(values), h=values["sample_time"],
                         substeps=values["plant.substeps"],
                         noise_std=tuple(values["plant.noise_std"]),
                         rng=np.random.default_rng(values["seed"]),
                         initial_pose=tuple(values["plant.initial_pose"]))
    # plant.scenario (issue 5): nominal returns the plant unchanged
    from arnnedvsc_ros.core.simulation.scenario_plants import build_scenario_plant

    return build_scenario_plant(values, plant)


def build_reference(values: Mapping[str, Any]) -> Reference:
    shape = values["reference.shape"]
    if is_narma(values) or shape == "narma":
        return NarmaReference(h=values["sample_time"])
    start = tuple(values["plant.initial_pose"])
    ramp = values["reference.ramp_time"]
    if shape == "circle":
        return Circle(values["reference.radius"], values["reference.omega"], ramp, start)
    if shape == "line":
        return Line(values["reference.speed"], ramp, start)
    if shape == "figure_eight":
        return FigureEight(values["reference.radius"], values["reference.omega"], ramp, start)
    raise ValueError(f"unknown reference.shape {shape!r}")


def gains(values: Mapping[str, Any]) -> Gains | PIGains:
    """The tunable law parameters; the controller node rebuilds these on a live change
    (``controller.type: pi``: the PI's gains)."""
    if values["controller.type"] == "pi":
        return pi_gains(values)
    return surface_gains(values)


def pi_gains(values: Mapping[str, Any]) -> PIGains:
    """The PI baseline's gains (core/loops/baseline.py)."""
    return PIGains(kp=values["pi.kp"], ki=values["pi.ki"], kaw=values["pi.kaw"],
                   anti_windup=values["pi.anti_windup"], feedforward=values["pi.feedforward"],
                   u_max=values["controller.voltage_limit"])


def surface_gains(values: Mapping[str, Any]) -> Gains:
    """DVSC/ARNNEDVSC gains."""
    return Gains(
        h=np.array([values["surface.h1"], values["surface.h2"]], dtype=float),
        t1=np.array(values["surface.t1"], dtype=float),
        t2=np.array(values["surface.t2"], dtype=float),
        alpha=values["dvsc.alpha"], mu=values["dvsc.mu"], beta=values["dvsc.beta"],
        c1=values["dvsc.c1"], c2=values["dvsc.c2"], c3=values["dvsc.c3"],
        gain_form=values["dvsc.gain_form"], u_max=values["controller.voltage_limit"])


def learning_rates(values: Mapping[str, Any]) -> LearningRates:
    values = params.with_derived_gains(values)
    return LearningRates(gamma=np.array(values["arnn.gamma"], dtype=float),
                         eta=np.array(values["arnn.eta"], dtype=float),
                         kappa=values["arnn.kappa"])


def build_controller(values: Mapping[str, Any], controller: str | None = None
                     ) -> DVSC | PIController:
    """DVSC, ARNNEDVSC or the PI baseline as ``controller.type`` (or ``controller``) says."""
    kind = controller or values["controller.type"]
    values = params.with_derived_gains(values)
    delay = params.compute_delay_of(values)  # a node passes its resolved value
    if kind == "pi":
        # the robot preset's pose loop and velocity estimator, where the preset has them
        pose = robot_pose_gains(values) if not is_narma(values) else None
        pi = PIController(pi_gains(values), None if is_narma(values) else dmr_params(values),
                          h=values["sample_time"], pose=pose,
                          estimator_time_constant=values["robot.estimator_time_constant"])
        pi.compute_delay = delay  # the PI does not predict; the loop applies it that late
        return pi
    if kind == "excitation":
        return build_excitation(values)
    model = build_nominal(values)
    y0 = np.array(values["plant.initial_output"]) if is_narma(values) else None
    if kind == "dvsc":
        law = DVSC(model, surface_gains(values), mode=values["controller.mode"],
                   initial_output=y0, compute_delay=delay, **robot_law_options(values))
    elif kind == "arnnedvsc":
        rnn = RNN(model.n, values["arnn.neurons"], learning_rates(values),
                  rho=values["arnn.rho"], w2_init_scale=values["arnn.w2_init_scale"],
                  seed=values["seed"])
        scale = values["robot.input_scale"]
        law = ARNNEDVSC(model, surface_gains(values), rnn, **arnn_tunables(values),
                        mode=values["controller.mode"], initial_output=y0, compute_delay=delay,
                        learning_law=values["robot.learning_law"],
                        input_scale=None if scale == [1.0, 1.0, 1.0, 1.0] else scale,
                        **robot_law_options(values))
    else:
        raise ValueError(f"unknown controller {kind!r}")
    cfg = robot_loop_config(values, learn=kind == "arnnedvsc"
                            and values["robot.learning_law"] == "innovation")
    if cfg is None:
        return law
    from arnnedvsc_ros.core.loops.robot_loop import RobotLoop

    return RobotLoop(law, cfg)


def arnn_tunables(values: Mapping[str, Any]) -> dict[str, float]:
    """ARNNEDVSC's live-tunable scalars (beta_tilde, ns1, ns2, bias), by their law names."""
    return {"beta_tilde": values["arnn.beta_tilde"], "ns1": values["arnn.ns1"],
            "ns2": values["arnn.ns2"], "bias": values["arnn.bias"]}


def apply_live(law: Any, values: Mapping[str, Any], changed: set[str]) -> None:
    """A live parameter change into a running ``build_controller`` law, by the same builders
    (its state stays): the gains, ARNNEDVSC's scalars and learning rates, and a new nominal
    model when a physical constant (dmr.*) changed."""
    law.gains = gains(values)
    if isinstance(getattr(law, "law", law), ARNNEDVSC):
        for name, value in arnn_tunables(values).items():
            setattr(law, name, value)
        law.rnn.rates = learning_rates(values)
        law.rnn.rho = values["arnn.rho"]
    if any(n.startswith("dmr.") for n in changed) and not is_narma(values):
        law.model = build_nominal(values)


def build_excitation(values: Mapping[str, Any]):
    """The open-loop identification experiment (core/references/excitation.py)."""
    from arnnedvsc_ros.core.references import excitation as ex

    if values["excitation.max_voltage"] > values["controller.voltage_limit"]:
        raise params.ParameterError("excitation.max_voltage", values["excitation.max_voltage"],
                                    "must be at most controller.voltage_limit = "
                                    f"{values['controller.voltage_limit']:g} V")
    return ex.Excitation(ex.ExcitationConfig(
        max_voltage=values["excitation.max_voltage"], max_speed=values["excitation.max_speed"],
        max_duration=values["excitation.max_duration"], chirp=values["excitation.chirp"],
        h=values["sample_time"], wheel_separation=values["dmr.wheel_separation"],
        ramp_peak=values["excitation.ramp_peak"] if values["excitation.ramp_peak"] > 0
        else ex.ramp_peaks(values["excitation.max_voltage"],
                           float(np.mean(np.multiply(values["dmr.back_emf"],
                                                     values["dmr.gear_ratio"]))),
                           values["dmr.wheel_radius"], values["dmr.wheel_separation"],
                           tuple(values["dmr.stribeck_velocity"]),
                           tuple(values["dmr.stick_band"]))))


def robot_law_options(values: Mapping[str, Any]) -> dict[str, float]:
    """The robot.* options of the law itself (neutral in the paper presets)."""
    return {"input_hold": values["robot.input_hold"],
            "surface_decay": values["robot.surface_decay"],
            "switching_scale": values["robot.switching_scale"]}


def robot_loop_config(values: Mapping[str, Any], learn: bool = False):
    """The robot loop's configuration, or None when every robot.* / pose_loop.* feature is
    off (the paper presets: the law runs bare)."""
    values = params.with_derived_gains(values)
    if values["robot.feedback"] == "measured" and values["robot.estimator_time_constant"] == 0.0 \
            and not values["pose_loop.enabled"]:
        return None
    from arnnedvsc_ros.core.loops.robot_loop import RobotLoopConfig

    pose = robot_pose_gains(values)
    return RobotLoopConfig(h=values["sample_time"], feedback=values["robot.feedback"],
                           filter_time_constant=values["robot.filter_time_constant"],
                           estimator_time_constant=values["robot.estimator_time_constant"],
                           velocity_estimator=values["robot.velocity_estimator"],
                           observer_time_constant=values["robot.observer_time_constant"],
                           learning_source=values["robot.learning_source"],
                           learned_preview=params.learned_preview_of(values),
                           learn=learn, learn_when_saturated=values["robot.learn_when_saturated"],
                           learning_dead_band=tuple(values["dmr.stick_band"])
                           if not values["robot.learn_in_stick_band"] else (0.0, 0.0),
                           learning_filter_time_constant=values[
                               "robot.learning_filter_time_constant"],
                           learning_noise_level=tuple(values["robot.learning_noise_level"]),
                           model_correction_time_constant=values[
                               "robot.model_correction_time_constant"],
                           model_correction_slow_time_constant=values[
                               "robot.model_correction_slow_time_constant"],
                           pose=pose, wheel_speed_limit=pose_wheel_speed_limit(values),
                           half_track=0.5 * values["dmr.wheel_separation"])


def pose_wheel_speed_limit(values: Mapping[str, Any]) -> float:
    """``pose_loop.speed_limit`` times the no-load wheel speed at the voltage limit [m/s]
    (0: the pose loop's correction unbounded)."""
    no_load = params.plausible_wheel_rate(values) / params.PLAUSIBLE_SPEED_FACTOR
    return values["pose_loop.speed_limit"] * no_load * values["dmr.wheel_radius"]


def robot_pose_gains(values: Mapping[str, Any]):
    """Kanayama's gains of ``pose_loop.*``, or None when the pose loop is off."""
    from arnnedvsc_ros.core.loops.pose_loop import KanayamaGains

    values = params.with_derived_gains(values)
    if not values["pose_loop.enabled"]:
        return None
    return KanayamaGains(values["pose_loop.k_x"], values["pose_loop.k_y"],
                         values["pose_loop.k_theta"])


def axis_limits(values: Mapping[str, Any], axis: str):
    """cmd_vel's limits of ``axis`` (linear.x, angular.z), diff_drive_controller's names."""
    from arnnedvsc_ros.core.loops.speed_limiter import AxisLimits

    return AxisLimits(values[f"{axis}.max_velocity"], values[f"{axis}.max_acceleration"],
                      values[f"{axis}.max_deceleration"], values[f"{axis}.max_jerk"])


def friction_feedforward(values: Mapping[str, Any]):
    """The hardware mode's friction feedforward, or None with
    ``hardware.friction_feedforward`` 0."""
    from arnnedvsc_ros.core.loops.breakaway import FrictionFeedforward

    if values["hardware.friction_feedforward"] == 0.0:
        return None
    derived = params.with_derived_gains(values)
    return FrictionFeedforward(dmr_params(derived), tuple(derived["robot.friction_band"]),
                               values["hardware.friction_feedforward_band"],
                               values["hardware.friction_feedforward"])


def build_hardware_loop(values: Mapping[str, Any]):
    """The hardware mode's step (core/loops/hardware_loop.py) with the law of ``values``
    (its ``timing.compute_delay`` as given) and its reference: cmd_vel's limiter, or the path
    with ``reference.source`` trajectory."""
    from arnnedvsc_ros.core.loops.cmd_vel import CmdVelReference
    from arnnedvsc_ros.core.loops.hardware_loop import HardwareLoop

    h = values["sample_time"]
    ref = CmdVelReference(axis_limits(values, "linear.x"), axis_limits(values, "angular.z"),
                          values["cmd_vel_timeout"])
    path = build_reference(values) if values["reference.source"] == "trajectory" else None
    return HardwareLoop(build_controller(values), h, ref, path, friction_feedforward(values),
                        max(0, round(values["hardware.friction_feedforward_lead"] / h)),
                        values["hardware.max_voltage_step"], values["controller.voltage_limit"],
                        values["cmd_vel.stop_speed"], values["dmr.wheel_separation"])


def steps_of(values: Mapping[str, Any], duration: float | None = None) -> int:
    """Samples of a run; ``sim.duration`` 0 (run until stopped) is for the ROS nodes only."""
    if not (duration or values["sim.duration"]):
        raise params.ParameterError("sim.duration", 0.0, "0 (run until stopped) is for the "
                                    "ROS nodes; a run with an end needs a duration > 0")
    return math.floor((duration or values["sim.duration"]) / values["sample_time"] + 1e-9)


def divergence_of(trace: Any, values: Mapping[str, Any]):
    """Where the run diverged, or None: the loop's own stop (``trace.divergence``) or, if
    earlier, the first sample of a non-finite measured or true output, command, surface or
    pose, a speed beyond 5 x the no-load speed at the supply (the DMR) or a command beyond
    ``controller.voltage_limit`` (core/simulation/divergence.py). ``trace`` is a
    :class:`~arnnedvsc_ros.core.simulation.simulate.Trace`."""
    from arnnedvsc_ros.core.simulation.divergence import earliest, first_divergence

    signals = {"y": trace.y, "u": trace.u, "s": trace.s}
    if getattr(trace, "y_true", None) is not None:
        signals["y_true"] = trace.y_true
    speed, labels = None, None
    if not is_narma(values):
        labels = {"y": ("v", "w"), "y_true": ("true v", "true w"), "u": ("u_l", "u_r"),
                  "pose": ("x", "y", "theta")}
        signals["pose"] = trace.pose
        # the robot's own bound: its motors at its supply (the offline plant applies what the
        # law commands, but a speed no motor at the supply reaches is a runaway of the loop)
        wheel = params.plausible_wheel_rate(values, "plant.supply_voltage") \
            * values["dmr.wheel_radius"]
        speed = (wheel, 2.0 * wheel / values["dmr.wheel_separation"])
    return earliest(trace.divergence, first_divergence(
        trace.t, signals, speed, values["controller.voltage_limit"], labels))
