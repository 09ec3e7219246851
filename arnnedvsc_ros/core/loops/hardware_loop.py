"""The hardware mode's step, without ROS: what robot_controller does at each sample of its
grid, and what benchmarks/hardware_twin.py measures offline.

Step k from the newest measured body rates y = [v, w]:

* the reference rows Y_d(k..k+p+1): a timed path from the first step on (again from rest
  after a stop), or cmd_vel's limiter, which advances one step per call;
* at rest (cmd_vel at rest and |v| + (L/2)|w| below ``stop_speed``): 0, and the law restarts
  at the next command;
* after a stop, the restart: the law's histories and model at y, its reference blended from
  y into the command over ``blend_s`` (core/loops/hold_recovery.StartBlend), the desired pose
  at the robot's;
* u = law(y, Y_d), plus the friction feedforward at the reference ``lead`` steps ahead
  (core/loops/breakaway.py), clipped to the supply, then slewed by ``max_step`` a step; a
  non-finite u or a failing law: 0 and the law from rest.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from arnnedvsc_ros.core.loops.breakaway import FrictionFeedforward, slew
from arnnedvsc_ros.core.loops.cmd_vel import CmdVelReference
from arnnedvsc_ros.core.loops.hold_recovery import StartBlend
from arnnedvsc_ros.core.loops.robot_loop import RobotLoop
from arnnedvsc_ros.core.references.reference import Reference

# [s] a restart's reference joins the command over this: long against the law's 2-sample
# horizon, short against a teleop's changes
RESTART_BLEND_S = 0.25


class HardwareLoop:
    """One law on a robot's sample grid (see the module docstring). ``u`` is the command of
    the last step or stop; the counts are the node's diagnostics."""

    def __init__(self, law: Any, h: float, ref: CmdVelReference, path: Reference | None,
                 feedforward: FrictionFeedforward | None, lead: int, max_step: float,
                 u_max: float, stop_speed: float, wheel_separation: float,
                 blend_s: float = RESTART_BLEND_S) -> None:
        self.law, self.h, self.ref, self.path = law, h, ref, path
        self.offs = law.sample_offsets()
        self.ff, self.lead, self.max_step, self.u_max = feedforward, lead, max_step, u_max
        self.stop_speed, self.half_track = stop_speed, 0.5 * wheel_separation
        self.blend = StartBlend(h, blend_s)
        self.u = np.zeros(2)
        self.yd0 = np.zeros(2)  # the reference of the last step (cmd_vel: the limited command)
        self.running = False  # the law is stepping (not at rest, not stopped)
        self.restart_due = False
        self.k0: int | None = None  # a path's first step
        self.steps = self.idle = self.restarts = self.errors = 0
        self.error = ""  # why the last failing step failed

    def stop(self, restart: bool = True) -> np.ndarray:
        """0, held; with ``restart`` the law restarts from the measured state at its next
        step (and a path from rest)."""
        if self.running and restart:
            self.restart_due = True
            self.restarts += 1
            self.k0 = None
        self.running = False
        self.u = np.zeros(2)
        return self.u

    def rows(self, k: int, now_ns: int) -> np.ndarray:
        """Y_d(k..k+p+1) of step k (cmd_vel's limiter advances one step per call)."""
        if self.path is not None:
            if self.k0 is None:
                self.k0 = k
            t = (k - self.k0) * self.h
            return np.array([self.path.output(t + i * self.h) for i in range(self.offs + 1)])
        return np.array(self.ref.rows(now_ns, self.h, self.offs))

    def step(self, k: int, y: np.ndarray, now_ns: int) -> np.ndarray | None:
        """The command of step k, or None if it stopped instead (at rest; or 0 after a
        failure, ``error`` saying why). ``now_ns``: the time cmd_vel's limiter reads."""
        self.error = ""
        yd = self.rows(k, now_ns)
        self.yd0 = yd[0]
        if (self.path is None and self.ref.at_rest()
                and abs(y[0]) + self.half_track * abs(y[1]) < self.stop_speed):
            self.idle += 1
            self.stop()
            return None
        try:
            if self.restart_due:
                self._restart(y, yd[0])
            u = np.asarray(self.law.step(y, self.blend.apply(yd)).u, dtype=float)
            if self.ff is not None:  # outside the law: its histories keep its own output
                u = np.clip(u + self.ff.voltages(self._ahead(k, yd, now_ns)), -self.u_max,
                            self.u_max)
            ok = bool(np.all(np.isfinite(u)))
            if not ok:
                self.error = "a non-finite command"
        except Exception as exc:  # a singular input gain: 0 for this step, law from rest
            self.error, ok = f"{type(exc).__name__}: {exc}", False
        if not ok:
            self.errors += 1
            self.law.reset()
            self.u = np.zeros(2)
            return None
        self.running = True
        self.steps += 1
        self.u = slew(u, self.u, self.max_step)
        return self.u

    def _ahead(self, k: int, yd: np.ndarray, now_ns: int) -> np.ndarray:
        """The reference ``lead`` steps after step k (cmd_vel: the limiter's preview towards
        the target in force)."""
        if self.lead == 0:
            return yd[0]
        if self.path is not None:
            return np.asarray(self.path.output((k - self.k0 + self.lead) * self.h))
        return np.asarray(self.ref.ahead(now_ns, self.h, self.lead))

    def _restart(self, y: np.ndarray, yd0: np.ndarray) -> None:
        """The law continues from the measured rates after a stop: its reference starts at
        them and blends into the command; the desired pose starts at the robot's."""
        self.restart_due = False
        restart = getattr(self.law, "restart", None)
        if restart is None:
            self.law.reset()
            return
        if isinstance(self.law, RobotLoop):
            self.law.restart(y, pose_d_from_pose=True)
        else:
            restart(y)
        self.blend.begin(y, yd0)
