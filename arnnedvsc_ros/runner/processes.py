"""Start the nodes as child processes and make sure none outlives the runner.

No rclpy here: the launcher is plain subprocess handling (so the tests can use it too).
Every child gets ``ARNNEDVSC_PARENT_PID``: it asks the kernel for SIGTERM when this process
dies (PR_SET_PDEATHSIG), so a SIGKILLed runner leaves no node behind.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from arnnedvsc_ros.nodes.lifecycle import parent_env


@dataclass
class NodeSpec:
    """One node process: ``python -m <module> --ros-args <ros_args>``."""

    name: str
    module: str
    ros_args: list[str] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)

    def command(self) -> list[str]:
        return [sys.executable, "-m", self.module, "--ros-args", *self.ros_args]


def node_args(params_file: str | Path | None = None, namespace: str | None = None,
              sets: dict[str, str] | None = None, remaps: dict[str, str] | None = None
              ) -> list[str]:
    """``--ros-args`` tail: params file, namespace, ``-p name:=value``, ``-r from:=to``."""
    args: list[str] = []
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    if namespace:
        args += ["-r", f"__ns:=/{namespace.strip('/')}"]
    for k, v in (remaps or {}).items():
        args += ["-r", f"{k}:={v}"]
    for k, v in (sets or {}).items():
        args += ["-p", f"{k}:={v}"]
    return args


class Process:
    """A started node: its Popen, and its stderr in a log file (read back on failure)."""

    def __init__(self, spec: NodeSpec, log_dir: Path) -> None:
        self.spec = spec
        self.log_path = log_dir / f"{spec.name}.log"
        env = dict(os.environ)
        env.update(spec.env)
        env.setdefault("PYTHONUNBUFFERED", "1")
        # the node dies with this process, even if it is SIGKILLed (nodes/lifecycle.py); the
        # kernel ties it to the thread that starts it: start nodes from a long-lived thread
        env.update(parent_env())
        self._log = open(self.log_path, "wb")
        # own session: a Ctrl-C at the terminal reaches the runner only, which then stops the
        # nodes in order (SIGINT, then SIGTERM/SIGKILL) instead of all at once
        self.popen = subprocess.Popen(spec.command(), stdout=self._log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, env=env, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> int | None:
        return self.popen.poll()

    def output(self) -> str:
        try:
            if not self._log.closed:
                self._log.flush()
            return self.log_path.read_text(errors="replace")
        except (OSError, ValueError):
            return ""

    def signal(self, sig: int) -> None:
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                pass

    def close(self) -> None:
        try:
            self._log.close()
        except OSError:
            pass


def stop_all(procs: list[Process], timeout: float = 5.0) -> dict[str, int | None]:
    """SIGINT every node, wait, then SIGTERM, then SIGKILL; return the exit codes."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        alive = [p for p in procs if p.poll() is None]
        if not alive:
            break
        for p in alive:
            p.signal(sig)
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline and any(p.poll() is None for p in alive):
            time.sleep(0.02)
    codes = {}
    for p in procs:
        try:
            codes[p.spec.name] = p.popen.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            codes[p.spec.name] = None
        p.close()
    return codes
