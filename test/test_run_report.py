"""One run, one set of numbers: a real-time run's summary and metrics.json against the
analysis of its own bag, and a dropout that both report as a safety event with its time.

The nodes run as real processes over DDS (``arnnedvsc run --bag``), the recorder writes a
real bag, ``arnnedvsc analyze`` reads it back.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_helpers import CONFIG, needs_ros, process_env

pytestmark = needs_ros

# the counts the plant keeps (core/metrics.PLANT_COUNTS): the same number everywhere
COUNTS = ("late_periods", "late_fraction", "missed_deadlines", "command_timeouts",
          "dropped_commands", "clipped_commands", "late_replies")


def _cli(tmp_path: Path, *args: str, **kw) -> subprocess.Popen:
    env = process_env(tmp_path)
    env["TMPDIR"] = str(tmp_path)
    return subprocess.Popen([sys.executable, "-m", "arnnedvsc_ros.cli", *args], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **kw)


def _run_and_analyze(tmp_path: Path, procs, duration: str, during=None) -> tuple[dict, dict,
                                                                                    str, str]:
    # a namespace of its own: another session's nodes in the same ROS domain (a parallel test
    # run on this machine) must not answer this plant
    run = _cli(tmp_path, "run", "--config", str(CONFIG), "--mode", "realtime", "--duration",
               duration, "--out", "out", "--bag", "out/bag", "--quiet", "--keep-temp",
               "--namespace", f"report{os.getpid()}_{sum(map(ord, tmp_path.name))}")
    procs.append(run)
    if during is not None:
        during(run)
    out, err = run.communicate(timeout=240)
    assert run.returncode == 0, err
    an = _cli(tmp_path, "analyze", "out/bag", "--out", "an", "--quiet", "--no-plots")
    procs.append(an)
    an_out, an_err = an.communicate(timeout=240)
    assert an.returncode == 0, an_err
    summary = json.loads((tmp_path / "out" / "metrics.json").read_text())
    analysis = json.loads((tmp_path / "an" / "metrics.json").read_text())
    assert list(analysis) == ["out"]  # the bag out/bag is labelled by its run's folder
    return summary, analysis["out"], out, an_out


def test_realtime_summary_equals_its_bag_analysis(tmp_path, procs):
    summary, analysis, printed, _ = _run_and_analyze(tmp_path, procs, "4")
    # the run's samples: 4 s at 2.5 ms, in both (not "those with a reference" in one)
    assert summary["steps"] == analysis["steps"] == analysis["plant_steps"] == 1600
    for key in COUNTS:
        assert summary[key] == analysis[key], (key, summary[key], analysis[key])
    # the printed summary shows the same count as the file
    assert f"late_periods         {summary['late_periods']}" in printed
    assert summary["unanswered_states"] == analysis["unanswered_states"]
    assert summary["learning_fraction"] == pytest.approx(analysis["learning_fraction"],
                                                         abs=1e-12)
    assert summary["safety_events"] == analysis["safety_events"]
    # tracking: one definition (every sample, Y from wheel_states, U as the driver held it),
    # computed from what two subscribers received of the same messages
    for key in ("rms_v", "rms_omega", "iae_v", "chattering", "peak_voltage", "rms_pos",
                "max_pos_err", "saturation_fraction"):
        assert summary[key] == pytest.approx(analysis[key], rel=1e-6, abs=1e-12), key


def _children(pid: int) -> dict[int, str]:
    """pid -> command line of the processes whose parent is ``pid``."""
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            if ppid == pid:
                out[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, IndexError, ValueError):
            continue
    return out


def _freeze(run: subprocess.Popen, tmp_path: Path, module: str, seconds: float) -> None:
    """SIGSTOP the run's node process ``module`` for ``seconds``, 2 s after the plant
    started (well inside a 5 s run, past the start-up)."""
    deadline = time.monotonic() + 120
    plant_log = None
    while time.monotonic() < deadline and run.poll() is None:
        logs = list(tmp_path.glob("arnnedvsc_run_*/plant_simulator.log"))
        if logs and "started" in logs[0].read_text(errors="replace"):
            plant_log = logs[0]
            break
        time.sleep(0.05)
    assert plant_log is not None, "the plant did not start"
    time.sleep(2.0)
    node = [p for p, cmd in _children(run.pid).items() if module in cmd]
    assert len(node) == 1, _children(run.pid)
    os.kill(node[0], signal.SIGSTOP)
    time.sleep(seconds)
    os.kill(node[0], signal.SIGCONT)


def test_a_dropout_is_a_timed_safety_event_in_summary_and_analysis(tmp_path, procs):
    """The controller is stopped (SIGSTOP) for 0.6 s mid-run: the plant applies 0 V after its
    50 ms command timeout; the summary and the analysis both list it, at the same time."""

    def freeze_controller(run: subprocess.Popen) -> None:
        _freeze(run, tmp_path, "nodes.controller", 0.6)

    summary, analysis, printed, an_printed = _run_and_analyze(tmp_path, procs, "5",
                                                              freeze_controller)
    assert summary["command_timeouts"] >= 1  # the plant's own count
    assert summary["command_timeouts"] == analysis["command_timeouts"]
    assert summary["safety_events"] == analysis["safety_events"]
    events = summary["safety_events"]
    # every 0 V timeout the plant counted is listed, at the samples the plant gave
    zeros = [e for e in events if e["kind"] == "command_timeout"]
    assert len(zeros) == summary["command_timeouts"], events
    # the stop: an unanswered stretch past the start-up, with a 0 V stretch that begins inside
    # it (one command timeout of wall time after the last command the plant took: 50 ms after
    # the stretch's start idle; later when the controller ran late before the stop, its late
    # replies to older states keeping the timeout fresh; sooner when the plant's ticks lag)
    pairs = [(g, z) for g in events if g["kind"] == "unanswered" and g["t"] > 1.0
             and g["duration_s"] > 0.15 for z in zeros
             if g["t"] < z["t"] < g["t"] + g["duration_s"]]
    assert pairs, events
    gap, zero = max(pairs, key=lambda p: p[0]["duration_s"])
    gap_end, zero_end = gap["t"] + gap["duration_s"], zero["t"] + zero["duration_s"]
    # and does not end long before it: after SIGCONT the controller's first commands answer
    # older states, which ends the 0 V (the driver takes them) a few samples before an answer
    # to the newest state closes the unanswered stretch (25 ms seen). How long after it the
    # 0 V may last is not bounded here: 2 samples idle, but beside a CPU hog once 0.34 s
    # (a 0.265 s unanswered stretch, a 0.55 s 0 V one; not explained yet)
    assert gap_end - 0.1 <= zero_end, (gap, zero)
    print(f"dropout: the 0 V ended {zero_end - gap_end:+.3f} s after the unanswered stretch")
    # both say so on the terminal, with the time (the longest 0 V stretches are listed)
    t0 = zero["t"]
    assert f"command_timeout at t = {t0:.3f} s" in printed
    assert f"command_timeout at t = {t0:.3f} s" in an_printed
    assert f"command_timeout {len(zeros)}" in printed.split("safety events:")[1].splitlines()[0]


def test_a_stalled_plant_lists_its_timeout_and_names_the_stall(tmp_path, procs):
    """The plant itself is stopped for 0.4 s: on waking, no command came for 50 ms of wall
    time, so it applies 0 V on a sample the controller did answer. The count and the list
    agree (the issue: "command_timeouts 1" counted, none listed), and what-it-shows names
    the stall."""

    # whatever the plant's executor takes first on waking, its overdue tick or the commands
    # queued meanwhile, the sample after the stop gets 0 V (the driver's timer fired during
    # it; when the queue was taken first and refreshed the timeout, 2 of 7 runs had no 0 V)
    def freeze_plant(run: subprocess.Popen) -> None:
        _freeze(run, tmp_path, "nodes.plant_simulator", 0.4)

    summary, analysis, printed, an_printed = _run_and_analyze(tmp_path, procs, "5",
                                                              freeze_plant)
    assert summary["command_timeouts"] >= 1
    for m in (summary, analysis):
        zeros = [e for e in m["safety_events"] if e["kind"] == "command_timeout"]
        assert len(zeros) == m["command_timeouts"], m["safety_events"]
    assert summary["safety_events"] == analysis["safety_events"]
    for text in (printed, an_printed):
        shows = text.split("what it shows:")[1].splitlines()[0]
        assert " s stall" in shows and "safety event" in shows, shows


@pytest.mark.parametrize("keep", [False, True])
def test_run_removes_its_temporary_folder_unless_kept(tmp_path, procs, keep):
    run = _cli(tmp_path, "run", "--config", str(CONFIG), "--mode", "lockstep", "--duration",
               "0.2", "--quiet", *(["--keep-temp"] if keep else []))
    procs.append(run)
    _, err = run.communicate(timeout=240)
    assert run.returncode == 0, err
    kept = list(tmp_path.glob("arnnedvsc_run_*"))
    if keep:
        assert len(kept) == 1 and (kept[0] / "plant_simulator.log").exists()
        assert f"kept the temporary folder {kept[0]}" in err
    else:
        assert kept == []
