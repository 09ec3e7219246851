"""`colcon build` installs the package where `ros2 run` / `ros2 launch` look, and the
installed executables start (and refuse a bad parameter cleanly)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_helpers import REPO, fresh_domain, launch_file, needs_ros, ros_env

COLCON = Path(sys.executable).with_name("colcon")
PKG = "arnnedvsc_ros"
EXECUTABLES = ("plant_simulator", "trajectory", "controller")


def _copy_package(dst: Path) -> None:
    """The files a source checkout has (not the venv, builds, outputs)."""
    dst.mkdir(parents=True)
    for name in ("package.xml", "setup.py", "setup.cfg"):
        shutil.copy2(REPO / name, dst / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("resource", PKG, "launch", "config"):
        shutil.copytree(REPO / name, dst / name, ignore=ignore)


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    if not COLCON.exists():
        pytest.skip("colcon is not installed in this environment")
    ws = tmp_path_factory.mktemp("ws")
    _copy_package(ws / "src" / PKG)
    r = subprocess.run([str(COLCON), "build", "--base-paths", str(ws / "src"),
                        "--build-base", str(ws / "build"), "--install-base",
                        str(ws / "install")], cwd=ws, capture_output=True, text=True,
                       timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    return ws / "install"


def _env(install: Path, tmp: Path, domain: int) -> dict[str, str]:
    env = ros_env(domain, tmp)
    site = next((install / PKG / "lib").glob("python3*/site-packages"))
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(install / PKG),
                                                env.get("AMENT_PREFIX_PATH", sys.prefix)])
    return env


def test_install_layout(install):
    share = install / PKG / "share"
    for exe in EXECUTABLES:
        path = install / PKG / "lib" / PKG / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    assert (share / PKG / "package.xml").is_file()
    assert (share / "ament_index" / "resource_index" / "packages" / PKG).is_file()
    assert (share / PKG / "launch" / "dmr_circle.launch.py").is_file()
    for preset in ("dmr_circle.yaml", "dmr_circle_dvsc.yaml", "dmr_figure_eight.yaml",
                   "dmr_line.yaml"):
        assert (share / PKG / "config" / preset).is_file(), preset


@needs_ros
def test_installed_executables_start(install, tmp_path):
    config = install / PKG / "share" / PKG / "config" / "dmr_circle.yaml"
    env = _env(install, tmp_path, fresh_domain())
    lib = install / PKG / "lib" / PKG
    # a bad parameter: each refuses to start, names it, exits 2
    bad = {"plant_simulator": "plant.command_timeout:=0.0", "trajectory": "reference.radius:=-1.0",
           "controller": "dvsc.alpha:=1.5"}
    procs = {exe: subprocess.Popen([str(lib / exe), "--ros-args", "--params-file", str(config),
                                    "-p", bad[exe]], env=env, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
             for exe in EXECUTABLES}
    try:
        for exe, p in procs.items():
            out, _ = p.communicate(timeout=60)
            assert p.returncode == 2, out
            assert bad[exe].split(":=")[0] in out, out
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    # a good one runs until SIGINT and exits cleanly
    log = tmp_path / "trajectory.log"
    with open(log, "wb") as f:
        p = subprocess.Popen([str(lib / "trajectory"), "--ros-args", "--params-file",
                              str(config)], env=env, stdout=f, stderr=subprocess.STDOUT)
    try:
        end = time.monotonic() + 60  # up and running (start-up is slow on a loaded machine)
        while "circle reference" not in log.read_text() and time.monotonic() < end:
            assert p.poll() is None, log.read_text()
            time.sleep(0.1)
        time.sleep(1.0)
        assert p.poll() is None, log.read_text()
        p.send_signal(signal.SIGINT)
        p.wait(timeout=15)
        out = log.read_text()
        assert p.returncode == 0, out
        assert "circle reference" in out and "Traceback" not in out, out
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def test_launch_file_structure():
    """launch/launch_ros are not installed here: check the file compiles and is complete."""
    src, funcs, declared = launch_file("dmr_circle.launch.py")
    assert "generate_launch_description" in funcs
    assert declared == {"mode", "config", "namespace", "bag"}
    # the per-node settings are runner/roles.py's (as for `arnnedvsc run`: the plant waits
    # for the recorder, use_sim_time in lock-step); a node's exit is handled (a failure ends
    # the launch non-zero, the plant's end ends it); the nodes die with ros2 launch
    for needle in ("get_package_share_directory", "use_sim_time", "node_overrides(",
                   "odom_readers=1 if bag else 0", "OnProcessExit(", "exit_problem(",
                   "Shutdown(", "additional_env=env", "parent_env()", '"recorder"', "mcap"):
        assert needle in src, needle
