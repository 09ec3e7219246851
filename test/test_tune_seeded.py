"""A tune that reproduces and starts from its base: trial 0 is the base preset exactly (or
the spec is refused), the same seed gives the same trials for one or two workers, and the
best is reported against the base on the same runs."""

from __future__ import annotations

import json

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
