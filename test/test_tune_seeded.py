"""A tune that reproduces and starts from its base: trial 0 is the base preset exactly (or
the spec is refused), the same seed gives the same trials for one or two workers, and the
best is reported against the base on the same runs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from ros_helpers import REPO
from test_tune import _spec

from arnnedvsc_ros.cli import main
from arnnedvsc_ros.tune import run_tune


def _points(study) -> list[tuple[int, str, dict, float | None]]:
    return [(t.number, t.state.name, t.params, t.value) for t in study.trials]


def test_a_base_value_outside_its_range_is_refused_in_one_line(tmp_path, capsys):
    # the tiny spec's base (dmr_circle.yaml) has dvsc.c1 = 1.1, below this range
    base_c1 = yaml.safe_load((REPO / "config" / "dmr_circle.yaml").read_text())[
        "/**"]["ros__parameters"]["dvsc"]["c1"]
    spec = _spec(tmp_path, space={"dvsc.c1": {"low": base_c1 + 0.1, "high": 1.9}})
    rc = main(["tune", str(spec), "--trials", "1", "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "space.dvsc.c1" in err[0] and f"{base_c1:g} lies outside the range" in err[0]
    assert not (tmp_path / "out").exists()


def test_the_shipped_specs_hold_the_robot_preset():
    from arnnedvsc_ros.tune import load_tune_spec
    from arnnedvsc_ros.tune.space import base_point

    for name in ("tune_robot.yaml", "tune_learning.yaml"):
        spec = load_tune_spec(REPO / "config" / name)
        assert len(base_point(spec.space, spec.base_values)) == len(spec.space), name


def test_trial_0_is_the_base_and_the_same_seed_gives_the_same_trials_for_1_and_2_workers(
        tmp_path, capsys):
    # no pruning: whether a trial is pruned depends on which others had finished (docs)
    spec = _spec(tmp_path, prune=False)
    _, one, _ = run_tune(spec, tmp_path / "a", 4, workers=1, progress=False, seed=5)
    _, again, _ = run_tune(spec, tmp_path / "b", 4, workers=1, progress=False, seed=5)
    _, two, _ = run_tune(spec, tmp_path / "c", 4, workers=2, progress=False, seed=5)
    _, other, _ = run_tune(spec, tmp_path / "d", 2, workers=1, progress=False, seed=6)
    assert _points(one) == _points(again)
    # two workers finish trials in any order, but each number holds the same point and score
    assert sorted(_points(two)) == sorted(_points(one))
    assert other.trials[1].params != one.trials[1].params  # the seed matters
    # trial 0: the base preset's values, read from its file, in every dimension
    base = yaml.safe_load((REPO / "config" / "dmr_circle.yaml").read_text())["/**"][
        "ros__parameters"]
    assert one.trials[0].params == {"dvsc.c1": base["dvsc"]["c1"],
                                    "arnn.eta[*]": base["arnn"]["eta"][0],
                                    "arnn.ns2": base["arnn"]["ns2"]}
    # the report: the best next to the base on the same runs
    rc = main(["tune", str(spec), "--trials", "4", "--workers", "1", "--seed", "5", "--out",
               str(tmp_path / "a"), "--quiet", "--no-plots"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    t0 = one.trials[0]
    assert summary["seed"] == 5 and summary["base_number"] == 0
    assert summary["base_score"] == t0.value
    done = [t for t in one.trials if t.state.name == "COMPLETE"]
    best = min(done, key=lambda t: t.value)
    if best.number == 0:
        assert summary["versus_base"].startswith("the best is the base preset itself")
    else:
        assert summary["versus_base"].startswith(
            f"best trial #{best.number} scored {best.value:.6g} against the base preset's "
            f"{t0.value:.6g} (trial #0) on the same 4 runs: ")
    head = (tmp_path / "a" / "best.yaml").read_text().splitlines()
    assert f"# {summary['versus_base']}" in head
    # and a DIR of another seed is refused
    rc = main(["tune", str(spec), "--trials", "4", "--seed", "6", "--out",
               str(tmp_path / "a"), "--quiet", "--no-plots"])
    assert rc == 1 and "--seed 5" in capsys.readouterr().err


def test_the_robot_spec_sizes_follow_the_base_robot(tmp_path):
    """config/tune_robot.yaml on another robot (only `base:` changed): the payload, the
    pushes, the traction, the circle, omega's weight and the voltage walls scale with that
    robot's constants; on the paper's DMR they are issue 8's sizes."""
    from arnnedvsc_ros import params
    from arnnedvsc_ros.tune import load_tune_spec

    paper = load_tune_spec(REPO / "config" / "tune_robot.yaml")
    doc = yaml.safe_load((REPO / "config" / "dmr_robot.yaml").read_text())
    p = doc["/**"]["ros__parameters"]
    p["dmr"] = {"mass": 4.0, "inertia": 0.05, "wheel_separation": 0.2}
    p["plant"]["supply_voltage"] = p["controller"]["voltage_limit"] = 12.0
    p["reference"].update(radius=1.0, omega=0.4)
    (tmp_path / "small.yaml").write_text(yaml.safe_dump(doc))
    spec_doc = yaml.safe_load((REPO / "config" / "tune_robot.yaml").read_text())
    spec_doc["base"] = str(tmp_path / "small.yaml")
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec_doc))
    small = load_tune_spec(tmp_path / "spec.yaml")

    def scenario(spec, name):
        return dict(spec.groups({}))[name]

    for spec, mass, inertia, half, supply, radius in ((paper, 20.0, 0.5, 0.125, 24.0, 3.0),
                                                      (small, 4.0, 0.05, 0.1, 12.0, 1.0)):
        assert scenario(spec, "payload")[0]["values"]["scenario.payload_mass"] == \
            pytest.approx(0.5 * mass)
        v = scenario(spec, "disturbance")[0]["values"]
        assert v["scenario.disturbance_force"] == pytest.approx(0.75 * mass)
        assert v["scenario.disturbance_torque"] == pytest.approx(6.0 * inertia)
        assert scenario(spec, "slip")[0]["values"]["scenario.traction_force"] == \
            pytest.approx(1.5 * mass)
        radii = [t["values"]["reference.radius"] for _, ts in spec.groups({}) for t in ts]
        assert min(radii) >= 0.8333 * radius and max(radii) <= 1.0834 * radius
        assert spec.objective.weights["rms_omega_true"] == pytest.approx(half)
        assert spec.objective.constraints["chattering"][1] == pytest.approx(supply / 480)
    # the same seed draws the same multiple of each robot's radius
    a = [t["values"]["reference.radius"] for t in scenario(paper, "nominal")]
    b = [t["values"]["reference.radius"] for t in scenario(small, "nominal")]
    assert np.allclose(np.array(b) * 3.0, a, rtol=1e-12)
    # a relative size naming no parameter is refused in one line
    bad = dict(spec_doc, scenarios={"payload": {"scenario.payload_mass":
                                                {"of": "dmr.mas", "times": 0.5}}})
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(bad))
    with pytest.raises(params.ParameterError, match=r"scenario\.payload_mass\.of"):
        load_tune_spec(tmp_path / "bad.yaml")
