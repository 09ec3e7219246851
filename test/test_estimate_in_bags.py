"""The law's estimate of Y (the robot loop's filtered [v, w]) travels in controller/state:
a sim bag read back by the analysis gives the offline trace's estimate, a lock-step run's
bag (real nodes over DDS, the real recorder) gives the same, a law without one gives
none, and a bag written before the estimate was recorded still analyses."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from ros_helpers import needs_ros, process_env

from arnnedvsc_ros import params, topics
from arnnedvsc_ros.analysis.load import load_run
from arnnedvsc_ros.bag import simbag
from arnnedvsc_ros.offline import run_set

REPO = Path(__file__).resolve().parents[1]
ROBOT = REPO / "config" / "dmr_robot.yaml"
PAPER = REPO / "config" / "dmr_circle.yaml"
DURATION = 0.5


def _offline(config: Path):
    values = params.load(config, {"sim.duration": DURATION})
    return values, run_set(values).trace


def test_a_sim_bag_gives_the_offline_estimate(tmp_path: Path) -> None:
    values, trace = _offline(ROBOT)
    assert trace.y_est is not None and np.isfinite(trace.y_est[1:]).all()
    simbag.write_trace(trace, values, tmp_path / "bag")
    run = load_run(tmp_path / "bag")
    assert run.y_est is not None and run.y_est.shape == trace.y_est.shape
    # the estimate is a filtered Y, not Y itself (else this test could not tell them apart)
    assert np.nanmax(np.abs(trace.y_est - trace.y)) > 1e-3
    np.testing.assert_array_equal(run.y_est, trace.y_est)


def test_a_law_without_an_estimate_and_an_older_bag_have_none(tmp_path: Path,
                                                             monkeypatch) -> None:
    values, trace = _offline(PAPER)
    assert trace.y_est is None  # the paper's law feeds back the measurement itself
    simbag.write_trace(trace, values, tmp_path / "paper")
    assert load_run(tmp_path / "paper").y_est is None
    # a bag of the labels before the estimate: the same run analyses, without one
    values, trace = _offline(ROBOT)
    monkeypatch.setattr(topics, "STATE_LABELS", topics.STATE_LABELS[:-2])
    assert "y_est_v" not in topics.STATE_LABELS
    simbag.write_trace(trace, values, tmp_path / "old")
    monkeypatch.undo()
    old = load_run(tmp_path / "old")
    assert old.y_est is None and old.y_true is not None
    np.testing.assert_array_equal(old.y, load_run(tmp_path / "old").y)


@needs_ros
def test_a_lockstep_bag_has_the_robot_loops_estimate(tmp_path: Path, procs) -> None:
    env = process_env(tmp_path)
    env["TMPDIR"] = str(tmp_path)
    run = subprocess.Popen(
        [sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config", str(ROBOT), "--mode",
         "lockstep", "--duration", str(DURATION), "--out", "out", "--bag", "out/bag",
         "--quiet"], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True)
    procs.append(run)
    _, err = run.communicate(timeout=240)
    assert run.returncode == 0, err
    got = load_run(tmp_path / "out" / "bag")
    _, trace = _offline(ROBOT)
    assert got.y_est is not None and np.isfinite(got.y_est[1:]).all()
    # lock-step is the offline loop over DDS: the estimate sample by sample too
    k = np.rint(got.t / (trace.t[1] - trace.t[0])).astype(int)  # sample k at k h
    inside = k < len(trace.t)
    assert inside.sum() >= 0.9 * len(trace.t)
    assert np.max(np.abs(got.y_est[inside] - trace.y_est[k[inside]])) <= 1e-9
    assert got.y_true is not None  # the plot draws the estimate beside the true motion
