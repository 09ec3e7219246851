"""Gains that scale with the robot (robot.gains derived, core/loops/robot_scales.py): the paper's
robot gets the tuned preset's printed gains back, the formulas are dimensionally consistent,
every gallery robot is the preset with only its constants, supply and reference changed, and
tracks on the derived gains, nominal and with a model error."""

import math
from pathlib import Path

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.loops.robot_scales import DERIVED, derived_gains, robot_scales
from arnnedvsc_ros.core.simulation.fast import simulate_fast
from arnnedvsc_ros.params import ParameterError

CONFIG = Path(__file__).resolve().parent.parent / "config"
ROBOT = CONFIG / "dmr_robot.yaml"
GALLERY = sorted((CONFIG / "robots").glob("*.yaml"))
# config/dmr_robot.yaml's gains as `arnnedvsc tune` found them (printed there before they
# were written relative to the robot)
TUNED = {"robot.friction_band": [0.944521, 0.944521],
         "robot.input_scale": [4.88663, 2.4899, 240.0, 240.0],
         "arnn.gamma": [9.5802, 0.000239862, 0.0858761, 0.0005],
         "robot.learning_noise_level": [0.000355667, 0.000355667],
         "pose_loop.k_x": 7.28711, "pose_loop.k_y": 1.45445, "pose_loop.k_theta": 1.11165}


def test_on_the_paper_robot_the_derived_gains_are_the_tuned_ones():
    values = params.load(ROBOT)
    assert values["robot.gains"] == "derived" and params.overridden(values) == []
    got = params.with_derived_gains(values)
    # by hand from Table I: 24 V, K_b = 0.03, N = 30, r = 0.08 m, L = 0.25 m, h = 2.5 ms,
    # stick band 0.25: v_max = 0.08 x 24 / 0.9, w_max = 2 v_max / L, r / h = 32 m/s
    v_max = 0.08 * 24.0 / 0.9
    w_max = 2.0 * v_max / 0.25
    rel = {p: values[p] for p in DERIVED.values()}
    hand = {
        "robot.friction_band": [x * 0.25 for x in rel["robot.friction_band_per_stick_band"]],
        "robot.input_scale": [a * s for a, s in zip(rel["robot.input_scale_relative"],
                                                    (v_max, w_max, 24.0, 24.0), strict=True)],
        "arnn.gamma": [g / s for g, s in zip(rel["arnn.gamma_relative"],
                                             (1.0, v_max ** 2, v_max ** 2, 1.0), strict=True)],
        "robot.learning_noise_level": [rel["robot.learning_noise_level_relative"][0] * 32.0,
                                       rel["robot.learning_noise_level_relative"][1] * 256.0],
        "pose_loop.k_x": rel["pose_loop.k_x_relative"] * v_max / 0.25,
        "pose_loop.k_y": rel["pose_loop.k_y_relative"] / 0.25 ** 2,
        "pose_loop.k_theta": rel["pose_loop.k_theta_relative"] / 0.25,
    }
    for name, want in TUNED.items():
        assert hand[name] == pytest.approx(want, rel=1e-12), name
        assert got[name] == pytest.approx(want, rel=1e-15), name
    # and the controller runs on them
    ctrl = factory.build_controller(values)
    assert ctrl.cfg.pose.k_y == pytest.approx(1.45445, rel=1e-15)


# Each derived setting's unit as (length, time) exponents, per element (the schema's units)
UNITS = {"robot.friction_band": [(1, -1), (0, -1)],
         "robot.input_scale": [(1, -1), (0, -1), (0, 0), (0, 0)],
         "arnn.gamma": [(0, 0), (-2, 2), (-2, 2), (0, 0)],
         "robot.learning_noise_level": [(1, -1), (0, -1)],
         "pose_loop.k_x": [(0, -1)], "pose_loop.k_y": [(-2, 0)], "pose_loop.k_theta": [(-1, 0)]}


@pytest.mark.parametrize(("length", "time"), [(1000.0, 1.0), (1.0, 1000.0), (0.3048, 60.0)])
def test_the_same_robot_in_other_units_gets_the_same_physical_gains(length, time):
    """Lengths in 1/length m and times in 1/time s (mm, ms, feet and minutes): a derived gain
    must come out as the same quantity in the new units, i.e. times length^a time^b for its
    unit m^a s^b, with the same relative parameters (they are dimensionless)."""
    rel = {p: params.BY_NAME[p].default for p in DERIVED.values()}
    si = dict(supply=24.0, back_emf=[0.03, 0.031], gear_ratio=[30.0, 29.0], wheel_radius=0.08,
              wheel_separation=0.25, stick_band=[0.25, 0.3], sample_time=0.0025)
    lx, tx = 1.0 / length, 1.0 / time  # how a number of metres / seconds changes
    other = dict(supply=24.0, back_emf=[k * tx for k in si["back_emf"]],  # V s/rad
                 gear_ratio=si["gear_ratio"], wheel_radius=0.08 * lx,
                 wheel_separation=0.25 * lx, stick_band=[0.25 * lx / tx, 0.3 / tx],
                 sample_time=0.0025 * tx)
    a = derived_gains(robot_scales(**si), rel)
    b = derived_gains(robot_scales(**other), rel)
    for name, dims in UNITS.items():
        xa, xb = np.atleast_1d(a[name]), np.atleast_1d(b[name])
        want = [x * lx ** p * tx ** q for x, (p, q) in zip(xa, dims, strict=True)]
        np.testing.assert_allclose(xb, want, rtol=1e-12, err_msg=name)


def test_a_slower_robot_gets_a_narrower_band_and_gentler_pose_loop():
    """The issue's case: the paper's 0.94 m/s band is four times a TurtleBot's top speed; on
    its own constants the band is a small multiple of its stick band, inside its speeds."""
    tb = params.load(CONFIG / "robots" / "turtlebot3_burger.yaml")
    g = params.with_derived_gains(tb)
    v_max = tb["dmr.wheel_radius"] * 12.0 / (0.0061 * 258.5)
    assert g["robot.friction_band"][0] < 0.1 * v_max
    assert g["pose_loop.k_x"] < TUNED["pose_loop.k_x"]
    assert g["robot.input_scale"][0] == pytest.approx(
        params.BY_NAME["robot.input_scale_relative"].default[0] * v_max, rel=1e-12)


# the names a gallery robot may set other than the preset: its constants, supply, reference
OWN = ("dmr.", "plant.supply_voltage", "controller.voltage_limit", "reference.")


@pytest.mark.parametrize("path", GALLERY, ids=[p.stem for p in GALLERY])
def test_a_gallery_robot_is_the_preset_but_for_its_constants(path):
    preset, robot = params.read_preset(ROBOT), params.read_preset(path)
    differ = {n for n in set(preset) | set(robot) if preset.get(n) != robot.get(n)}
    assert all(n.startswith(OWN) for n in differ), sorted(differ)
    assert not set(robot) & set(DERIVED)  # none of the settings derived from them


SCENARIOS = {"nominal": {},
             "model_error": {"plant.scenario": "mismatch", "scenario.mass_scale": 1.5,
                             "scenario.inertia_scale": 1.5, "scenario.friction_scale": 1.5}}


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("path", GALLERY, ids=[p.stem for p in GALLERY])
def test_every_gallery_robot_tracks_on_its_derived_gains(path, scenario):
    values = params.load(path, {**SCENARIOS[scenario], "sim.duration": 4.0})
    h, supply = values["sample_time"], values["plant.supply_voltage"]
    tr = simulate_fast(factory.build_controller(values), factory.build_plant(values),
                       factory.build_reference(values), factory.steps_of(values), h)
    assert tr.divergence is None
    # issue 17's targets where a 4 s run can show them: no saturation, smooth commands
    assert np.max(np.abs(tr.u)) < supply
    late = tr.t >= 0.1
    du = np.abs(np.diff(tr.u[late], axis=0))
    assert np.mean(du) <= 0.002 * supply and np.max(du) <= 0.08 * supply
    # the true path within 1 % of the radius after the first second
    after = tr.t >= 1.0
    err = np.hypot(*(tr.pose[after, :2] - tr.pose_d[after, :2]).T)
    assert math.sqrt(np.mean(err ** 2)) < 0.01 * values["reference.radius"]


def test_a_derived_setting_given_at_its_default_is_refused():
    """[0, 0] turns the noise scaling off in an explicit preset; under robot.gains derived the
    default is what gets derived, so giving it would silently do the opposite."""
    with pytest.raises(ParameterError) as exc:
        params.load(ROBOT, {"robot.learning_noise_level": [0.0, 0.0]})
    assert exc.value.name == "robot.learning_noise_level"
    assert "robot.learning_noise_level_relative" in str(exc.value)
    # another value overrides the derived one (the learning-off ablation's gamma)
    off = params.load(ROBOT, {"arnn.gamma": [1e-12, 1e-12, 1e-12, 0.0005]})
    assert params.with_derived_gains(off)["arnn.gamma"] == [1e-12, 1e-12, 1e-12, 0.0005]
    assert params.overridden(off) == ["arnn.gamma"]


def test_a_derived_gain_out_of_its_range_is_blamed_on_its_relative_parameter():
    with pytest.raises(ParameterError) as exc:
        params.load(ROBOT, {"pose_loop.k_y_relative": 90.0})  # 1440 / m^2 on L = 0.25 m
    assert exc.value.name == "pose_loop.k_y_relative"
    assert "pose_loop.k_y" in str(exc.value) and "[0, 1000]" in str(exc.value)


def test_a_tune_follows_the_robot_through_the_relative_gains():
    """A tune space on a derived setting of a derived preset would tune a value the preset
    does not use: refused, naming the relative parameter; a weight per the robot's top speed
    is that speed's inverse (paper: 2.13 m/s)."""
    from arnnedvsc_ros.sweep.spec import relative
    from arnnedvsc_ros.tune.space import base_point, parse_space

    base = params.load(ROBOT)
    with pytest.raises(ParameterError) as exc:
        base_point(parse_space({"pose_loop.k_x": {"low": 0.1, "high": 10.0}}), base)
    assert "pose_loop.k_x_relative" in str(exc.value)
    point = base_point(parse_space({"pose_loop.k_x_relative": {"low": 0.01, "high": 1.0}}),
                       base)
    assert point == {"pose_loop.k_x_relative": base["pose_loop.k_x_relative"]}
    spec = {"per": "scale.top_speed", "times": 1.0}
    tb = params.read_preset(CONFIG / "robots" / "turtlebot3_burger.yaml")
    assert relative("w", spec, params.read_preset(ROBOT)) == pytest.approx(0.9 / 1.92)
    assert relative("w", spec, tb) == pytest.approx(0.0061 * 258.5 / (0.033 * 12.0))


def test_params_check_names_what_is_derived_and_what_to_measure(capsys):
    from arnnedvsc_ros.cli import main

    path = CONFIG / "robots" / "warehouse_60kg.yaml"
    assert main(["params", "--check", str(path)]) == 0
    out = capsys.readouterr().out
    derived = params.with_derived_gains(params.load(path))
    k_y = next(line for line in out.splitlines() if line.strip().startswith("pose_loop.k_y "))
    assert f"= {derived['pose_loop.k_y']:.4g} (derived)" in k_y
    measure = out[out.index("not derived"):]
    for name in ("dmr.mass", "dmr.back_emf", "dmr.stick_band", "plant.supply_voltage",
                 "robot.estimator_time_constant", "arnn.ns2"):
        line = next(x for x in measure.splitlines() if name in x)
        assert "measure:" in line, name
    # an explicit preset is told what derived would give; the paper's law has none of these
    from arnnedvsc_ros.commands.params_cmd import robot_report

    explicit = robot_report(params.load(ROBOT, {"robot.gains": "explicit"}))
    assert sum("robot.gains derived would give" in line for line in explicit) == len(DERIVED)
    assert main(["params", "--check", str(CONFIG / "dmr_circle.yaml")]) == 0
    assert "no robot-specific loop setting" in capsys.readouterr().out


@pytest.mark.parametrize("robot", ["turtlebot3_burger", "warehouse_60kg"])
def test_the_robot_tune_spec_follows_a_gallery_robot_with_only_its_base_changed(robot, tmp_path):
    """config/tune_robot.yaml on another robot (its `base:` only): trial 0 is that robot's
    preset, the weights and walls are its own (by hand from its file's constants), and the
    scenarios' sizes follow its mass and reference."""
    from arnnedvsc_ros.tune import load_tune_spec

    text = (CONFIG / "tune_robot.yaml").read_text()
    path = CONFIG / "robots" / f"{robot}.yaml"
    spec_path = tmp_path / "tune.yaml"
    spec_path.write_text(text.replace("base: dmr_robot.yaml", f"base: {path}"))
    spec = load_tune_spec(spec_path)
    raw = params.read_preset(path)
    v_max = raw["dmr.wheel_radius"] * raw["controller.voltage_limit"] / (
        raw["dmr.back_emf"][0] * raw["dmr.gear_ratio"][0])
    w = spec.objective.weights
    assert w["rms_v_true"] == pytest.approx(2.1333333 / v_max, rel=1e-12)
    assert w["rms_omega_true"] == pytest.approx(0.5 * raw["dmr.wheel_separation"])
    assert w["pos_rms_after_ramp"] == pytest.approx(3.0 / raw["reference.radius"])
    assert spec.objective.constraints["chattering"][1] == pytest.approx(
        0.0020833333 * raw["plant.supply_voltage"])
    groups = dict(spec.groups({}))
    payload = groups["payload"][0]["values"]
    assert payload["scenario.payload_mass"] == pytest.approx(0.5 * raw["dmr.mass"])
    radius = groups["nominal"][0]["values"]["reference.radius"]
    assert 0.83 * raw["reference.radius"] <= radius <= 1.09 * raw["reference.radius"]


@pytest.mark.parametrize(("h", "inductance", "form"), [
    (0.0025, 0.082, "exact"), (0.01, 0.082, "exact"),  # Euler pole 1 - hR/L: 0.97, 0.88
    (0.0025, 0.004, "zoh"), (0.0025, 0.001, "zoh")])   # 0.375, -1.5 (diverges)
def test_nominal_form_auto_keeps_the_euler_form_only_where_its_pole_is_well_inside(
        h, inductance, form):
    """R = 1 ohm: the Euler form's current pole is 1 - h / L; auto keeps it from 0.75 up, so
    the paper's robot stays on its printed model at the hardware mode's 10 ms too."""
    values = params.load(ROBOT, {"sample_time": h, "dmr.inductance": [inductance, inductance]})
    assert params.nominal_form_of(values) == form
