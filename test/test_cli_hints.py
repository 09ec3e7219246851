"""Hints that work: a hint's command, run as given, does what it says; a closed pipe ends a
command quietly; ``analyze`` keeps out of bag folders; ``params --check`` blames --check.

The real ``arnnedvsc`` command in fresh processes (the helpers of test_cli_errors).
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys

from ros_helpers import CONFIG, REPO, process_env
from test_cli_errors import SIM, arnnedvsc, refused


def test_a_sim_folder_hint_records_the_bag_it_names(tmp_path):
    sim_out = tmp_path / "sim_out"
    done = arnnedvsc(tmp_path, *SIM, "--duration", "0.05", "--no-plots", "--out", str(sim_out))
    assert done.returncode == 0, done.stderr
    for cmd in (("bag", "info"), ("replay",), ("bag", "reindex")):
        line = refused(arnnedvsc(tmp_path, *cmd, str(sim_out)), "not a bag")
        assert "reindex" not in line.split(":", 1)[1]  # nothing there to reindex
    hint = re.search(r"`arnnedvsc ([^`]+)`", line)
    assert hint, line
    ran = arnnedvsc(tmp_path, *shlex.split(hint.group(1)), "--quiet")
    assert ran.returncode == 0, ran.stderr
    # and now the folder points at the bag it holds, which bag info reads
    line = refused(arnnedvsc(tmp_path, "bag", "info", str(sim_out)), "not a bag")
    bag = line.rsplit(": ", 1)[1]
    info = arnnedvsc(tmp_path, "bag", "info", bag)
    assert info.returncode == 0 and "Messages:" in info.stdout, info.stderr


def test_a_closed_pipe_is_no_traceback(tmp_path):
    bag = tmp_path / "bag"
    done = arnnedvsc(tmp_path, *SIM, "--duration", "0.05", "--no-plots", "--out",
                     str(tmp_path / "o"), "--bag", str(bag))
    assert done.returncode == 0, done.stderr
    env = process_env(tmp_path)
    cmd = f"{shlex.quote(sys.executable)} -m arnnedvsc_ros.cli bag info {bag} --qos | head -1"
    piped = subprocess.run(["bash", "-c", f"set -o pipefail; {cmd}"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=60)
    assert piped.stdout.startswith("Files:") and len(piped.stdout.splitlines()) == 1
    assert "Traceback" not in piped.stderr and "Error" not in piped.stderr, piped.stderr


def test_analyze_will_not_write_into_a_bag(tmp_path):
    bag = tmp_path / "run" / "bag"
    done = arnnedvsc(tmp_path, *SIM, "--duration", "0.05", "--no-plots", "--out",
                     str(tmp_path / "run"), "--bag", str(bag))
    assert done.returncode == 0, done.stderr
    before = sorted(p.name for p in bag.iterdir())
    for out in (bag, bag / "analysis"):
        line = refused(arnnedvsc(tmp_path, "analyze", str(bag), "--out", str(out)), "--out",
                       "bag directory")
        # the suggested folder is outside the bag, and analyze takes it
        suggested = line.rsplit("--out ", 1)[1]
        assert bag not in (tmp_path / suggested).resolve().parents
        ok = arnnedvsc(tmp_path, "analyze", str(bag), "--out", suggested, "--no-plots",
                       "--quiet")
        assert ok.returncode == 0, ok.stderr
    assert sorted(p.name for p in bag.iterdir()) == before


def test_params_check_of_a_spec_blames_check_and_names_its_preset(tmp_path):
    for spec, kind in (("sweep_small.yaml", "sweep"), ("tune_robot.yaml", "tune")):
        line = refused(arnnedvsc(tmp_path, "params", "--check", str(REPO / "config" / spec)),
                       "'--check'", f"{kind} spec")
        assert "'--config'" not in line
        base = re.search(r"base preset `([^`]+)`", line).group(1)
        ok = arnnedvsc(tmp_path, "params", "--check", base)
        assert ok.returncode == 0 and "valid" in ok.stdout, ok.stderr


def test_duration_range_excludes_the_zero_it_refuses(tmp_path):
    for value in ("1e9", "-1"):
        line = refused(arnnedvsc(tmp_path, *SIM, "--duration", value, "--out", "o"),
                       "'--duration'", "(0, 86400]")
        assert "[0," not in line
    assert CONFIG.exists()
