"""An offline twin of the hardware mode (docs/real-robot.md), for measuring its settle times
and command steps without DDS and its load: fake_robot's plant (2.5 ms, 100 Hz +-10 %
jittered joint states with encoder rates over the interval between states, optional pauses)
and robot_controller's step, the same code (core/loops/hardware_loop.py: the law at
sample_time from the newest state, the cmd_vel limiter and its preview, the stop at rest, the
restart blend, the friction feedforward and the slew), with the node's stop on a joint-state
timeout. Deterministic; test_nodes_robot*.py measure the same
over DDS (they agreed to 0.01 s: 0.88 / 0.87 s for the reversal without the feedforward).

    PYTHONPATH=. .venv/bin/python benchmarks/hardware_twin.py [--config PRESET] [--scale V]
        [--latency STEPS] [--only SCRIPT ...]
        [--set hardware.friction_feedforward=0.5 hardware.max_voltage_step=1.92 ...]

prints, per script and seed, each change's (limiter ramp, settle) in seconds, the largest
command step, and for the pause script the worst step after the restarts.
"""

from __future__ import annotations

import argparse
import random

import numpy as np

from arnnedvsc_ros import factory, params, warmup
from arnnedvsc_ros.nodes import wire

# test_nodes_robot's limits
LIMITS = {"cmd_vel_timeout": 1.0, "linear.x.max_acceleration": 0.5,
          "linear.x.max_deceleration": 1.0, "angular.z.max_acceleration": 0.5,
          "angular.z.max_deceleration": 1.0, "linear.x.max_velocity": 1.0,
          "angular.z.max_velocity": 1.5, "linear.x.max_jerk": 5.0, "angular.z.max_jerk": 5.0,
          "controller.input_timeout": 0.5}
SCRIPTS = {"teleop": [(0.4, 0.0, 3.0), (0.4, 0.5, 3.0), (0.2, -0.3, 3.0)],
           "rest-reversal": [(0.4, 0.5, 3.0), (0.2, -0.3, 3.0)],
           "w-reversal-0.5": [(0.3, 0.6, 3.0), (0.3, -0.5, 3.0)],
           "w-reversal-1.0": [(0.2, 1.0, 3.0), (0.2, -1.0, 3.0)],
           "spin": [(0.0, 0.4, 3.0), (0.0, -0.4, 3.0)],
           "v-reversal": [(0.3, 0.0, 3.0), (-0.2, 0.0, 3.0)]}
BAND = (0.03, 0.06)  # test_nodes_robot's settle band [m/s, rad/s]
HP = 0.0025  # the fake robot's plant step
NS = 1_000_000_000


class Twin:
    def __init__(self, config: str, sets: dict, seed: int, latency: int = 0) -> None:
        vals = params.load(config, {"sample_time": 0.01, "reference.source": "cmd_vel",
                                    **LIMITS, **sets})
        self.h = vals["sample_time"]
        self.loop = factory.build_hardware_loop({**vals, "timing.compute_delay": 1})
        warmup.prime(self.loop.law)
        self.ref = self.loop.ref
        self.plant = factory.build_plant(params.load(config, {
            **{k: v for k, v in sets.items() if k.startswith("dmr.")}, "sample_time": HP}))
        self.plant.reset()
        self.geom = (vals["dmr.wheel_radius"], vals["dmr.wheel_separation"])
        self.rng = random.Random(seed)
        self.timeout = vals["controller.input_timeout"]
        self.applied = [np.zeros(2)] * (latency + 1)  # the commands on their way (plant steps)
        self.y = self.state_t = self.last_pos = None
        self.log: list[tuple[float, np.ndarray, np.ndarray]] = []  # t, limited [v, w], u
        self.truth: list[tuple[float, float, float]] = []

    def _state(self, t: float) -> None:
        pos = wire.wire_order([float(a) for a in self.plant.wheel_angles])
        if self.last_pos is None:
            lr = wire.wheel_rates(np.array([self.plant.v, self.plant.w]), *self.geom)
        else:
            lr = [(pos[i] - self.last_pos[1][i]) / (t - self.last_pos[0]) for i in range(2)]
        self.last_pos = (t, pos)
        return wire.body_rates(lr[0], lr[1], *self.geom)

    def _step(self, t: float) -> None:
        """robot_controller's tick: the stop on a stale state, else the loop's step."""
        if self.state_t is None or t - self.state_t > self.timeout:
            self.loop.stop(restart=True)
            self.log.append((t, np.array(self.ref.limiter.output), self.loop.u.copy()))
            return
        self.loop.step(round(t / self.h), self.y, round(t * NS))
        self.log.append((t, self.loop.yd0, self.loop.u.copy()))

    def run(self, script, pause: tuple[float, float] | None = None, tail: float = 2.5):
        self.edges, t_edge = [], 0.0
        for v, w, d in script:
            self.edges.append((t_edge, v, w))
            t_edge += d
        self.stopped = t_edge
        ratio, next_cmd, next_pub = round(self.h / HP), 0.0, 0.0
        for k in range(round((t_edge + tail) / HP)):
            t = k * HP
            if next_cmd <= t < self.stopped:  # a teleop's 10 Hz, stamped now
                _, v, w = [e for e in self.edges if e[0] <= t + 1e-12][-1]
                self.ref.command(v, w, round(t * NS), round(t * NS))
                next_cmd += 0.1
            if k % ratio == 0:
                self._step(t)
            self.applied = [*self.applied[1:], self.loop.u]
            self.plant.step(self.applied[0])
            history = getattr(self.plant, "true_y", None)
            if history is not None and len(history) > 1:
                del history[:-1]
            t = (k + 1) * HP
            self.truth.append((t, self.plant.v, self.plant.w))
            if t >= next_pub - 1e-12:
                next_pub = max(next_pub, t - 0.01) + 0.01 * (1 + self.rng.uniform(-0.1, 0.1))
                y = self._state(t)  # the interface reads its encoders during a pause too
                if pause is None or not pause[0] <= t < pause[1]:
                    self.y, self.state_t = y, t
        return self

    def settle(self) -> list[tuple[float, float] | None]:
        """Per change: (the limiter's ramp, the settle after it) [s], as test_nodes_robot."""
        tl = np.array([r[0] for r in self.log])
        yl = np.array([r[1] for r in self.log])
        tr = np.array(self.truth)
        out = []
        for i, (t0, v, w) in enumerate(self.edges):
            t_end = self.edges[i + 1][0] if i + 1 < len(self.edges) else self.stopped
            at = tl[(tl >= t0) & (np.abs(yl[:, 0] - v) < 1e-9) & (np.abs(yl[:, 1] - w) < 1e-9)]
            if not at.size:
                out.append(None)
                continue
            sel = (tr[:, 0] >= at[0]) & (tr[:, 0] <= t_end - 0.1)
            ref = np.column_stack([np.interp(tr[sel, 0], tl, yl[:, j]) for j in range(2)])
            bad = np.any(np.abs(tr[sel, 1:] - ref) > np.asarray(BAND), axis=1)
            s = float(tr[sel, 0][np.nonzero(bad)[0][-1]] - at[0]) if bad.any() else 0.0
            out.append((round(float(at[0] - t0), 3), round(s, 3)))
        return out

    def worst_step(self, t_from: float = 0.0, stops: bool = True) -> float:
        """The largest change between successive commands after ``t_from`` [V]; ``stops``
        False leaves out the steps down to a stop's 0."""
        u = np.array([r[2] for r in self.log if r[0] >= t_from])
        d = np.abs(np.diff(u, axis=0)).max(axis=1)
        if not stops:
            d = np.where(np.all(u[1:] == 0.0, axis=1), 0.0, d)
        return round(float(d.max()), 2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="config/dmr_robot.yaml")
    ap.add_argument("--scale", type=float, default=1.0, help="the scripts' v times this")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--latency", type=int, default=0,
                    help="plant steps (2.5 ms) between a command and its effect")
    ap.add_argument("--only", nargs="*", default=None, help="scripts to run")
    ap.add_argument("--set", nargs="*", default=[])
    a = ap.parse_args()
    sets = params.parse_set(a.set)
    for seed in range(a.seeds):
        for name, script in SCRIPTS.items():
            if a.only is not None and name not in a.only:
                continue
            scaled = [(v * a.scale, w, d) for v, w, d in script]
            tw = Twin(a.config, sets, seed, a.latency).run(scaled)
            print(f"{name:15s} seed {seed}: (ramp, settle) {tw.settle()}, "
                  f"largest step {tw.worst_step()} V")
        if a.only is not None:
            continue
        tw = Twin(a.config, sets, seed, a.latency).run([(0.4 * a.scale, 0.6, 7.0)],
                                                       pause=(3.0, 3.8))
        print(f"{'pause 0.8 s':15s} seed {seed}: worst step after 3 s, the stop's 0 left out: "
              f"{tw.worst_step(3.0, stops=False)} V")


if __name__ == "__main__":
    main()
