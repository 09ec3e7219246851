"""Identification: a plant with known constants records an excitation; the fit must find them.

The truth is drawn here (every free constant of the preset off by up to +-30 %), simulated by
the plant behind the preset's encoders and noise, and recorded with the *preset's* values
(what the robot owner believed): the fit starts from those and never sees the truth. The
combinations are computed here from the written dmr.* values, not by the package.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.bag.simbag import write_trace
from arnnedvsc_ros.cli import main
from arnnedvsc_ros.core.references.excitation import Excitation, ExcitationConfig
from arnnedvsc_ros.core.simulation.simulate import simulate
from arnnedvsc_ros.identify.accuracy_bench import off_robot

CONFIG = Path(__file__).resolve().parents[1] / "config" / "excitation.yaml"
def preset(duration: float, **over) -> dict:
    return params.load(CONFIG, {"sim.duration": duration, "excitation.max_duration": duration,
                                **over})


def record(path: Path, values: dict, truth: dict, controller=None) -> Path:
    """Run ``values``' controller on the truth's plant; the bag carries ``values``."""
    ctrl = controller or factory.build_controller(values)
    tr = simulate(ctrl, factory.build_plant({**truth, "seed": values["seed"]}),
                  factory.build_reference(values), factory.steps_of(values),
                  values["sample_time"])
    return write_trace(tr, values, path)


def combinations(v: dict) -> dict[str, float]:
    """What voltages and rates determine (docs/identification.md), from dmr.* values."""
    out = {}
    for i in (0, 1):
        n, r = v["dmr.gear_ratio"][i], v["dmr.resistance"][i]
        out[f"back_emf_gear[{i}]"] = v["dmr.back_emf"][i] * n
        out[f"torque_gain[{i}]"] = v["dmr.torque_constant"][i] * n / r
        out[f"electrical_time[{i}]"] = v["dmr.inductance"][i] / r
    out["inertia"] = v["dmr.inertia"]
    for axis in ("force", "torque"):
        for i in (0, 1):
            drop = abs(v[f"dmr.{axis}_stribeck"][i])
            out[f"{axis}_stribeck[{i}]"] = drop
            out[f"{axis}_sliding[{i}]"] = abs(v[f"dmr.{axis}_coulomb"][i]) - drop  # at speed
    # the yaw damping the straight-line damping does not explain (docs/identification.md)
    out["torque_viscous_excess"] = (v["dmr.torque_viscous"] - (v["dmr.wheel_separation"] / 2)
                                    ** 2 * v["dmr.force_viscous"])
    return out


def written(path: Path) -> dict:
    return yaml.safe_load(path.read_text())["/**"]["ros__parameters"]


# --- the experiment ---------------------------------------------------------------------------

def cfg(**kw) -> ExcitationConfig:
    base = {"max_voltage": 10.0, "max_speed": 2.0, "max_duration": 30.0, "chirp": True,
            "h": 0.0025, "wheel_separation": 0.25}
    return ExcitationConfig(**{**base, **kw})


def test_the_sequence_stays_within_the_voltage_and_holds_every_kind_of_motion():
    ex = Excitation(cfg())
    u = ex.table
    assert np.abs(u).max() <= 10.0 + 1e-12
    assert np.abs(u).max() > 8.0  # it does use the range
    both, opposite = u[:, 0] * u[:, 1] > 0, u[:, 0] * u[:, 1] < 0
    one = (u[:, 0] == 0) != (u[:, 1] == 0)
    for sel in (both, opposite):  # forward and backward, turns both ways
        assert (u[sel, 0] > 1.0).any() and (u[sel, 0] < -1.0).any()
    assert one.sum() * 0.0025 > 1.0  # a second of one wheel alone
    # a slow ramp: many distinct levels of the same sign on both wheels
    assert len(np.unique(np.round(u[both & (u[:, 0] > 0), 0], 2))) > 100
    # the end: 0 V past max_duration, for good
    for _ in range(len(u)):
        ex.step(np.zeros(2), np.zeros((1, 2)))
    assert ex.stop_reason is None
    assert np.all(ex.step(np.zeros(2), np.zeros((1, 2))).u == 0.0)
    assert "max_duration" in ex.stop_reason


def test_a_wheel_faster_than_max_speed_ends_the_experiment_at_zero_volts():
    ex = Excitation(cfg(max_speed=1.0))
    for _ in range(2000):
        ex.step(np.array([0.5, 0.0]), None)
    # the left rim at v + L w / 2 = 0.5 + 0.125 * 4.5 > 1: stop, and stay stopped
    assert np.any(ex.step(np.array([0.5, 0.0]), None).u != 0.0)
    assert np.all(ex.step(np.array([0.5, 4.5]), None).u == 0.0)
    assert "max_speed" in ex.stop_reason
    for _ in range(2000):
        assert np.all(ex.step(np.zeros(2), None).u == 0.0)


def test_the_ramps_rise_to_a_few_stribeck_velocities_of_the_robot():
    # the 60 kg robot: K_b N = 3 V s/rad, r = 0.1 m, v_s = 0.05 m/s, w_s = 0.2 rad/s, L = 0.5 m
    robot = Path(__file__).resolve().parents[1] / "config" / "robots" / "warehouse_60kg.yaml"
    values = params.load(robot, {"controller.type": "excitation",
                                 "excitation.max_voltage": 38.4})
    ex = factory.build_controller(values)
    t = np.arange(len(ex.table)) * values["sample_time"]

    def peak(phase: str) -> float:
        _, a, b = next(p for p in ex.phases if p[0] == phase)
        return float(np.abs(ex.table[(t >= a) & (t < b), 0]).max())
    # the steady rim speed V r / (K_b N) at the peak: 8 Stribeck velocities straight (the turn
    # would ask 8 w_s L/2 = 0.4 m/s too: the same peak)
    assert peak("ramps") * 0.1 / 3.0 == pytest.approx(8 * 0.05, rel=1e-3)
    assert peak("turn") == pytest.approx(peak("ramps"))
    ex = factory.build_controller({**values, "excitation.ramp_peak": 0.8})  # set, not derived
    assert peak("ramps") == pytest.approx(0.8 * 38.4, rel=1e-3)


def test_the_preset_runs_offline_like_any_other(tmp_path):
    assert main(["sim", "--config", str(CONFIG), "--duration", "0.5", "--quiet",
                 "--no-plots", "--out", str(tmp_path / "o"), "--bag",
                 str(tmp_path / "bag")]) == 0
    assert (tmp_path / "bag" / "metadata.yaml").exists()


def test_max_voltage_above_the_controller_limit_is_refused():
    with pytest.raises(params.ParameterError, match=r"excitation\.max_voltage"):
        factory.build_controller(preset(1.0, **{"excitation.max_voltage": 30.0}))


# --- the fit ----------------------------------------------------------------------------------

def test_identify_finds_the_true_constants_and_predicts_a_second_experiment(tmp_path):
    values = preset(12.0)  # a short experiment: the bench times the 60 s one
    truth = off_robot(values, seed=3)  # every constant off by up to +-30 %
    fit_bag = record(tmp_path / "fit", values, truth)
    val_values = preset(8.0, **{"excitation.max_voltage": 15.0, "seed": 7})
    val_bag = record(tmp_path / "val", val_values, truth)
    out = tmp_path / "robot.yaml"
    # the owner measured R (multimeter) and knows N, M, r, L: the preset's values but R
    r_fix = "dmr.resistance=[" + ", ".join(map(str, truth["dmr.resistance"])) + "]"
    robot = Path(__file__).resolve().parents[1] / "config" / "dmr_robot.yaml"
    assert main(["identify", str(fit_bag), "--out", str(out), "--validate", str(val_bag),
                 "--fix", r_fix, "--merge", str(robot)]) == 0
    report = json.loads((tmp_path / "robot_report" / "report.json").read_text())
    got, want = combinations(written(out)), combinations(truth)
    start = combinations(values)
    identified = set(report["estimates"])
    assert {"back_emf_gear[0]", "torque_gain[1]", "inertia", "force_sliding[0]",
            "torque_sliding[1]"} <= identified
    for name in identified:
        assert got[name] == pytest.approx(want[name], rel=0.05), name
        assert report["estimates"][name]["ci95"] > 0.0
    # the truth was far from the start: the fit moved
    assert max(abs(start[n] / want[n] - 1) for n in identified) > 0.15
    for name, why in report["kept"].items():  # one the data cannot see keeps the preset's
        if "starting value" in why:
            assert got[name] == pytest.approx(start[name], rel=1e-9)
    assert max(report["validation_nrmse"]["validation"]) <= 0.05
    assert (tmp_path / "robot_report" / "validation.png").stat().st_size > 10_000
    # the identified block merged into the robot preset: it loads, the law is the preset's
    loaded = params.load(out)
    assert loaded["controller.type"] == "arnnedvsc"
    assert loaded["pose_loop.enabled"] is True
    assert loaded["dmr.inertia"] == pytest.approx(want["inertia"], rel=0.05)


def test_a_heavy_robot_whose_motors_damp_the_friction_gets_its_sliding_friction(tmp_path):
    # the 60 kg warehouse robot: its motors' back-EMF damps 360 times more than the floor's
    # viscous friction; a truth (seed 4) whose Coulomb friction the fit put 6 % off before the
    # friction was fitted as its sliding level from ramps to a few Stribeck velocities
    robot = Path(__file__).resolve().parents[1] / "config" / "robots" / "warehouse_60kg.yaml"
    supply = params.load(robot)["plant.supply_voltage"]
    values = params.load(robot, {"controller.type": "excitation", "sim.duration": 60.0,
                                 "excitation.max_duration": 60.0,
                                 "excitation.max_voltage": 0.8 * supply})
    truth = off_robot(values, seed=4)
    bag = record(tmp_path / "fit", values, truth)
    out = tmp_path / "robot.yaml"
    fixes = [f"dmr.{n}=[" + ", ".join(map(str, truth[f"dmr.{n}"])) + "]"
             for n in ("resistance", "rotor_inertia")]  # a multimeter's R, the datasheet's J_m
    assert main(["identify", str(bag), "--out", str(out), "--no-plots",
                 *[a for f in fixes for a in ("--fix", f)]]) == 0
    report = json.loads((tmp_path / "robot_report" / "report.json").read_text())
    got, want = combinations(written(out)), combinations(truth)
    sliding = {f"{a}_sliding[{i}]" for a in ("force", "torque") for i in (0, 1)}
    assert sliding <= set(report["estimates"])
    for name in report["estimates"]:
        assert got[name] == pytest.approx(want[name], rel=0.05), name
    # the viscous force is kept (the motors' damping hides it), the excess carries the rest
    assert written(out)["dmr.force_viscous"] == pytest.approx(values["dmr.force_viscous"])


def test_an_experiment_without_a_turn_cannot_see_the_inertia(tmp_path, capsys):
    values = preset(6.0)
    ex = factory.build_controller(values)
    ex.table[:, 1] = ex.table[:, 0]  # both wheels alike: never a turn
    bag = record(tmp_path / "straight", values, values, controller=ex)
    assert main(["identify", str(bag), "--out", str(tmp_path / "r.yaml")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "too little excitation" in err and "inertia" in err


def test_voltages_beyond_the_supply_are_a_saturated_experiment(tmp_path, capsys):
    values = preset(3.0, **{"controller.voltage_limit": 30.0,
                            "excitation.max_voltage": 30.0})
    bag = record(tmp_path / "clipped", values, values)
    assert main(["identify", str(bag), "--out", str(tmp_path / "r.yaml")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "saturated" in err and "plant.supply_voltage" in err


def test_a_bag_without_voltages_is_refused_in_one_line(tmp_path, capsys):
    from arnnedvsc_ros import topics
    from arnnedvsc_ros.bag.simbag import JOINT_STATE, joint_state_encoder
    from arnnedvsc_ros.bag.writer import BagWriter

    n = 50
    enc = joint_state_encoder(topics.JOINTS).encode(n, {
        "header.stamp.sec": np.zeros(n, np.int32),
        "header.stamp.nanosec": (np.arange(n) * 2_500_000).astype(np.uint32),
        "position": np.zeros((n, 2)), "velocity": np.ones((n, 2))})
    with BagWriter(tmp_path / "nov") as bag:
        bag.add_topic("wheel_states", JOINT_STATE)
        for k, msg in enumerate(enc):
            bag.write("wheel_states", k * 2_500_000, msg)
    assert main(["identify", str(tmp_path / "nov"), "--out", str(tmp_path / "r.yaml")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no voltages" in err


def test_a_gap_in_the_samples_cuts_the_experiment_and_a_timeout_zeroes_the_driver():
    from arnnedvsc_ros.identify.data import Experiment, applied_by_driver, contiguous

    values = preset(10.0)
    h = values["sample_time"]
    n = 2000
    stamps = (np.arange(n) * h * 1e9).astype(np.int64)
    stamps[1200:] += int(0.7e9)  # 0.7 s of samples lost by the recorder
    e = Experiment("x", h, np.ones((n, 2)), np.zeros((n, 2)), values, True, stamps=stamps)
    pieces = contiguous(e, shortest=1.0)
    assert [len(p.u) for p in pieces] == [1200, 800] and pieces[1].name == "x#1"
    assert len(contiguous(e, shortest=2.1)) == 1  # 800 samples = 2 s: dropped
    # no answer for 30 samples: the driver holds the last command 50 ms (20 samples), then 0
    u = np.tile([[3.0, -3.0]], (60, 1))
    answered = np.ones(60, bool)
    answered[10:40] = False
    out = applied_by_driver(u, answered, values)
    assert np.all(out[:30] == u[:30]) and np.all(out[30:40] == 0.0)
    assert np.all(out[40:] == u[40:])
