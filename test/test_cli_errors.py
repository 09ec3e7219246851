"""What a newcomer's mistakes get: one line naming what was wrong, a non-zero exit, no
traceback, and no work done (no simulation, no node, no output) before the refusal.

Each case is one that was seen (issue 10 and the read-only directory of issue 11), fed to
the real ``arnnedvsc`` command in a fresh process.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_helpers import CONFIG, REPO, needs_ros, process_env


def arnnedvsc(tmp_path: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    env = process_env(tmp_path)
    env["TMPDIR"] = str(tmp_path)  # a run's temporary folder lands here (see the run tests)
    return subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", *args], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=timeout)


def refused(done: subprocess.CompletedProcess, *words: str) -> str:
    """Assert a one-line refusal naming ``words``; return the line."""
    assert done.returncode != 0, (done.stdout, done.stderr)
    assert "Traceback" not in done.stderr + done.stdout, done.stderr
    lines = [ln for ln in done.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, done.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@contextlib.contextmanager
def read_only_dir(path: Path) -> Iterator[Path]:
    """A directory nobody may create files in: immutable for root (who ignores mode bits),
    mode 555 for anyone else."""
    path.mkdir()
    root = os.geteuid() == 0
    if root:
        done = subprocess.run(["chattr", "+i", str(path)], capture_output=True, text=True)
        assert done.returncode == 0, f"chattr +i failed here: {done.stderr}"
    else:
        path.chmod(0o555)
    try:
        yield path
    finally:
        if root:
            subprocess.run(["chattr", "-i", str(path)], check=False)
        path.chmod(0o755)


SIM = ("sim", "--config", str(CONFIG), "--quiet")


# --- --set with a value that is not YAML --------------------------------------------------------

BAD_SET = "arnn.eta=[0.1,0.1,0.1,0.1"


def test_bad_set_yaml_in_sim(tmp_path):
    refused(arnnedvsc(tmp_path, *SIM, "--out", "o", "--set", BAD_SET), "arnn.eta", "YAML")
    assert not (tmp_path / "o").exists()


@needs_ros
def test_bad_set_yaml_in_run_starts_no_node(tmp_path):
    done = arnnedvsc(tmp_path, "run", "--config", str(CONFIG), "--out", "o", "--set", BAD_SET)
    refused(done, "arnn.eta", "YAML")
    assert not (tmp_path / "o").exists()
    assert not list(tmp_path.glob("arnnedvsc_run_*"))  # the runner never got that far


def test_bad_set_yaml_in_resim(tmp_path, offline_bag):
    refused(arnnedvsc(tmp_path, "resim", str(offline_bag), "--out", "o", "--set", BAD_SET),
            "arnn.eta", "YAML")
    assert not (tmp_path / "o").exists()


# --- a quoted number: refused offline as the nodes refuse it ---------------------------------

@pytest.mark.parametrize("command", [[*SIM, "--out", "o"], ["params", "--check"]])
def test_quoted_number_in_a_preset(tmp_path, command):
    preset = tmp_path / "quoted.yaml"
    preset.write_text(CONFIG.read_text().replace("c3: 400.0", "c3: '400.0'"))
    assert "c3: '400.0'" in preset.read_text()
    if command[0] == "sim":
        command = [c if c != str(CONFIG) else str(preset) for c in command]
    else:
        command = [*command, str(preset)]
    refused(arnnedvsc(tmp_path, *command), "dvsc.c3", "'400.0'", "double")
    assert not (tmp_path / "o").exists()


# --- --duration ---------------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["-1", "0", "0.001"])
def test_duration_that_gives_no_run(tmp_path, value):
    line = refused(arnnedvsc(tmp_path, *SIM, "--out", "o", "--duration", value), "--duration")
    assert "nan" not in line.lower()
    assert not (tmp_path / "o").exists()  # no silent 15 s run, no NaN metrics


@needs_ros
def test_run_duration_refused_once_before_any_node(tmp_path):
    done = arnnedvsc(tmp_path, "run", "--config", str(CONFIG), "--duration", "-1", "--out", "o")
    refused(done, "--duration")  # one line: not the runner's and then each node's refusal
    assert not list(tmp_path.glob("arnnedvsc_run_*"))
    assert not (tmp_path / "o").exists()


# --- --out on an existing file ------------------------------------------------------------------

@pytest.mark.parametrize("command", [
    [*SIM],
    ["reproduce"],
    ["analyze", "BAG"],
    pytest.param(["run", "--config", str(CONFIG), "--mode", "lockstep", "--duration", "0.1"],
                 marks=needs_ros),
])
def test_out_on_an_existing_file(tmp_path, command, request):
    target = tmp_path / "results.txt"
    target.write_text("keep me\n")
    if "BAG" in command:
        command = [str(request.getfixturevalue("offline_bag")) if c == "BAG" else c
                   for c in command]
    refused(arnnedvsc(tmp_path, *command, "--out", str(target)), "--out", "existing file")
    assert target.read_text() == "keep me\n"
    assert not list(tmp_path.glob("arnnedvsc_run_*"))


# --- read-only directories, existing bags -------------------------------------------------------

def test_sim_out_in_a_read_only_dir(tmp_path):
    with read_only_dir(tmp_path / "ro") as ro:
        refused(arnnedvsc(tmp_path, *SIM, "--out", str(ro / "o")), "--out", "cannot write")


def test_sim_bag_in_a_read_only_dir_refused_before_simulating(tmp_path):
    with read_only_dir(tmp_path / "ro") as ro:
        done = arnnedvsc(tmp_path, *SIM, "--out", "o", "--bag", str(ro / "bag"))
        refused(done, "--bag", "cannot write")
    assert not (tmp_path / "o").exists()


def test_sim_bag_onto_an_existing_bag_refused_before_simulating(tmp_path, offline_bag):
    before = sorted(p.name for p in offline_bag.iterdir())
    done = arnnedvsc(tmp_path, *SIM, "--out", "o", "--bag", str(offline_bag))
    refused(done, "--bag", "exists already", "bag directory")
    assert not (tmp_path / "o").exists()
    assert sorted(p.name for p in offline_bag.iterdir()) == before


@needs_ros
@pytest.mark.parametrize("option", ["--bag", "--out"])
def test_run_output_in_a_read_only_dir_starts_no_node(tmp_path, option):
    with read_only_dir(tmp_path / "ro") as ro:
        done = arnnedvsc(tmp_path, "run", "--config", str(CONFIG), "--mode", "lockstep",
                         "--duration", "0.1", option, str(ro / "x"))
        refused(done, option, "cannot write")
    assert not list(tmp_path.glob("arnnedvsc_run_*"))


@needs_ros
def test_run_bag_onto_an_existing_bag(tmp_path, offline_bag):
    done = arnnedvsc(tmp_path, "run", "--config", str(CONFIG), "--mode", "lockstep",
                     "--duration", "0.1", "--bag", str(offline_bag))
    refused(done, "--bag", "exists already")


@needs_ros
@pytest.mark.parametrize("ns", ["robot__1", "1robot", "ro bot", "/"])
def test_run_bad_namespace_starts_no_node(tmp_path, ns):
    done = arnnedvsc(tmp_path, "run", "--config", str(CONFIG), "--mode", "lockstep",
                     "--duration", "0.1", "--namespace", ns)
    refused(done, "--namespace", "ROS namespace")
    assert not list(tmp_path.glob("arnnedvsc_run_*"))


# --- analyze on folders that are not bags -------------------------------------------------------

def test_analyze_says_what_a_folder_lacks(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    sim_out = tmp_path / "sim_out"
    done = arnnedvsc(tmp_path, *SIM, "--duration", "0.05", "--no-plots", "--out", str(sim_out))
    assert done.returncode == 0, done.stderr
    hint = "`arnnedvsc sim --config"  # the command that records its run as a bag
    for folder, extra in ((REPO / "config", None), (empty, None), (sim_out, hint)):
        line = refused(arnnedvsc(tmp_path, "analyze", str(folder), "--out", "a"),
                       str(folder), "not a bag", "metadata.yaml", ".mcap")
        assert "reindex" not in line  # nothing to reindex: don't send them there
        if extra:
            assert extra in line
    assert not (tmp_path / "a").exists()


# --- the command itself, misspelt names ---------------------------------------------------------

def test_no_command_lists_the_commands(tmp_path):
    done = arnnedvsc(tmp_path)
    assert done.returncode != 0
    assert "Traceback" not in done.stderr + done.stdout
    for name in ("sim", "run", "analyze", "resim", "replay", "bag", "sweep", "params", "bench"):
        assert f"\n    {name} " in done.stdout or f"\n    {name}\n" in done.stdout, done.stdout


def test_misspelt_parameter_gets_did_you_mean(tmp_path):
    line = refused(arnnedvsc(tmp_path, *SIM, "--out", "o", "--set", "arnn.etta=[0.1,0.1,0.1,0.1]"),
                   "arnn.etta", "did you mean", "'arnn.eta'")
    assert "unknown parameter" in line
    assert not (tmp_path / "o").exists()


def test_misspelt_parameter_in_a_preset_gets_did_you_mean(tmp_path):
    preset = tmp_path / "p.yaml"
    preset.write_text("/**:\n  ros__parameters:\n    dvsc:\n      c11: 0.8\n")
    refused(arnnedvsc(tmp_path, "params", "--check", str(preset)), "dvsc.c11",
            "did you mean", "'dvsc.c1'")


# --- a fixture: one small offline bag -----------------------------------------------------------

@pytest.fixture
def offline_bag(tmp_path) -> Path:
    bag = tmp_path / "recorded" / "bag"
    done = arnnedvsc(tmp_path, *SIM, "--duration", "0.2", "--no-plots", "--out",
                     str(tmp_path / "recorded"), "--bag", str(bag))
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "recorded" / "metrics.json").read_text())["steps"] == 80
    return bag
