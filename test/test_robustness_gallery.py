"""The robustness page's gallery study: its spec's sizes follow each robot, and issue 17's
verdicts read the medians as the targets say."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from arnnedvsc_ros import params
from arnnedvsc_ros.core.plants.dmr_model import steady_voltages
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.simulation.scenarios import steady_true_params
from arnnedvsc_ros.sweep import gallery_page as gp
from arnnedvsc_ros.sweep import load_spec
from arnnedvsc_ros.sweep.robustness import gallery_runs, known_model_tasks, odometry_floor
from arnnedvsc_ros.sweep.summary import failed

CONFIG = Path(__file__).resolve().parents[1] / "config"
ROBOTS = {p.stem: p for p in sorted((CONFIG / "robots").glob("*.yaml"))}


def test_the_gallery_spec_runs_every_robot_on_its_own_preset_and_sizes():
    spec = load_spec(CONFIG / "sweep_gallery.yaml")
    spec["seeds"] = 2
    gallery = gallery_runs(spec, ROBOTS)
    assert set(gallery) == {"paper_dmr", "turtlebot3_burger", "warehouse_60kg", "outdoor_24v"}
    for name, runs in gallery.items():
        preset = params.validate(params.read_preset(ROBOTS[name]))
        assert {r.controller for r in runs} == {"robot", "pi", "robot_no_learning"}
        for r in runs:
            v = r.values
            assert v["dmr.mass"] == preset["dmr.mass"]  # the robot's own constants
            assert v["plant.encoder_counts"] == 4096  # the preset's own sensing, every run
            assert 0.85 * preset["reference.radius"] <= v["reference.radius"] \
                <= 1.1 * preset["reference.radius"]
            if r.scenario == "payload":
                assert v["scenario.payload_mass"] == pytest.approx(0.5 * preset["dmr.mass"])
            if r.controller == "pi":  # the same pose loop and estimator as the preset
                assert v["controller.type"] == "pi"
                assert v["pose_loop.enabled"] and preset["pose_loop.enabled"]
                assert v["pose_loop.k_y"] == preset["pose_loop.k_y"]
                assert v["robot.estimator_time_constant"] == \
                    preset["robot.estimator_time_constant"]
        # the known-model twins: learning off, one per constant-mismatch run
        twins = known_model_tasks(runs)
        n = sum(r.controller == "robot_no_learning" and r.values["plant.scenario"] == "mismatch"
                for r in runs)
        assert len(twins) == n > 0


def test_the_steady_voltage_of_a_floor_change_uses_the_new_floor():
    """A floor change's steady circle needs the raised friction: by (40) at v > 0 and w > 0
    the force and torque rise by the same factor, and so the current terms R i."""
    v = params.load(CONFIG / "dmr_circle.yaml")
    v.update({"plant.scenario": "floor_change", "scenario.floor_friction_scale": 1.5})
    p = steady_true_params(v)
    base = DMRParams.from_values(v)
    assert p.torque_viscous == pytest.approx(1.5 * base.torque_viscous)
    _, _, f_new = steady_voltages(p, 1.0, 0.3)
    _, _, f_old = steady_voltages(base, 1.0, 0.3)
    assert f_new == pytest.approx(1.5 * f_old)


def _med(err: float, after: float, path: float) -> dict[str, float]:
    return {"err": err, "err_after": after, "path_rel": path, "chat_rel": 0.001,
            "du_rel": 0.01, "saturation_fraction": 0.0, "floor_rel": 0.0}


def test_issue_17_verdicts():
    """Learning off at 1.0x of learning on misses the 1.5x target, at 2x it meets it; an inner
    law worse than the PI's is named; the path target reads the share of the radius."""
    summ = {"nominal": {"robot": _med(1.0, 1.0, 0.001), "pi": _med(2.0, 2.0, 0.002),
                        "robot_no_learning": _med(1.0, 1.0, 0.001)},
            "mass": {"robot": _med(1.0, 3.0, 0.02), "pi": _med(2.0, 2.0, 0.02),
                     "robot_no_learning": _med(2.0, 1.0, 0.02)},
            "friction": {"robot": _med(1.0, 1.0, 0.001), "pi": _med(2.0, 2.0, 0.002),
                         "robot_no_learning": _med(1.0, 1.0, 0.001)}}
    rows = [{"status": "ok"}] * 5 + [{"status": "diverged"}]
    got = {w: (v, ok) for w, v, ok in gp.targets(summ, rows, ["mass", "friction"])}
    learn = next(k for k in got if k.startswith("learning off"))
    assert got[learn] == ("1 of 2; 1.00x (friction) to 2.00x (mass)", False)
    pi = next(k for k in got if "PI" in k)
    assert got[pi] == ("above in mass 1.50x", False)
    path = next(k for k in got if "each model error" in k)
    assert not got[path][1] and "worst 2 %" in got[path][0]
    nominal = next(k for k in got if "nominal" in k)
    assert got[nominal] == ("0.1 %", True)
    assert got["divergence: none, any run"] == ("1 of 6", False)
    summ["friction"]["robot_no_learning"]["err"] = 1.5
    got = {w: ok for w, _, ok in gp.targets(summ, rows[:5], ["mass", "friction"])}
    assert got[learn] and got["divergence: none, any run"]


def test_a_gallery_run_fails_on_a_tenth_of_its_own_speeds():
    values = {"reference.radius": 0.5, "reference.omega": 0.3, "plant.supply_voltage": 12.0}
    row = {"status": "ok", "rms_v_true_steady": 0.014, "rms_omega_true_steady": 0.02,
           "pos_rms_after_ramp": 0.005, "chattering": 0.012, "du_max": 0.24}
    gp.add_relative(row, values)
    assert row["fail"] == ""  # 0.014 < 0.1 * 0.15 m/s, 0.02 < 0.03 rad/s
    assert row["path_rel"] == pytest.approx(0.01) and row["chat_rel"] == pytest.approx(0.001)
    row["rms_v_true_steady"] = 0.016
    gp.add_relative(row, values)
    assert row["fail"] == "v" == failed(row, 0.015, 0.03)
    assert math.isnan(gp.ratio(1.0, 0.0))


def test_the_odometry_floor_of_a_wheel_radius_error_is_the_circles_phase_lead():
    """Wheels 2 % larger than the odometry thinks: the body runs the same circle (v / w is
    unchanged) 2 % faster, so after t its distance from the desired point is the chord
    2 R sin(0.02 w t / 2) (no ramp: the circle from t = 0)."""
    import numpy as np

    v = params.load(CONFIG / "dmr_robot.yaml")
    v.update({"plant.scenario": "mismatch", "scenario.wheel_radius_scale": 1.02,
              "reference.ramp_time": 0.0, "sim.duration": 10.0})
    v = params.validate(v)
    r, w = v["reference.radius"], v["reference.omega"]
    t = np.arange(round(10.0 / v["sample_time"]) + 1) * v["sample_time"]
    chord = 2.0 * r * np.sin(0.5 * 0.02 * w * t)
    assert odometry_floor(v) == pytest.approx(float(np.sqrt(np.mean(chord ** 2))), rel=1e-4)
    v["scenario.wheel_radius_scale"] = 1.0
    assert odometry_floor(v) == 0.0
