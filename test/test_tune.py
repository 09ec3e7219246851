"""``arnnedvsc tune``: SPEC checks, valid trials only, failures scored, kill -9 and resume,
and a best.yaml that sim, run and a real controller node accept as is."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
import yaml
from ros_helpers import REPO, Nodes, Probe, needs_ros, process_env, ros_domain

from arnnedvsc_ros.cli import main
from arnnedvsc_ros.sweep.spec import draw
from arnnedvsc_ros.tune import run_tune
from arnnedvsc_ros.tune.objective import Objective
from arnnedvsc_ros.tune.outputs import write_trials
from arnnedvsc_ros.tune.space import overrides_of, parse_space

TINY = REPO / "test" / "data" / "tune_tiny.yaml"


def _spec(tmp_path: Path, name: str = "spec.yaml", **changes) -> Path:
    """The tiny spec with top-level keys replaced (None drops a key)."""
    doc = yaml.safe_load(TINY.read_text())
    for k, v in changes.items():
        if v is None:
            doc.pop(k, None)
        else:
            doc[k] = v
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", "tune", *args],
                          capture_output=True, text=True, timeout=120, cwd=REPO, env=env)


# --- a bad SPEC is refused up front ---------------------------------------------------------

@pytest.mark.parametrize(("change", "names"), [
    ({"space": {"dvsc.nope": {"low": 0.1, "high": 1.0}}}, ["space.dvsc.nope", "unknown"]),
    ({"space": {"dvsc.mu": {"low": 0.0, "high": 0.5}}}, ["space.dvsc.mu", "low", "(0, 1)"]),
    ({"space": {"dvsc.c2": {"low": 0.5, "high": 1.5}}}, ["space.dvsc.c2", "high", "(0, 1]"]),
    ({"space": {}}, ["space", "empty"]),
    ({"space": None}, ["space", "empty"]),
    ({"space": {"arnn.eta": {"low": 0.1, "high": 0.2}}}, ["arnn.eta", "arnn.eta[*]"]),
    ({"space": {"arnn.eta[4]": {"low": 0.1, "high": 0.2}}}, ["arnn.eta[4]", "0..3"]),
    ({"space": {"arnn.eta[*]": {"low": 0.1, "high": 0.2},
                "arnn.eta[2]": {"low": 0.1, "high": 0.2}}}, ["arnn.eta[2]", "overlaps"]),
    ({"space": {"dvsc.c1": {"low": 1.5, "high": 0.5}}}, ["space.dvsc.c1", "low < high"]),
    ({"space": {"dvsc.gain_form": {"choices": ["shifted", "bent"]}}},
     ["space.dvsc.gain_form", "bent"]),
    ({"space": {"reference.radius": {"low": 1.0, "high": 2.0}}},
     ["reference.radius", "random"]),
    ({"objective": {"weights": {"rms_vv": 1.0}}}, ["objective.weights.rms_vv", "unknown metric"]),
    ({"objective": {"weights": {"rms_v": 1.0}, "constraints": {"du_max": 2.0}}},
     ["objective.constraints.du_max"]),
    ({"base": "no_such_preset.yaml"}, ["base", "no such preset"]),
    ({"seeds": 0}, ["sweep.seeds"]),
    ({"grid": {"dvsc.c1": [1.0]}}, ["SPEC", "grid"]),
    ({"objective": {"weights": {"rms_v": 1.0},
                    "ablation": {"set": {"dvsc.c1": 1.0}, "scenarios": ["floor"]}}},
     ["objective.ablation.scenarios", "floor", "nominal, mismatch"]),
    ({"objective": {"weights": {"rms_v": 1.0},
                    "ablation": {"set": {"dvsc.nope": 1.0}, "scenarios": ["nominal"]}}},
     ["objective.ablation.set.dvsc.nope", "unknown parameter"]),
    ({"objective": {"weights": {"rms_v": 1.0},
                    "ablation": {"set": {"dvsc.c2": 1.5}, "scenarios": ["nominal"]}}},
     ["objective.ablation.set.dvsc.c2", "(0, 1]"]),
    ({"objective": {"weights": {"rms_v": 1.0}, "ablation": {
        "set": {"dvsc.c1": 1.0}, "scenarios": ["nominal"], "min_ratio": 0}}},
     ["objective.ablation.min_ratio", "> 0"]),
    ({"objective": {"weights": {"rms_v": 1.0}, "ablation": {"scenarios": ["nominal"]}}},
     ["objective.ablation", "{set, scenarios, min_ratio, weight}"]),
])
def test_a_bad_spec_is_one_line_naming_it(tmp_path, capsys, change, names):
    rc = main(["tune", str(_spec(tmp_path, **change)), "--trials", "2", "--out",
               str(tmp_path / "out"), "--workers", "1", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1, err
    for n in names:
        assert n in err, err
    assert not (tmp_path / "out" / "study.db").exists()  # refused before any trial


def test_a_bad_spec_exits_without_a_traceback(tmp_path):
    r = _cli(str(_spec(tmp_path, space={"dvsc.mu": {"low": 0.0, "high": 0.5}})), "--trials",
             "2", "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert "space.dvsc.mu" in r.stderr


@pytest.mark.parametrize(("blocked", "extra", "message"), [
    ("optuna", [], "needs Optuna: pip install 'optuna==5.0.0' (or the package's [tune] extra)"),
    ("cmaes", ["--sampler", "cmaes"],
     "--sampler cmaes needs the cmaes package: pip install 'cmaes==0.13.1'"),
])
def test_a_missing_package_is_one_line_naming_the_pip_install(tmp_path, blocked, extra,
                                                              message):
    args = ["tune", str(TINY), "--trials", "1", "--out", str(tmp_path / "out"), "--workers",
            "1", *extra]
    code = (f"import sys; sys.modules[{blocked!r}] = None; from arnnedvsc_ros.cli import main; "
            f"sys.exit(main({args!r}))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, cwd=REPO)
    assert r.returncode == 1
    assert r.stderr.strip() == f"arnnedvsc tune: {message}"
    assert not (tmp_path / "out").exists()


def test_the_cmaes_sampler_runs_a_study(tmp_path):
    _, study, c = run_tune(TINY, tmp_path, 5, workers=1, sampler="cmaes", progress=False)
    assert c["finished"] == 5
    points = [tuple(t.params.values()) for t in study.trials]
    assert len(set(points)) == len(points)  # it moves: no point twice


def test_a_study_of_another_spec_is_refused(tmp_path):
    out = tmp_path / "out"
    run_tune(_spec(tmp_path, "a.yaml"), out, 1, workers=1, progress=False)
    r = _cli(str(_spec(tmp_path, "b.yaml", seed=7)), "--trials", "2", "--out", str(out))
    assert r.returncode == 1 and "another spec" in r.stderr and "Traceback" not in r.stderr


# --- the search space -------------------------------------------------------------------------

def test_array_elements_are_tuned_one_by_one_or_tied():
    dims = parse_space({"arnn.eta[1]": {"low": 0.1, "high": 0.2},
                        "arnn.eta[3]": {"low": 0.1, "high": 0.2},
                        "surface.h1[*]": {"low": 0.0, "high": 0.5}})
    base = {"arnn.eta": [0.15] * 4, "surface.h1": [0.2, 0.2]}
    got = overrides_of(dims, {"arnn.eta[1]": 0.11, "arnn.eta[3]": 0.13, "surface.h1[*]": 0.4},
                       base)
    assert got == {"arnn.eta": [0.15, 0.11, 0.15, 0.13], "surface.h1": [0.4, 0.4]}
    assert base["arnn.eta"] == [0.15] * 4  # the base is not modified


def test_constraints_and_missing_metrics_are_failures():
    obj = Objective({"rms_v_true": 1.0, "chattering": 0.5}, {"saturation_fraction": (None, 0.1)},
                    failure_score=7.0)
    ok = {"status": "ok", "metrics": {"rms_v_true": 0.2, "chattering": 0.4,
                                      "saturation_fraction": 0.05}}
    assert obj.run_score(ok) == (pytest.approx(0.2 + 0.5 * 0.4), "")
    sat = {"status": "ok", "metrics": {**ok["metrics"], "saturation_fraction": 0.3}}
    assert obj.run_score(sat)[0] == 7.0 and "saturation_fraction" in obj.run_score(sat)[1]
    nan = {"status": "ok", "metrics": {**ok["metrics"], "chattering": None}}
    assert obj.run_score(nan)[0] == 7.0 and "chattering" in obj.run_score(nan)[1]
    gone = {"status": "ok", "metrics": {"rms_v_true": 0.2, "saturation_fraction": 0.0}}
    assert obj.run_score(gone)[0] == 7.0
    assert obj.run_score({"status": "diverged", "metrics": {}})[0] == 7.0


def test_the_ablation_penalty_is_the_weighted_shortfall_of_the_ratio():
    from arnnedvsc_ros.tune.objective import Ablation

    ab = Ablation({"arnn.gamma": [0.0] * 4}, ("nominal",), min_ratio=2.0, weight=0.5)
    assert ab.penalty(0.01, 0.015) == pytest.approx(0.5 * (2.0 - 1.5))
    assert ab.penalty(0.01, 0.01) == pytest.approx(0.5)
    assert ab.penalty(0.01, 0.03) == 0.0       # the part matters more than asked: no cost
    assert ab.penalty(0.01, math.inf) == 0.0   # without it the run fails: it matters


def test_an_ablation_that_changes_nothing_costs_weight_times_the_shortfall(tmp_path):
    # the ablation sets the base preset's own value, so every twin scores as its run: the
    # ratio is 1 and each run of the ablated scenario pays weight * (min_ratio - 1)
    plain = _spec(tmp_path, "plain.yaml", prune=False)
    doc = yaml.safe_load(plain.read_text())
    doc["objective"]["ablation"] = {"set": {"dvsc.c2": 0.98}, "scenarios": ["mismatch"],
                                    "min_ratio": 3.0, "weight": 0.25}
    ablated = tmp_path / "ablated.yaml"
    ablated.write_text(yaml.safe_dump(doc, sort_keys=False))
    _, s0, _ = run_tune(plain, tmp_path / "a", 1, workers=1, progress=False)
    _, s1, _ = run_tune(ablated, tmp_path / "b", 1, workers=1, progress=False)
    t0, t1 = s0.trials[0], s1.trials[0]
    assert t0.params == t1.params  # trial 0: the base preset's point in both
    assert t1.user_attrs["score:nominal"] == pytest.approx(t0.user_attrs["score:nominal"])
    assert t1.user_attrs["score:mismatch"] == pytest.approx(
        t0.user_attrs["score:mismatch"] + 0.25 * (3.0 - 1.0))


# --- every trial is valid ---------------------------------------------------------------------

def test_a_sampled_set_that_breaks_a_rule_is_pruned_with_the_rule(tmp_path):
    out = tmp_path / "out"
    spec, study, c = run_tune(TINY, out, 10, workers=1, progress=False)
    write_trials(spec, study, out)
    rows = {int(r["number"]): r for r in csv.DictReader((out / "trials.csv").open())}
    invalid = 0
    for t in study.trials:
        # the base preset has arnn.ns1 = 1.0, and params.validate demands n_s1 > n_s2
        breaks = t.params["arnn.ns2"] >= 1.0
        assert ("invalid" in t.user_attrs) == breaks, t
        if breaks:
            invalid += 1
            assert t.state.name == "PRUNED"
            assert "n_s1 > n_s2" in t.user_attrs["invalid"]
            assert "n_s1 > n_s2" in rows[t.number]["reason"]
            assert t.user_attrs.get("runs", 0) == 0  # nothing ran
    assert invalid >= 1 and c["invalid"] == invalid
    assert c["finished"] == 10 and len(rows) == 10
    # trial 0 is the base preset's own point (config/dmr_circle.yaml), so the best is never
    # worse than the base
    assert study.trials[0].params == {"dvsc.c1": 1.1, "arnn.eta[*]": 0.15, "arnn.ns2": 0.9}
    assert study.best_value <= study.trials[0].value


def test_a_failing_run_scores_as_a_failure_and_the_study_goes_on(tmp_path):
    # a torque constant of 1e-300 makes the nominal model's input matrix singular: the law
    # cannot be built and the run ends with status error
    spec = _spec(tmp_path, space={"dmr.torque_constant[*]": {"choices": [0.03, 1e-300]},
                                  "dvsc.c1": {"low": 0.9, "high": 1.3}},
                 prune=False, objective={"weights": {"rms_v_true": 1.0},
                                         "failure_score": 5.0})
    _, study, c = run_tune(spec, tmp_path / "out", 8, workers=1, progress=False)
    assert c["finished"] == 8 and c["complete"] == 8
    bad = [t for t in study.trials if t.params["dmr.torque_constant[*]"] == 1e-300]
    good = [t for t in study.trials if t.params["dmr.torque_constant[*]"] == 0.03]
    assert bad and good
    for t in bad:
        assert t.value == 5.0 and t.user_attrs["failed_runs"] == t.user_attrs["runs"] == 4
        assert "error" in t.user_attrs["failures"][0]
    for t in good:
        assert t.value < 5.0 and t.user_attrs["failed_runs"] == 0


# --- kill -9, then resume ---------------------------------------------------------------------

def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def _states(db: Path) -> dict[int, str]:
    """Trial number -> state, read straight from the SQLite file, read-only."""
    import sqlite3

    try:
        with contextlib.closing(sqlite3.connect(f"file:{db}?mode=ro", uri=True)) as c:
            return dict(c.execute("SELECT number, state FROM trials").fetchall())
    except sqlite3.OperationalError:  # not created yet
        return {}


def test_kill_9_mid_study_then_resume_loses_and_repeats_no_trial(tmp_path, procs):
    # long enough runs that a trial is seen RUNNING: the compiled path runs a 0.5 s run in
    # well under a millisecond, and a whole study of those could end between two polls
    spec = _spec(tmp_path, set={"sim.duration": 60.0, "reference.ramp_time": 0.1})
    out, n = tmp_path / "out", 20
    env = dict(os.environ, PYTHONPATH=f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    p = subprocess.Popen([sys.executable, "-m", "arnnedvsc_ros.cli", "tune", str(spec),
                          "--trials", str(n), "--out", str(out), "--workers", "2", "--quiet"],
                         cwd=REPO, env=env, start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs.append(p)
    deadline = time.monotonic() + 120
    workers: list[int] = []
    while time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
        states = _states(out / "study.db")  # read-only: never races the tune's own writes
        done = [k for k, s in states.items() if s in ("COMPLETE", "PRUNED")]
        if len(done) >= 3 and "RUNNING" in states.values():
            workers = _children(p.pid)
            os.kill(p.pid, signal.SIGKILL)  # the tune process only: its workers must follow
            p.wait(10)
            break
    assert p.returncode == -signal.SIGKILL, f"the study never had 3 finished trials and " \
        f"one running (tune exit code {p.returncode})"
    assert len(workers) == 2
    end = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < end:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "a worker outlived the killed tune"
    running = [k for k, s in _states(out / "study.db").items() if s == "RUNNING"]
    before = {t.number: (t.state.name, t.value, t.params)
              for t in optuna.load_study(study_name="arnnedvsc-tune",
                                         storage=f"sqlite:///{out / 'study.db'}").trials
              if t.state.is_finished()}
    spec_obj, study, c = run_tune(spec, out, n, workers=1, resume=True, progress=False)
    trials = study.trials
    finished = [t for t in trials if t.state.name in ("COMPLETE", "PRUNED")]
    assert len(finished) == n and c["finished"] == n
    assert not [t for t in trials if t.state.name in ("RUNNING", "WAITING")]
    for num, (state, value, params) in before.items():  # nothing finished was lost or redone
        t = trials[num]
        assert (t.state.name, t.value, t.params) == (state, value, params)
    interrupted = [t for t in trials if t.state.name == "FAIL"]
    assert running and [t.number for t in interrupted] == running
    for t in interrupted:  # each killed trial was redone exactly once, at the same point
        redos = [r for r in trials if r.user_attrs.get("redo_of") == t.number]
        assert len(redos) == 1 and redos[0].state.is_finished()
        # (a kill between the ask and the last draw leaves a partial point: the redo keeps
        # what was drawn and draws the rest)
        assert t.params.items() <= redos[0].params.items()
    assert sum(1 for _ in csv.DictReader(write_trials(spec_obj, study, out).open())) \
        == len(trials)


# --- best.yaml ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    out = tmp_path_factory.mktemp("tuned")
    r = _cli(str(TINY), "--trials", "6", "--out", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return out, json.loads(r.stdout), r.stderr


def test_the_tune_writes_best_yaml_trials_csv_and_plots(tuned):
    out, summary, stderr = tuned
    # not a terminal: whole progress lines, no carriage returns; the last one is the total
    assert "\r" not in stderr
    assert stderr.strip().splitlines()[-1].startswith("tune: 6/6 trials (")
    for name in ("best.yaml", "trials.csv", "history.png", "importances.png",
                 "best_run/outputs.png", "best_run/voltages.png", "best_run/path.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 6 == summary["finished"]
    head = (out / "best.yaml").read_text().splitlines()
    assert head[0].startswith(f"# arnnedvsc tune: the best of 6 trials is "
                              f"#{summary['best_number']}, score")
    assert any(h.startswith("# spec: ") and "sha256" in h for h in head)
    assert any(h.startswith("# date: 20") for h in head)


def test_best_yaml_runs_in_sim_with_the_score_the_tune_gave_it(tuned, tmp_path):
    """``arnnedvsc sim`` on best.yaml, at each seed's drawn radius, reproduces the nominal
    scenario's score from its own metrics.json with the documented weighted sum."""
    out, summary, _ = tuned
    study = optuna.load_study(study_name="arnnedvsc-tune",
                              storage=f"sqlite:///{out / 'study.db'}")
    best = study.trials[summary["best_number"]]
    scores = []
    for seed in (0, 1):
        radius = draw("reference.radius", {"uniform": [2.5, 3.25]}, seed)
        rc = main(["sim", "--config", str(out / "best.yaml"), "--set", f"seed={seed}",
                   "--set", f"reference.radius={radius!r}", "--out", str(tmp_path / str(seed)),
                   "--no-plots", "--quiet"])
        assert rc == 0
        m = json.loads((tmp_path / str(seed) / "metrics.json").read_text())
        # nominal plant, no noise: the measured output is the true one
        scores.append(m["rms_v"] + 0.125 * m["rms_omega"] + 0.01 * m["chattering"])
    assert math.fsum(scores) / 2 == pytest.approx(best.user_attrs["score:nominal"], rel=1e-9)


def test_best_yaml_runs_in_arnnedvsc_run(tuned, tmp_path):
    out, _, _ = tuned
    env = process_env(tmp_path)
    r = subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config",
                        str(out / "best.yaml"), "--mode", "lockstep", "--duration", "0.2",
                        "--out", str(tmp_path / "run"), "--quiet"],
                       capture_output=True, text=True, timeout=180, env=env, cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["steps"] == 80


@needs_ros
def test_best_yaml_starts_a_real_controller_node(tuned, tmp_path):
    from test_nodes_params import _get

    out, _, _ = tuned
    tuned_c1 = yaml.safe_load((out / "best.yaml").read_text())["/**"]["ros__parameters"][
        "dvsc.c1"]
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = Probe()
        try:
            ctrl = nodes.start("controller", params_file=out / "best.yaml")
            assert _get(probe, "controller", "dvsc.c1") == tuned_c1
            assert _get(probe, "controller", "arnn.eta") == pytest.approx(
                yaml.safe_load((out / "best.yaml").read_text())["/**"]["ros__parameters"][
                    "arnn.eta"])
            assert ctrl.poll() is None, ctrl.output()
        finally:
            probe.close()
            nodes.stop()



def test_the_robot_spec_covers_15_gains_over_10_scenarios_x_2_seeds():
    from arnnedvsc_ros.tune import load_tune_spec

    spec = load_tune_spec(REPO / "config" / "tune_robot.yaml")
    groups = spec.groups({})
    assert len(spec.space) >= 15
    assert len(groups) >= 10 and all(len(tasks) >= 2 for _, tasks in groups)


def test_the_learning_spec_tunes_the_learning_only_and_asks_it_to_matter():
    from arnnedvsc_ros.tune import load_tune_spec

    robot = load_tune_spec(REPO / "config" / "tune_robot.yaml")
    learning = load_tune_spec(REPO / "config" / "tune_learning.yaml")
    names = {d.name for d in learning.space}
    assert names == {"arnn.gamma_relative", "robot.learning_noise_level_relative",
                     "robot.learning_filter_time_constant", "robot.learn_in_stick_band"}
    assert [n for n, _ in learning.groups({})] == [n for n, _ in robot.groups({})]
    ab = learning.objective.ablation
    assert ab is not None and ab.min_ratio == 2.0 and "friction_1.5" in ab.scenarios
    twin = learning.ablated_tasks(learning.groups({})[0][1])[0]["values"]
    assert twin["arnn.gamma"][:3] == [1e-12] * 3


def test_dask_trials_equal_local_trials(tmp_path):
    import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        _, dask_study, _ = run_tune(TINY, tmp_path / "dask", 4, workers=1,
                                    scheduler=cluster.scheduler_address, progress=False)
    _, local_study, _ = run_tune(TINY, tmp_path / "local", 4, workers=1, progress=False)
    # one trial at a time and the same seeded sampler: the same points, the same scores
    got = [(t.state.name, t.params, t.value) for t in dask_study.trials]
    assert got == [(t.state.name, t.params, t.value) for t in local_study.trials]
    assert sum(t.state.name == "COMPLETE" for t in dask_study.trials) >= 2
