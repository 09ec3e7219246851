"""The pieces of the robustness page: controller presets in sweep specs, the feasibility check,
and the true lumped uncertainty the network's estimate is judged against."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from arnnedvsc_ros import params
from arnnedvsc_ros.core.plants.dmr_model import steady_voltages
from arnnedvsc_ros.core.plants.dmr_nominal import DMRNominal
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.simulation.scenarios import steady_true_params
from arnnedvsc_ros.sweep import expand, load_spec
from arnnedvsc_ros.sweep.spec import controller_part
from arnnedvsc_ros.sweep.uncertainty import uncertainty_trace

CONFIG = Path(__file__).resolve().parents[1] / "config"


def test_a_controller_preset_brings_only_the_controllers_parameters(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(f"base: {CONFIG / 'dmr_circle.yaml'}\n"
                    f"controllers: {{robot: {{preset: {CONFIG / 'dmr_robot.yaml'}}}, dvsc: {{}}}}\n"
                    "scenarios: {nominal: {}}\nseeds: 1\n")
    runs = {r.controller: r.values for r in expand(load_spec(spec))}
    robot_preset = params.read_preset(CONFIG / "dmr_robot.yaml")
    assert runs["robot"]["robot.feedback"] == "model" == robot_preset["robot.feedback"]
    assert runs["robot"]["pose_loop.enabled"] is True
    # the plant is the spec's (the robot preset has encoders; the sweep's nominal does not)
    assert robot_preset["plant.encoder_counts"] == 4096
    assert runs["robot"]["plant.encoder_counts"] == 0
    assert runs["dvsc"]["robot.feedback"] == "measured"
    part = controller_part(robot_preset)
    assert "plant.encoder_counts" not in part and "reference.radius" not in part
    assert all(params.BY_NAME[n].nodes == frozenset({params.CTRL}) for n in part)


def test_steady_voltages_on_the_paper_circle():
    """equations.md section 9: the 6 m circle at 0.496 rad/s needs about u_l = 18.6 V,
    u_r = 15.1 V in steady state."""
    v = params.load(CONFIG / "dmr_circle.yaml")
    ul, ur, _ = steady_voltages(steady_true_params(v), 3.0 * 0.496, 0.496)
    assert ul == pytest.approx(18.6, abs=0.1)
    assert ur == pytest.approx(15.1, abs=0.1)


def test_true_uncertainty_of_a_friction_error_is_what_the_model_structure_says():
    """With every friction constant x1.5, on the steady circle the nominal model's one-step
    error in w is -(1 - a0^2) h dtau / I, dtau the true torque friction less the model's:
    the exact form (42) infers the current from the
    last velocity differences, which already carry all but a (1 - a0^2) share of a constant
    torque error (derived from dmr_nominal.py's residual K p(k-3), K = a0^2 I)."""
    v = params.load(CONFIG / "dmr_robot.yaml", {
        "plant.encoder_counts": 0, "plant.scenario": "mismatch", "scenario.mass_scale": 1.0,
        "scenario.inertia_scale": 1.0, "scenario.resistance_scale": 1.0,
        "scenario.friction_scale": 1.5, "sim.duration": 15.0})
    tr = uncertainty_trace(v)
    late = tr["t"] >= 6.0
    p = DMRParams()
    w = 0.496
    # the model's friction: the slip law, or inside robot.friction_band the straight line
    # through 0 that meets it at the band's edge (the parameter's definition)
    band = params.with_derived_gains(v)["robot.friction_band"][1]
    tau_model = p.torque_law().slip(band) * w / band if w < band else p.torque_law().slip(w)
    dtau = 1.5 * p.torque_law().slip(w) - tau_model
    a0 = DMRNominal(p).coefficients["a0"]
    expected = -(1.0 - a0 * a0) * v["sample_time"] * dtau / p.inertia
    assert np.mean(tr["delta"][late, 1]) == pytest.approx(expected, rel=0.05)
    # and the network's estimate carries it: within 5 % from a second after the ramp on
    means = [np.mean(tr["delta_hat"][(tr["t"] >= a) & (tr["t"] < a + 1.0), 1])
             for a in (4.0, 9.0, 14.0)]
    assert all(m == pytest.approx(expected, rel=0.05) for m in means), (means, expected)


def test_the_robustness_spec_expands_to_issue_8s_study():
    """12 scenarios x (4 controllers + 5 ablations) x 20 seeds, each run valid."""
    runs = expand(load_spec(CONFIG / "sweep_full.yaml"))
    assert len({r.scenario for r in runs}) == 12
    assert {r.controller for r in runs} == {"robot", "paper", "dvsc", "pi",
                                            "robot_no_learning", "robot_no_network",
                                            "robot_slow_feedback",
                                            "robot_slow_feedback_no_learning",
                                            "robot_open_model"}
    assert len(runs) == 12 * 9 * 20
    heavy = next(r.values for r in runs if r.scenario == "mass_1.5")
    assert (heavy["scenario.mass_scale"], heavy["scenario.friction_scale"]) == (1.5, 1.0)


@pytest.mark.parametrize("scales", [
    {"scenario.mass_scale": 1.5, "scenario.inertia_scale": 1.5},
    {"scenario.friction_scale": 0.5},
    {"scenario.resistance_scale": 1.2, "scenario.friction_scale": 1.5},
])
def test_the_known_model_twin_steps_the_same_true_robot(scales):
    """The twin moves the scenario's constants into dmr.* and drops the scenario: driven by
    the same voltages, its plant's true motion equals the scenario plant's, while the
    controller's model (built from dmr.*) now has the true constants."""
    from arnnedvsc_ros import factory
    from arnnedvsc_ros.sweep.known_model import known_model_values

    base = {"plant.scenario": "mismatch", "scenario.mass_scale": 1.0,
            "scenario.inertia_scale": 1.0, "scenario.friction_scale": 1.0,
            "scenario.resistance_scale": 1.0}
    values = params.load(CONFIG / "dmr_circle.yaml", {**base, **scales})
    twin = known_model_values(values)
    assert twin["plant.scenario"] == "nominal"
    assert twin["dmr.mass"] == pytest.approx(20.0 * scales.get("scenario.mass_scale", 1.0))
    assert twin["dmr.torque_viscous"] == pytest.approx(
        0.5 * scales.get("scenario.friction_scale", 1.0))
    assert twin["dmr.resistance"][0] == pytest.approx(
        scales.get("scenario.resistance_scale", 1.0))
    a, b = factory.build_plant(values), factory.build_plant(twin)
    a.reset(), b.reset()
    rng = np.random.default_rng(3)
    for k in range(1200):
        u = np.array([12.0, 9.0]) + rng.normal(0.0, 2.0, 2) if k > 40 else np.zeros(2)
        ya, yb = a.step(u), b.step(u)
        np.testing.assert_allclose(ya, yb, rtol=0, atol=1e-12)
    assert np.abs(ya).max() > 0.1  # it moved
    with pytest.raises(ValueError, match="mismatch"):
        known_model_values(params.load(CONFIG / "dmr_circle.yaml",
                                       {"plant.scenario": "floor_change"}))
