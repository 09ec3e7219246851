"""The hardware mode's step without ROS (core/loops/hardware_loop.py), on the paper's DMR
model with robot_hardware.yaml's settings: the slew bounds every step but a stop's, the
robot at rest is stopped, a stop restarts the law from the measured rates, and a failing
law gives 0 and a reason."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from arnnedvsc_ros import factory, params

PRESET = Path(__file__).resolve().parent.parent / "config" / "robot_hardware.yaml"
NS = 1_000_000_000


def _loop(**sets):
    values = params.load(PRESET, {"reference.source": "cmd_vel", **sets})
    return factory.build_hardware_loop({**values, "timing.compute_delay": 1}), values


def _drive(loop, plant, h, v, w, steps, k0=0):
    """Steps of the loop on the plant (the command acting over the next sample) under a
    steady cmd_vel (v, w); the commands and the body rates."""
    us, ys = [], []
    for k in range(k0, k0 + steps):
        now = round(k * h * NS)
        loop.ref.command(v, w, now, now)
        y = np.array([plant.v, plant.w])
        u = loop.step(k, y, now)
        us.append(loop.u.copy() if u is None else u.copy())
        ys.append(y)
        plant.step(loop.u)
        history = getattr(plant, "true_y", None)
        if history is not None and len(history) > 1:
            del history[:-1]
    return np.array(us), np.array(ys)


def test_the_slew_bounds_every_step_and_the_robot_follows_cmd_vel():
    loop, values = _loop()
    plant = factory.build_plant(values)
    plant.reset()
    h, step = values["sample_time"], values["hardware.max_voltage_step"]
    us, ys = _drive(loop, plant, h, 0.3, 0.4, 600)
    assert np.abs(np.diff(us, axis=0)).max() <= step + 1e-12
    assert loop.steps == 600 and loop.errors == 0
    # after the limiter's ramp (0.5 m/s^2: 0.6 s), the true rates near the command
    assert np.abs(ys[-100:] - [0.3, 0.4]).max() < 0.05, ys[-100:].max(axis=0)


def test_at_rest_it_stops_and_the_next_command_restarts_the_law_from_the_robot():
    loop, values = _loop()
    plant = factory.build_plant(values)
    plant.reset()
    h = values["sample_time"]
    _drive(loop, plant, h, 0.0, 0.0, 20)
    assert loop.idle == 20 and loop.steps == 0 and not loop.u.any()
    _drive(loop, plant, h, 0.3, 0.0, 300, k0=20)
    assert loop.steps == 300 and not loop.restart_due
    loop.stop()
    assert loop.restart_due and loop.restarts == 1 and not loop.u.any()
    restarts = []
    loop.blend.begin = lambda y, yd0, begin=loop.blend.begin: (restarts.append(y.copy()),
                                                               begin(y, yd0))
    y = np.array([plant.v, plant.w])
    loop.ref.command(0.3, 0.0, round(320 * h * NS), round(320 * h * NS))
    assert loop.step(320, y, round(320 * h * NS)) is not None
    assert not loop.restart_due and len(restarts) == 1
    np.testing.assert_array_equal(restarts[0], y)  # the blend starts at the measured rates


def test_a_failing_law_gives_zero_and_says_why():
    loop, _ = _loop()

    def broken(y, yd):
        raise np.linalg.LinAlgError("singular input gain")

    loop.law.step = broken
    loop.u = np.array([1.0, 1.0])
    now = 0
    loop.ref.command(0.3, 0.0, now, now)
    assert loop.step(0, np.array([0.1, 0.0]), now) is None
    assert not loop.u.any() and loop.errors == 1
    assert "LinAlgError: singular input gain" in loop.error
