"""Overload without real-time priority (issue 20.4), offline: a stall injected into the real-time
loop as the controller node runs it (core/hold_recovery.HoldRecovery, the class the node uses),
beside a motor driver that applies 0 V to a command older than plant.command_timeout.

The checks are the issue's: after the stall the first command is no larger than the last one
before it and steps back from the driver's 0 V by less than 15 % of the supply (no bang; it
is the voltage the robot's speed needs), every later step below 8 %, saturation low, and the
robot back within 0.05 m of the path (its geometric distance: a paused path is behind its own
clock by design) within 3 s. The same
stall with the paper's timing (the law replays the missed samples as if they had been applied,
the path keeps its clock) runs the robot off the path: the test can fail.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.loops.hold_recovery import HoldRecovery, StartBlend
from arnnedvsc_ros.core.loops.pose_loop import bounded_correction
from arnnedvsc_ros.core.references.reference import ReferencePace


def _run(recovery: bool, stall: tuple[float, float], duration: float) -> dict:
    # the real-time node's timing: a command acts from the next sample
    v = params.load("config/dmr_robot.yaml", {"controller.hold_recovery": recovery,
                                              "timing.compute_delay": 1})
    h = v["sample_time"]
    plant, law, ref = (factory.build_plant(v), factory.build_controller(v),
                       factory.build_reference(v))
    rec = HoldRecovery(law, h, v["plant.command_timeout"], v["controller.resume_time"],
                       recovery)
    a, b = round(stall[0] / h), round(stall[1] / h)
    timeout = v["plant.command_timeout"] / h
    rows_at = lambda ts: np.array([ref.output(t) for t in ts])  # noqa: E731
    y = plant.reset()
    pending: list[np.ndarray] = [np.zeros(2)] * law.compute_delay
    applied, last_cmd, ys = np.zeros(2), 0, []
    cmd = np.full((round(duration / h), 2), np.nan)  # what the controller sent at k
    u, sat, pose = np.zeros_like(cmd), np.zeros(len(cmd), bool), np.zeros((len(cmd), 2))
    for k in range(len(cmd)):
        ys.append(y)
        if not a <= k < b:
            if k == b:  # the stall ends: the missed states, then the newest, answered
                for j in range(a, b):
                    rec.sample(j, ys[j], rows_at, answer=False)
                pending = [np.zeros(2)] * law.compute_delay  # the driver is at 0 V
            out = rec.sample(k, y, rows_at, answer=True)
            cmd[k], sat[k], last_cmd = out.u, out.saturated, k
            pending.append(np.asarray(out.u, float))
            applied = pending.pop(0)
        elif k - last_cmd > timeout:
            applied = np.zeros(2)
        u[k], pose[k] = applied, plant.pose[:2]
        y = plant.step(applied)
    path = ref.table(round(4 * duration / h), h / 4)[:, 2:4]  # the curve, long enough
    dist = np.min(np.hypot(*(pose[:, None, :] - path[None, ::8, :]).transpose(2, 0, 1)),
                  axis=1)
    return {"h": h, "b": b, "u": u, "cmd": cmd, "sat": sat, "dist": dist, "rec": rec,
            "supply": v["plant.supply_voltage"]}


@pytest.fixture(scope="module")
def stalled():
    """A 0.4 s stall at full speed on the robot preset's circle, with and without recovery."""
    return {r: _run(r, (5.0, 5.4), 9.0) for r in (True, False)}


def test_after_a_stall_the_restart_is_smooth_and_the_robot_returns(stalled):
    r = stalled[True]
    b, h = r["b"], r["h"]
    assert r["rec"].holds == 1 and r["rec"].restarts == 1
    assert r["rec"].pace.lag > 0.1  # the path waited for the braked robot
    # the first command steps back from the driver's 0 V (the drop at its timeout was the
    # driver's own): never beyond what the robot had before the stall
    before = np.abs(r["cmd"][b - round(0.4 / h) - 1]).max()
    assert np.abs(r["cmd"][b]).max() <= before
    du = np.abs(np.diff(r["u"][b:], axis=0)).max(axis=1)
    assert du[0] <= 0.15 * r["supply"], f"the restart stepped by {du[0]:.2f} V"
    assert du[1:].max() <= 0.08 * r["supply"], f"a {du[1:].max():.2f} V step later"
    assert r["sat"][b:].mean() <= 0.02
    late = np.flatnonzero(r["dist"][b:] > 0.05)
    back = 0.0 if late.size == 0 else (late[-1] + 1) * h
    assert back <= 3.0, f"back within 0.05 m of the path only {back:.2f} s after the stall"
    assert r["dist"][-40:].max() < 0.01  # and closing in


def test_without_recovery_the_same_stall_loses_the_path(stalled):
    r = stalled[False]
    b = r["b"]
    du = np.abs(np.diff(r["u"][b:], axis=0)).max()
    assert du > 0.08 * r["supply"] or r["dist"][-400:].max() > 0.1


def test_the_pose_loop_correction_keeps_the_wheels_within_the_limit():
    rng = np.random.default_rng(1)
    half, top = 0.125, 1.8
    for _ in range(300):
        vr, wr = rng.uniform(-1.5, 1.5), rng.uniform(-2.0, 2.0)
        dv, dw = rng.uniform(-5, 5), rng.uniform(-20, 20)
        cv, cw = bounded_correction(vr, wr, dv, dw, half, top)
        # the same direction, no more than asked
        lam = math.hypot(cv, cw) / math.hypot(dv, dw)
        assert lam <= 1.0 + 1e-12 and abs(cv * dw - cw * dv) < 1e-9
        for s in (1.0, -1.0):
            ref_speed = abs(vr + s * half * wr)
            assert abs(vr + cv + s * half * (wr + cw)) <= max(top, ref_speed) + 1e-9
        # and the largest such: 1 % more breaks a limit (unless all of it was given)
        if lam < 1.0 - 1e-9:
            bigger = [abs(vr + 1.01 * cv + s * half * (wr + 1.01 * cw)) for s in (1.0, -1.0)]
            assert max(bigger) > max(top, max(abs(vr + s * half * wr) for s in (1, -1)))
    assert bounded_correction(1.0, 0.0, 3.0, 0.0, half, 0.0) == (3.0, 0.0)  # 0: unbounded


def test_the_pace_follows_a_held_robot_and_then_returns_to_the_clock():
    h = 0.01
    pace = ReferencePace(h, resume_time=1.0)
    for _ in range(50):
        pace.advance(True, 0.5, 1.0)  # held, the robot at half the path's speed
    assert pace.sigma == pytest.approx(0.5)
    assert pace.lag == pytest.approx(50 * 0.5 * h)
    steps = 0
    while pace.sigma < 1.0:
        pace.advance(False, 0.0, 1.0)
        steps += 1
    assert steps == pytest.approx(0.5 / h, abs=1)  # back to full pace over resume_time
    lag = pace.lag
    pace.advance(False, 0.0, 1.0)
    assert pace.lag == lag  # at full pace the reading keeps its lag
    t = pace.times(10.0, 3)
    assert t[0] == pytest.approx(10.0 - lag) and t[1] - t[0] == pytest.approx(h)


def test_the_start_blend_starts_at_the_robot_and_ends_on_the_path():
    blend = StartBlend(0.01, 0.1)
    yd = np.ones((3, 2))
    blend.begin(np.array([0.2, -0.4]), yd[0])
    first = blend.apply(yd)
    assert np.allclose(first[0], [0.2, -0.4])
    rows = [first] + [blend.apply(yd) for _ in range(10)]
    assert np.allclose(rows[-1], yd) and blend.offset is None
    v = [r[0, 0] for r in rows]
    assert all(np.diff(v) >= 0)  # monotone, no overshoot
