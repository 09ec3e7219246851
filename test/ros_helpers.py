"""Helpers for the tests that run real node processes over DDS.

Isolation: every test gets its own ROS_DOMAIN_ID (from the pid and a counter) and
localhost-only discovery; every process a test starts is stopped in its teardown.
"""

from __future__ import annotations

import collections
import contextlib
import fcntl
import itertools
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "dmr_circle.yaml"
_counter = itertools.count()

try:
    import rclpy  # noqa: F401
    HAVE_RCLPY = True
except ImportError:  # pragma: no cover - the ROS wheels are missing
    HAVE_RCLPY = False

needs_ros = pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy is not installed")


_LOCK_DIR = Path(tempfile.gettempdir()) / "arnnedvsc-ros-domains"
_held: collections.deque = collections.deque()  # the newest domains this process holds
_HOLD = 8  # a test uses one or two; older ones are surely done with


def fresh_domain() -> int:
    """A domain id no other test of this session, nor of a parallel session on this machine,
    uses: each is taken with an exclusive lock file in the temp directory (held until this
    process has taken ``_HOLD`` newer ones, or ends). Without it two sessions' lock-step runs
    met in one domain and answered each other's states (a foreign /clock, reference or
    plant/finished breaks a run)."""
    _LOCK_DIR.mkdir(exist_ok=True)
    start = (os.getpid() * 7 + next(_counter) * 13) % 200
    for i in range(200):
        domain = 1 + (start + i) % 200  # 1..200: Fast DDS takes ids up to 232
        fd = os.open(_LOCK_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _held.append(fd)
        while len(_held) > _HOLD:
            os.close(_held.popleft())  # closing releases the lock
        return domain
    raise RuntimeError("no free ROS domain id (200 in use on this machine)")


def ros_env(domain: int, log_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "ROS_LOG_DIR": str(log_dir), "PYTHONUNBUFFERED": "1"})
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def process_env(tmp_path: Path) -> dict[str, str]:
    """A fresh domain for processes this test starts, which import the package from the repo."""
    env = ros_env(fresh_domain(), tmp_path / "roslog")
    env["PYTHONPATH"] = f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    return env


@contextlib.contextmanager
def ros_domain(tmp_path: Path) -> Iterator[dict[str, str]]:
    """Set this process's ROS env to a fresh domain for the duration (the test's own nodes)."""
    env = ros_env(fresh_domain(), tmp_path / "roslog")
    keys = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: env[k] for k in keys})
    try:
        yield env
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class Nodes:
    """Start node processes; ``stop()`` (called by the fixture) ends all of them."""

    def __init__(self, tmp_path: Path, env: dict[str, str]) -> None:
        from arnnedvsc_ros.runner.processes import NodeSpec, Process, node_args

        self._NodeSpec, self._Process, self._node_args = NodeSpec, Process, node_args
        self.dir = tmp_path
        self.env = env
        self.procs: dict[str, object] = {}
        self._n = itertools.count()

    def start(self, node: str, *, params_file: Path | None = CONFIG,
              sets: dict[str, str] | None = None, namespace: str | None = None,
              key: str | None = None):
        key = key or node
        spec = self._NodeSpec(f"{key}_{next(self._n)}", f"arnnedvsc_ros.nodes.{node}",
                              self._node_args(params_file, namespace, sets),
                              {k: v for k, v in self.env.items() if k.startswith(("ROS_",
                                                                                  "PYTHON"))})
        proc = self._Process(spec, self.dir)
        self.procs[key] = proc
        return proc

    def kill(self, key: str) -> None:
        import signal

        proc = self.procs.pop(key)
        proc.signal(signal.SIGKILL)
        proc.popen.wait(timeout=5)
        proc.close()

    def stop(self) -> dict:
        from arnnedvsc_ros.runner.processes import stop_all

        codes = stop_all(list(self.procs.values()), timeout=5.0)
        self.procs.clear()
        return codes


class Probe:
    """An rclpy node in the test process with its own context: publish, collect, wait."""

    def __init__(self, namespace: str = "/") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = Node("test_probe", namespace=namespace, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.got: dict[str, list] = {}
        self.diag: dict[str, dict[str, str]] = {}

    def collect(self, msg_type, topic: str, qos=None, key: str | None = None):
        from arnnedvsc_ros.nodes.base import RECORD_QOS

        key = key or topic
        self.got[key] = []
        return self.node.create_subscription(msg_type, topic, self.got[key].append,
                                             qos or RECORD_QOS)

    def watch_diagnostics(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        def on(msg) -> None:
            for st in msg.status:
                self.diag[st.name] = {kv.key: kv.value for kv in st.values}

        self.node.create_subscription(DiagnosticArray, "/diagnostics", on, 50)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str = "",
                   detail: Callable[[], object] | None = None) -> None:
        """Spin until ``cond()``; on a timeout the error names ``what`` and, if given, what
        ``detail()`` says then (e.g. the counts seen, to tell a lost message from a miscount)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return
            self.executor.spin_once(timeout_sec=0.02)
        if not cond():
            more = f": {detail()}" if detail is not None else ""
            raise AssertionError(f"timed out after {timeout} s waiting for {what}{more}")

    def fresh_diag(self, name: str, keys, timeout: float = 15.0) -> dict[str, float]:
        """``keys`` of the next diagnostics ``name`` publishes (once a second): a count read
        before the first message has come is nan, and one read from the last message can be a
        second old."""
        old = self.diag.get(name)
        self.spin_until(lambda: self.diag.get(name) is not old
                        and all(math.isfinite(self.diag_value(name, k)) for k in keys),
                        timeout, f"fresh diagnostics of {name}")
        return {k: self.diag_value(name, k) for k in keys}

    def diag_value(self, name: str, key: str) -> float:
        try:
            return float(self.diag[name][key])
        except (KeyError, ValueError):
            return math.nan

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


@contextlib.contextmanager
def nodes_and_probe(tmp_path: Path, namespace: str = "/") -> Iterator[tuple[Nodes, Probe]]:
    """A fresh domain, node processes to start in it and a probe node in this process; on
    leaving, the probe is closed and every process stopped, whatever happened."""
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = None
        try:
            probe = Probe(namespace)
            yield nodes, probe
        finally:
            if probe is not None:
                probe.close()
            nodes.stop()


def python() -> str:
    return sys.executable


def launch_file(name: str) -> tuple[str, set[str], set[str]]:
    """(source, function names, DeclareLaunchArgument names) of launch/``name``, which must
    compile (launch/launch_ros are not installed here: the file is read, not run)."""
    import ast

    src = (REPO / "launch" / name).read_text()
    tree = ast.parse(src)
    compile(tree, name, "exec")
    funcs = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    declared = {n.args[0].value for n in ast.walk(tree)
                if isinstance(n, ast.Call) and getattr(n.func, "id", "") ==
                "DeclareLaunchArgument"}
    return src, funcs, declared

