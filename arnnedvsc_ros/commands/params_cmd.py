"""``arnnedvsc params``: print the parameter schema (Markdown) or a default preset."""

from __future__ import annotations

import argparse
from pathlib import Path

from arnnedvsc_ros import params
from arnnedvsc_ros.core.loops.robot_scales import DERIVED

NAME = "params"
HELP = "Print every parameter as a Markdown table, or validate a preset."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--markdown", action="store_true", help="the docs/parameters.md table")
    p.add_argument("--check", metavar="FILE", help="validate a ros__parameters preset")
    p.add_argument("--defaults", action="store_true", help="a preset with every default")
    p.add_argument("--write-docs", metavar="FILE", help="write the parameters page (docs)")


DOC_HEAD = """# Parameters

Every parameter of every node and of the offline commands, generated from
`arnnedvsc_ros/params/schema.py` by `arnnedvsc params --write-docs docs/parameters.md` (a test keeps
the two equal). The symbols in the descriptions (H1, T2, xi, gamma, n_s1, ...) are those of
[equations.md](equations.md). A preset file (`config/*.yaml`) is a `ros__parameters`
file under `/**`, so one file configures every node and `arnnedvsc sim`; each node declares
only the names it uses. Ranges: `(` `)` strict, `[` `]` inclusive. "live": may change while
the node runs
(`ros2 param set`); the controller validates a change against the whole law and rejects it
with the reason.

Every number has a finite range. One type rule holds for `sim`, `run` and every node: a
double takes an integer (`c3: 400` is 400.0), an integer takes no double (`substeps: 25.0`
is refused), and a quoted number is a string (`c3: '400.0'` is refused). A preset may also
have node sections (`controller:`, `/robot1/plant_simulator:`); it is refused if a key
repeats, a section matches no node, a section sets a name its node does not use, or two
nodes that use a name would see different values (two sections, or one section and the
default): give such a value once under `/**`. The controller declares only the names of its
`controller.type` (no `pi.*` on ARNNEDVSC, no `arnn.*` on DVSC). A run is at most
4,000,000 samples (`sim.duration / sample_time`).

"""


def run(args: argparse.Namespace) -> int:
    if args.write_docs:
        Path(args.write_docs).write_text(DOC_HEAD + params.markdown_table())
        print(f"wrote {args.write_docs}")
    elif args.check:
        values = check_preset(args.check)
        print(f"{args.check}: valid")
        for line in robot_report(values):
            print(line)
    elif args.defaults:
        print(params.to_preset(params.defaults()), end="")
    else:
        print(params.markdown_table(), end="")
    return 0


# top-level keys a sweep or tune spec has and a preset (node sections) has not
SPEC_KEYS = {"controllers": "sweep", "space": "tune", "objective": "tune"}


def check_preset(path: str) -> dict:
    """``params.load`` of ``path``, its errors blamed on --check; a sweep or tune spec is
    named as such, with the command that reads it."""
    try:
        return params.load(path)
    except params.ParameterError as exc:
        if exc.name != "--config":
            raise
        rule = exc.rule
        try:
            doc = params.load_yaml(Path(path).read_text())
        except Exception:  # unreadable: the rule already says so
            doc = None
        if isinstance(doc, dict) and "base" in doc:
            kind = next((k for key, k in SPEC_KEYS.items() if key in doc), "sweep")
            base = Path(path).parent / str(doc["base"])
            rule = (f"is a {kind} spec, not a preset (run it with `arnnedvsc {kind} {path} "
                    f"--out DIR`; its base preset `{base}` is what --check takes)")
        raise params.ParameterError("--check", path, rule) from None


# each derived setting: how robot.gains derived computes it (core/loops/robot_scales.py)
FORMULA = {"robot.friction_band": "x dmr.stick_band",
           "robot.input_scale": "x [v_max, w_max, V, V]",
           "arnn.gamma": "/ [1, v_max^2, v_max^2, 1]",
           "robot.learning_noise_level": "x [r/h, 2r/(L h)]",
           "pose_loop.k_x": "x v_max / L", "pose_loop.k_y": "/ L^2",
           "pose_loop.k_theta": "/ L"}

# the settings no constant of the robot gives: why, and what to measure on it
NOT_DERIVED = (
    ("dmr.mass, dmr.inertia, dmr.rotor_inertia", "the body's and the rotors' inertia",
     "weigh the robot; the yaw inertia and J_m from a recorded run (`arnnedvsc identify`, "
     "docs/identification.md), or J_m from the motor's datasheet"),
    ("dmr.resistance, dmr.inductance, dmr.back_emf, dmr.torque_constant, dmr.gear_ratio",
     "the motors", "R from the stall current at a low voltage, K_b from the no-load speed at "
     "the supply (K_b = V / (N w_nl)), L from the current's rise time L/R; every gain "
     "above follows them, so these are the ones to get right"),
    ("dmr.force_*, dmr.torque_*, dmr.stick_band, dmr.stribeck_velocity", "the friction",
     "the breakaway voltage from rest, and the steady voltage at a few speeds "
     "(`arnnedvsc identify`); the stick band is the speed below which the robot sticks"),
    ("controller.voltage_limit, plant.supply_voltage", "the supply",
     "the battery's voltage under load (every input scale and voltage wall follows it)"),
    ("robot.estimator_time_constant, robot.filter_time_constant, "
     "robot.learning_filter_time_constant", "set by the encoders' noise and the sample time, "
     "not by the robot's size (tuned for 4096 counts/rev at 2.5 ms)",
     "the measured rates' noise at a constant speed (std of v and w in a bag, `arnnedvsc "
     "analyze`); with coarser encoders or another sample time, tune them "
     "(config/tune_robot.yaml)"),
    ("robot.learning_noise_level_relative", "derived from r/h for the preset's 4096 "
     "counts/rev", "your encoders' counts per revolution: scale it by 4096 / counts"),
    ("robot.model_correction_time_constant, robot.model_correction_slow_time_constant",
     "how fast an event the model does not know (a slip, a breakaway) is absorbed",
     "the path's recovery after a push or on a slippery floor (the slip and disturbance "
     "scenarios of config/tune_robot.yaml)"),
    ("arnn.ns1, arnn.ns2, arnn.beta_tilde", "thresholds on ||S||, in the output's units "
     "(m/s), set for the paper's DMR", "||S|| in steady tracking (the controller state in a "
     "bag): n_s2 must stay above it, or learning stops"),
    ("arnn.eta", "the network's forgetting per sample: a property of the sample time",
     "nothing on the robot; rescale with sample_time"),
)


def robot_report(values: dict) -> list[str]:
    """What ``--check`` adds for a DMR preset with the robot loop: each robot-specific
    setting, derived (its formula and value on this robot) or explicit (and what it would be
    derived), then the settings no constant gives and what to measure for them."""
    if values["plant.model"] != "dmr" or (values["robot.feedback"] == "measured"
                                          and not values["pose_loop.enabled"]):
        return ["robot.feedback measured, no pose loop: no robot-specific loop setting in use"]
    s = params.scales_of(values)
    derived = params.derived_of(values)
    given = set(params.overridden(values))
    mode = values["robot.gains"]
    out = [f"robot.gains {mode}; this robot: v_max = r V / (K_b N) = {s.top_speed:.4g} m/s, "
           f"w_max = 2 v_max / L = {s.top_yaw_rate:.4g} rad/s, V = {s.supply:g} V, "
           f"r/h = {s.rate_quantum_v:.4g} m/s"]
    for name, rel in DERIVED.items():
        got = _fmt(derived[name])
        if mode == "derived" and name not in given:
            out.append(f"  {name} = {_fmt(values[rel])} {FORMULA[name]} = {got} (derived)")
        elif mode == "derived":
            out.append(f"  {name} = {_fmt(values[name])} (given, not derived: {got})")
        else:
            out.append(f"  {name} = {_fmt(values[name])} (explicit; robot.gains derived "
                       f"would give {got})")
    out.append("not derived from the constants (measure them on the robot):")
    out += [f"  {names}: {why}; measure: {what}" for names, why, what in NOT_DERIVED]
    return out


def _fmt(x) -> str:
    if isinstance(x, list):
        return "[" + ", ".join(f"{v:.4g}" for v in x) + "]"
    return f"{x:.4g}"
