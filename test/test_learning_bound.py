"""The learning-bound study's table (arnnedvsc_ros/sweep/learning_bound.py): each ratio is
learning off over learning on of the median whole-run error, computed here by hand."""

from __future__ import annotations

from arnnedvsc_ros.sweep.learning_bound import RATIOS, ratio_table


def _cost() -> dict[str, float]:
    return {"path_rel": 0.001, "chat_rel": 0.0005, "du_rel": 0.01, "saturation_fraction": 0.0}


def test_each_column_is_off_over_on_and_a_missing_controller_is_a_dash():
    summ = {"friction_0.5": {"robot_no_learning": {"err": 0.03, **_cost()},
                             "robot": {"err": 0.06, **_cost()},
                             "oracle": {"err": 0.012, **_cost()}}}
    row = ratio_table(summ).splitlines()[2].strip("|").split("|")
    cells = dict(zip([n for n, _, _ in RATIOS], (c.strip() for c in row[1:]), strict=False))
    assert row[0].strip() == "friction_0.5"
    assert cells["off/on"] == f"{0.03 / 0.06:.2f}"
    assert cells["off/oracle"] == f"{0.03 / 0.012:.2f}"
    assert cells["off/known"] == "–"  # no known-model twin in this summary
    assert cells["obs off/on"] == "–"
