"""The robot gallery (config/robots/): each a complete preset that loads, states the physics
of its constants, and drives its own reference without diverging."""

from pathlib import Path

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.simulation.fast import simulate_fast

GALLERY = sorted((Path(__file__).resolve().parent.parent / "config" / "robots").glob("*.yaml"))


def test_the_gallery_has_the_four_robots_of_issue_17():
    assert {p.stem for p in GALLERY} == {"paper_dmr", "turtlebot3_burger", "warehouse_60kg",
                                          "outdoor_24v"}


@pytest.mark.parametrize("path", GALLERY, ids=[p.stem for p in GALLERY])
def test_a_gallery_robot_is_complete_and_follows_its_reference(path):
    text = path.read_text()
    values = params.load(path)
    # every dmr.* constant is given in the file, each with a comment on the line above it
    lines = text.splitlines()
    for name in (p.name for p in params.SCHEMA if p.name.startswith("dmr.")):
        key = f"      {name.split('.')[1]}:"
        i = next(j for j, line in enumerate(lines) if line.startswith(key))
        assert lines[i - 1].strip().startswith("#"), name
    h = values["sample_time"]
    tau = min(a / b for a, b in zip(values["dmr.inductance"], values["dmr.resistance"],
                                    strict=True))
    # the Euler form only where its current pole 1 - h R / L is well inside the unit circle
    assert params.nominal_form_of(values) == ("exact" if tau >= 4 * h else "zoh")
    steps = round(2.0 / h)
    tr = simulate_fast(factory.build_controller(values), factory.build_plant(values),
                       factory.build_reference(values), steps, h)
    assert tr.divergence is None
    assert np.max(np.abs(tr.u)) <= values["plant.supply_voltage"]
    # after the first second the path is within 2 % of the circle's radius
    after = tr.t >= 1.0
    err = np.hypot(*(tr.pose[after, :2] - tr.pose_d[after, :2]).T)
    assert np.max(err) < 0.02 * values["reference.radius"]
