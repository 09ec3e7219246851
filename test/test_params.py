"""Every rule the paper states is enforced, and the message names the parameter."""

from pathlib import Path

import pytest

from arnnedvsc_ros import params
from arnnedvsc_ros.params import ParameterError

CONFIG = Path(__file__).resolve().parents[1] / "config"

BAD = [
    ("surface.t2", [-1.0, -0.9], "|t2/t1| < 1"),
    ("surface.t1", [0.0, 1.0], "nonsingular"),
    ("surface.h1", [2.5, 0.2], "Schur"),                    # z^2 - 2.5 z + 0.01: root 2.496
    ("dvsc.alpha", 1.0, "(0, 1)"),
    ("dvsc.alpha", 0.0, "(0, 1)"),
    ("dvsc.mu", 0.999, "gamma"),                            # feasible mu < (1-a)^2/(1+a)^2
    ("dvsc.c1", 2.5, "(0, 2]"),
    ("dvsc.c1", 0.0, "(0, 2]"),
    ("dvsc.c2", 1.5, "(0, 1]"),
    ("dvsc.c3", 0.0, "(0, inf)"),
    ("arnn.kappa", -0.1, "[0, inf)"),
    ("arnn.gamma", [0.001, 0.0, 0.004, 0.0005], "(0, inf)"),
    ("arnn.eta", [0.15, 1.0, 0.15, 0.15], "(0, 1)"),
    ("arnn.gamma", [0.001, 0.002], "exactly 4"),
    ("arnn.ns2", 1.2, "n_s1 > n_s2 > S*"),                  # ns2 above ns1
    ("arnn.ns2", 0.001, "n_s1 > n_s2 > S*"),                # below S* = 0.0101
    ("dmr.mass", 0.0, "(0, inf)"),
    ("dmr.inductance", [0.082, -1.0], "(0, inf)"),
    ("dmr.force_coulomb", [-4.53, -4.26], "positive, negative"),
    ("sample_time", float("nan"), "finite"),
    ("controller.type", "pid", "one of"),
    ("dvsc.beta", "big", "type double"),
    ("no.such.parameter", 1, "unknown"),
]


@pytest.mark.parametrize(("name", "value", "rule"), BAD)
def test_each_invalid_value_is_rejected_naming_parameter_and_rule(name, value, rule):
    with pytest.raises(ParameterError) as exc:
        params.validate({name: value})
    assert f"'{exc.value.name}'" in str(exc.value)
    # the rule on the ns/h pair is reported on the parameter that states it
    assert exc.value.name.split(".")[0] == name.split(".")[0]
    assert rule in str(exc.value)


def test_defaults_and_every_preset_are_valid():
    params.validate({})
    presets = sorted(CONFIG.glob("*.yaml"))
    assert len(presets) >= 6
    for preset in presets:
        if preset.name.startswith(("sweep", "tune")):  # specs, not presets
            continue
        params.load(preset)


def test_preset_round_trip_through_ros_parameters_yaml(tmp_path):
    values = params.load(CONFIG / "dmr_circle.yaml", {"dvsc.c1": 0.7})
    path = tmp_path / "p.yaml"
    path.write_text(params.to_preset(values))
    assert params.load(path) == values


def test_paper_mode_refused_on_the_physical_robot():
    with pytest.raises(ParameterError, match=r"controller\.mode"):
        params.validate({"controller.mode": "paper", "plant.model": "dmr"})


def test_set_parses_yaml_values():
    assert params.parse_set(["dvsc.c1=0.5", "surface.h1=[0.1, 0.1]", "controller.type=dvsc"]) \
        == {"dvsc.c1": 0.5, "surface.h1": [0.1, 0.1], "controller.type": "dvsc"}
    with pytest.raises(ParameterError):
        params.parse_set(["novalue"])


def test_parameters_doc_is_generated_from_the_schema():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "parameters.md").read_text()
    assert params.markdown_table() in doc, "regenerate: arnnedvsc params --markdown"
