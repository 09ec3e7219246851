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
    ("dvsc.c3", 0.0, "(0, 1e+06]"),
    ("arnn.kappa", -0.1, "[0, 1000]"),
    ("arnn.gamma", [0.001, 0.0, 0.004, 0.0005], "(0, 1000]"),
    ("arnn.eta", [0.15, 1.0, 0.15, 0.15], "(0, 1)"),
    ("arnn.gamma", [0.001, 0.002], "exactly 4"),
    ("arnn.ns2", 1.2, "n_s1 > n_s2 > S*"),                  # ns2 above ns1
    ("arnn.ns2", 0.001, "n_s1 > n_s2 > S*"),                # below S* = 0.0101
    ("dmr.mass", 0.0, "(0, 10000]"),
    ("dmr.inductance", [0.082, -1.0], "(0, 10]"),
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


# --- hostile values (issue 11): finite but absurd, and the one type rule -------------------

def test_every_number_has_a_finite_physical_bound_on_both_sides():
    for p in params.SCHEMA:
        if p.type in (params.DOUBLE, params.INT, params.DOUBLES):
            assert p.lo is not None and p.hi is not None, p.name
            assert -1e7 <= p.lo <= p.hi <= 2**53, p.name
            # the bound is enforced, not only documented
            with pytest.raises(ParameterError, match="must lie in"):
                too_big = p.hi * 2 + 1
                if p.type == params.INT:
                    too_big = int(too_big)
                BY = [too_big] * (p.length or 1) if p.type == params.DOUBLES else too_big
                p.check(BY)


@pytest.mark.parametrize(("name", "value"), [
    ("controller.voltage_limit", 1e308),
    ("plant.noise_std", [1e308, 0.0]),
    ("controller.input_timeout", 1e300),
    ("plant.command_timeout", 1e300),
    ("arnn.bias", 1e308),
    ("sim.duration", 1e9),
    ("sample_time", 1e-9),
])
def test_absurd_finite_values_are_refused_by_name(name, value):
    with pytest.raises(ParameterError, match=rf"'{name}'.*must lie in"):
        params.validate({name: value})


def test_a_run_too_long_to_hold_is_refused_in_one_line_not_a_memory_error():
    # both within their own ranges, together 3.5e7 samples
    with pytest.raises(ParameterError, match=r"'sim.duration'.*at most 4e\+06 per run"):
        params.validate({"sim.duration": 86400.0})
    # told on the one that was set, with its partner
    with pytest.raises(ParameterError, match=r"'sample_time'.*with sim.duration = 3600"):
        params.validate({"sim.duration": 3600.0, "sample_time": 0.0005},
                        changed=["sample_time"])


@pytest.mark.parametrize(("name", "value"), [
    ("plant.substeps", 25.0),      # a double for an integer: ROS refuses it, so offline does
    ("dvsc.c3", "400.0"),          # a quoted number is a string, for rcl and for us
    ("seed", True),
    ("arnn.gamma", [0.001, "0.002", 0.004, 0.0005]),
])
def test_one_type_rule_for_offline_and_ros(name, value):
    with pytest.raises(ParameterError, match=rf"'{name}'.*must be of type"):
        params.validate({name: value})


def test_an_integer_for_a_double_is_that_double():
    v = params.validate({"dvsc.c3": 400, "surface.h1": [0, 0]})
    assert v["dvsc.c3"] == 400.0 and isinstance(v["dvsc.c3"], float)
    assert v["surface.h1"] == [0.0, 0.0]


def test_exponent_without_a_dot_is_a_number_as_rcl_reads_it():
    assert params.parse_set(["dvsc.beta=1e-3", "dvsc.c3=4E2"]) == {"dvsc.beta": 0.001,
                                                                   "dvsc.c3": 400.0}


def test_a_rule_between_two_names_the_one_that_was_set_and_its_partner():
    with pytest.raises(ParameterError) as exc:
        params.validate({"arnn.ns1": 0.5})
    assert exc.value.name == "arnn.ns1"
    text = str(exc.value)
    assert text.startswith("parameter 'arnn.ns1' = 0.5: n_s1 > n_s2 > S*"), text
    assert "arnn.ns2 = 0.9" in text
    with pytest.raises(ParameterError) as exc:
        params.validate({"arnn.ns2": 0.001})
    assert exc.value.name == "arnn.ns2" and "arnn.ns1 = 1.0" in str(exc.value)


def test_controller_declares_only_its_laws_parameters():
    names = {law: {p.name for p in params.declared_by(params.CTRL, law)}
             for law in ("arnnedvsc", "dvsc", "pi")}
    assert "pi.kp" not in names["arnnedvsc"] and "arnn.eta" in names["arnnedvsc"]
    assert "arnn.eta" not in names["dvsc"] and "dvsc.c3" in names["dvsc"]
    assert "pi.kp" in names["pi"] and "dvsc.c3" not in names["pi"]
    for law in names:
        assert not any(n.startswith("reference.") for n in names[law])


# --- presets ------------------------------------------------------------------------------

def _preset(tmp_path, text):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    return path


def test_preset_duplicate_key_is_an_error(tmp_path):
    path = _preset(tmp_path, "/**:\n  ros__parameters:\n    dvsc:\n      c1: 0.5\n"
                             "      c1: 0.7\n")
    with pytest.raises(ParameterError, match="duplicate key 'c1'"):
        params.read_preset(path)


def test_preset_section_that_matches_no_node_is_an_error(tmp_path):
    path = _preset(tmp_path, "controler:\n  ros__parameters:\n    dvsc.c1: 0.5\n")
    with pytest.raises(ParameterError, match="section 'controler' matches no node"):
        params.read_preset(path)


def test_preset_conflicting_sections_are_an_error(tmp_path):
    path = _preset(tmp_path, "controller:\n  ros__parameters:\n    sample_time: 0.005\n"
                             "plant_simulator:\n  ros__parameters:\n    sample_time: 0.0025\n"
                             "trajectory:\n  ros__parameters:\n    sample_time: 0.0025\n"
                             "recorder:\n  ros__parameters:\n    sample_time: 0.0025\n")
    with pytest.raises(ParameterError, match=r"'sample_time'.*controller gets 0.005.*"
                                             r"plant_simulator gets 0.0025"):
        params.read_preset(path)


def test_preset_missing_section_is_an_error_when_a_node_would_run_on_the_default(tmp_path):
    path = _preset(tmp_path, "controller:\n  ros__parameters:\n    sample_time: 0.005\n")
    with pytest.raises(ParameterError, match=r"plant_simulator gets 0.0025 \(the default\)"):
        params.read_preset(path)


def test_preset_value_in_the_section_of_a_node_that_ignores_it_is_an_error(tmp_path):
    path = _preset(tmp_path, "plant_simulator:\n  ros__parameters:\n    dvsc.c1: 0.5\n")
    with pytest.raises(ParameterError, match=r"'dvsc.c1'.*does not use it"):
        params.read_preset(path)


def test_preset_sections_that_agree_or_use_the_wildcard_are_fine(tmp_path):
    path = _preset(tmp_path, "/**:\n  ros__parameters:\n    sample_time: 0.005\n"
                             "/robot1/controller:\n  ros__parameters:\n    dvsc.c1: 0.5\n"
                             "    use_sim_time: true\n"
                             "plant_simulator:\n  ros__parameters:\n    sample_time: 0.005\n"
                             "    plant.substeps: 10\n")
    assert params.read_preset(path) == {"sample_time": 0.005, "dvsc.c1": 0.5,
                                        "plant.substeps": 10}


@pytest.mark.parametrize(("args", "said"), [
    (["--set", "sim.duration=1e9"], "'sim.duration' = 1000000000.0: must lie in [0, 86400]"),
    (["--set", "sample_time=1e-9"], "'sample_time' = 1e-09: must lie in [0.0001, 1]"),
    (["--set", "sim.duration=86400"], "at most 4e+06 per run"),
    (["--set", "controller.input_timeout=1e300"], "'controller.input_timeout' = 1e+300"),
])
def test_sim_refuses_absurd_runs_in_one_line_before_allocating(tmp_path, args, said):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", "sim", "--config",
                        str(CONFIG / "dmr_circle.yaml"), *args, "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert said in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "o").exists()


def test_sim_refuses_a_preset_with_a_duplicate_key_in_one_line(tmp_path):
    import subprocess
    import sys

    path = _preset(tmp_path, "/**:\n  ros__parameters:\n    seed: 1\n    seed: 2\n")
    r = subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", "sim", "--config", str(path),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    assert "duplicate key 'seed' (first at line 3) at line 4" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_yaml_merge_keys_work_and_duplicates_stay_errors():
    doc = params.load_yaml("a: &x {p: 1, q: 2}\nb: {<<: *x, q: 3}\n")
    assert doc["b"] == {"p": 1, "q": 3}
    with pytest.raises(Exception, match="duplicate key"):
        params.load_yaml("b: {q: 1, q: 3}\n")
