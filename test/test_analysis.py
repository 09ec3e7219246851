"""arnnedvsc analyze: the sim metrics through a bag, known answers, missing topics, damage."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from arnnedvsc_ros.bag import simbag
from arnnedvsc_ros.bag.writer import BagWriter
from arnnedvsc_ros.cli import main
from arnnedvsc_ros.nodes import wire

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "dmr_circle.yaml"
H = 0.0025
R, SEP = 0.08, 0.25  # the schema's wheel radius and separation (assumed without parameters)


def _sim_and_analyze(tmp_path: Path, capsys, *extra: str) -> tuple[dict, dict, Path]:
    bag, sim_out, an_out = tmp_path / "circle_run", tmp_path / "sim", tmp_path / "an"
    assert main(["sim", "--config", str(CONFIG), "--duration", "2", "--out", str(sim_out),
                 "--no-plots", "--quiet", "--bag", str(bag), *extra]) == 0
    assert main(["analyze", str(bag), "--out", str(an_out), "--quiet"]) == 0
    capsys.readouterr()
    direct = json.loads((sim_out / "metrics.json").read_text())
    through = json.loads((an_out / "metrics.json").read_text())
    return direct, through, an_out


def _nan_or_none(x) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


def _same(a, b) -> bool:
    # sim writes a metric it cannot compute as NaN, analyze as null (its JSON policy)
    if _nan_or_none(a) or _nan_or_none(b):
        return _nan_or_none(a) and _nan_or_none(b)
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def test_sim_bag_analyze_gives_the_sim_metrics(tmp_path: Path, capsys) -> None:
    direct, through, out = _sim_and_analyze(tmp_path, capsys)
    assert list(through) == ["circle_run"]
    entry = through["circle_run"]
    keys = set(direct) - {"wall_s"}  # the bag stores the sim's wall time, the rest is computed
    assert keys <= set(entry), keys - set(entry)
    diff = {k: (direct[k], entry[k]) for k in keys if not _same(direct[k], entry[k])}
    assert not diff
    assert entry["wall_s"] == pytest.approx(direct["wall_s"], rel=0.5)  # same run, recorded
    assert entry["missing"] == [] and entry["source"] == "sim"
    assert entry["period_jitter_ms"] == pytest.approx(0.0, abs=1e-9)  # sim time: exact periods
    for png in ("path.png", "outputs.png", "voltages.png", "surface.png", "learning.png"):
        assert (out / png).stat().st_size > 1000
    rows = (out / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("bag,controller,steps") and rows[1].startswith("circle_run,")


def test_offline_bag_reads_with_the_mcap_ros2_decoder(tmp_path: Path, capsys) -> None:
    _sim_and_analyze(tmp_path, capsys)
    counts: dict[str, int] = {}
    with (tmp_path / "circle_run" / "circle_run_0.mcap").open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/controller/state" and counts[channel.topic] == 1:
                assert list(msg.name) == list(wire.STATE_LABELS)
    assert counts["/wheel_states"] == counts["/controller/state"] == 800
    assert counts["/reference_path"] == 1


def _known_bag(path: Path, e: np.ndarray, *, ns: str = "", v0: float = 0.5, w0: float = 0.2,
               topics: tuple[str, ...] = ("wheel_states", "reference", "motor_voltages"),
               second_ns: str | None = None, odd_every: int = 0,
               paper_wire: bool = False) -> None:
    """A ros2-bag-record-like bag (no arnnedvsc metadata): Y constant, Y_d = Y + e(t).

    ``odd_every`` k > 0: after every k-th state, one more wheel_states message with three
    joints (stamped 1 us later, absurd rates), as a hand-published message would be."""
    n = len(e)
    stamps = 10**9 + np.arange(n, dtype=np.int64) * round(H * 1e9)
    sec, nsec = simbag._ns(stamps)
    y = np.tile([v0, w0], (n, 1))
    yd = y + e
    # REP-103: the robot's left wheel first, the inner one of a positive turn; a bag of
    # the old wire (paper_wire) has the paper's order and joint names
    rates = np.column_stack([(y[:, 0] - 0.5 * SEP * y[:, 1]) / R,
                             (y[:, 0] + 0.5 * SEP * y[:, 1]) / R])
    names = wire.JOINTS
    if paper_wire:
        rates, names = rates[:, ::-1], wire.PAPER_JOINTS
    with BagWriter(path) as bag:
        for space in [ns] + ([second_ns] if second_ns is not None else []):
            streams = {
                "wheel_states": (simbag.JOINT_STATE, simbag.joint_state_encoder(
                    names).encode(n, {"header.stamp.sec": sec,
                                            "header.stamp.nanosec": nsec,
                                            "position": np.zeros((n, 2)), "velocity": rates})),
                "reference": (simbag.ODOMETRY, simbag.encode_odometry(
                    stamps, np.zeros((n, 3)), yd)),
                "motor_voltages": (simbag.FLOAT_ARRAY, iter([
                    simbag.schema.typestore().serialize_cdr(
                        simbag.schema.typestore().types[simbag.FLOAT_ARRAY](
                            layout=simbag.schema.typestore().types[
                                "std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                            data=np.array([3.0, -3.0])), simbag.FLOAT_ARRAY)] * n)),
            }
            for base in topics:
                bag.add_topic(f"{space}/{base}", streams[base][0])
            odd = simbag.joint_state_encoder(("a", "b", "c")).encode(n, {
                "header.stamp.sec": sec, "header.stamp.nanosec": nsec + 1000,
                "position": np.zeros((n, 3)), "velocity": np.full((n, 3), 1e3)})
            for k in range(n):
                for base in topics:
                    bag.write(f"{space}/{base}", int(stamps[k]) + 100_000, next(streams[base][1]))
                odd_msg = next(odd)
                if odd_every and k % odd_every == 0:
                    bag.write(f"{space}/wheel_states", int(stamps[k]) + 200_000, odd_msg)


def test_constant_error_gives_rms_e_and_iae_e_t(tmp_path: Path, capsys) -> None:
    n, ev, ew = 4000, 0.05, -0.02
    _known_bag(tmp_path / "const", np.tile([ev, ew], (n, 1)), ns="/robot1")
    assert main(["analyze", str(tmp_path / "const"), "--out", str(tmp_path / "an"), "--quiet",
                 "--no-plots"]) == 0
    printed = capsys.readouterr().out
    m = json.loads((tmp_path / "an" / "metrics.json").read_text())["const"]
    T = n * H
    assert m["steps"] == n and m["duration_s"] == pytest.approx(T)
    assert m["rms_v"] == pytest.approx(ev, rel=1e-9)
    assert m["rms_omega"] == pytest.approx(abs(ew), rel=1e-9)
    assert m["iae_v"] == pytest.approx(ev * T, rel=1e-9)
    assert m["ise_v"] == pytest.approx(ev * ev * T, rel=1e-9)
    assert m["control_energy"] == pytest.approx(18.0 * T, rel=1e-9)  # 3^2 + 3^2 V^2
    assert m["chattering"] == 0.0 and m["peak_voltage"] == 3.0
    # a ros2 bag record bag: no odom, no controller/state, no parameters -- said, not fatal
    assert set(m["missing"]) == {"/robot1/controller/state", "/robot1/ground_truth/odom"}
    assert m["rms_pos"] is None and m["source"].startswith("ros2 bag")
    assert any("defaults" in note for note in m["notes"])
    assert "/robot1/ground_truth/odom not in the bag" in printed


def test_a_bag_of_the_old_paper_wire_analyses_as_its_rep103_twin(tmp_path: Path) -> None:
    """A ros2 bag record bag from before the REP-103 wire (the paper's wheel order under the
    old joint names) gives the metrics of the same run on the new wire; read as REP-103,
    its turn rate would come out mirrored (the check that the conversion is applied)."""
    from arnnedvsc_ros.analysis.load import load_run

    e = np.tile([0.01, -0.02], (800, 1))
    _known_bag(tmp_path / "new", e, ns="", v0=0.5, w0=0.3)
    _known_bag(tmp_path / "old", e, ns="", v0=0.5, w0=0.3, paper_wire=True)
    new, old = load_run(tmp_path / "new"), load_run(tmp_path / "old")
    assert np.allclose(new.y, [0.5, 0.3]) and np.allclose(old.y, new.y)
    assert np.allclose(old.u, new.u[:, ::-1])  # the same volts, named by the other wheel


def test_a_field_that_changes_length_skips_those_messages(tmp_path: Path, capsys) -> None:
    """50 of 4050 wheel_states have three joints: they are dropped and counted, not fatal."""
    n, ev = 4000, 0.05
    _known_bag(tmp_path / "odd", np.tile([ev, 0.0], (n, 1)), odd_every=80)
    assert main(["analyze", str(tmp_path / "odd"), "--out", str(tmp_path / "an"), "--quiet",
                 "--no-plots"]) == 0
    printed = capsys.readouterr().out
    m = json.loads((tmp_path / "an" / "metrics.json").read_text())["odd"]
    assert m["steps"] == n and m["rms_v"] == pytest.approx(ev, rel=1e-9)
    said = "/wheel_states: 50 of 4050 messages skipped: field 'velocity' has shape [3] (50)"
    assert any(note.startswith(said) for note in m["notes"]), m["notes"]
    assert said in printed


def test_sinusoidal_error_gives_rms_amplitude_over_sqrt2(tmp_path: Path) -> None:
    n, amp = 4000, 0.3  # 10 s: 20 whole periods of 2 Hz
    t = np.arange(n) * H
    e = np.column_stack([amp * np.sin(2 * np.pi * 2.0 * t), np.zeros(n)])
    _known_bag(tmp_path / "sine", e)
    assert main(["analyze", str(tmp_path / "sine"), "--out", str(tmp_path / "an"), "--quiet",
                 "--no-plots"]) == 0
    m = json.loads((tmp_path / "an" / "metrics.json").read_text())["sine"]
    assert m["rms_v"] == pytest.approx(amp / math.sqrt(2), rel=1e-6)
    assert m["iae_v"] == pytest.approx(2 * amp / math.pi * n * H, rel=1e-3)
    assert m["rms_omega"] == pytest.approx(0.0, abs=1e-12)


def test_several_bags_give_a_side_by_side_table(tmp_path: Path, capsys) -> None:
    for name, controller in (("arnn", "arnnedvsc"), ("dvsc", "dvsc")):
        assert main(["sim", "--config", str(CONFIG), "--duration", "1", "--out",
                     str(tmp_path / f"o_{name}"), "--no-plots", "--quiet", "--set",
                     f"controller.type={controller}", "--bag", str(tmp_path / name)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(tmp_path / "dvsc"), str(tmp_path / "arnn"), "--out",
                 str(tmp_path / "an"), "--quiet"]) == 0
    table = capsys.readouterr().out
    header = table.splitlines()[0].split()
    assert header == ["metric", "dvsc", "arnn", "B/A"]
    m = json.loads((tmp_path / "an" / "metrics.json").read_text())
    assert m["dvsc"]["controller"] == "dvsc" and m["arnn"]["controller"] == "arnnedvsc"
    assert len((tmp_path / "an" / "metrics.csv").read_text().splitlines()) == 3
    assert (tmp_path / "an" / "outputs.png").exists()


def test_missing_topic_is_a_clear_error(tmp_path: Path, capsys) -> None:
    _known_bag(tmp_path / "noref", np.zeros((50, 2)), topics=("wheel_states", "motor_voltages"))
    code = main(["analyze", str(tmp_path / "noref"), "--out", str(tmp_path / "an"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    assert "no reference" in err and "/reference" in err and "Traceback" not in err


def test_truncated_and_malformed_bags_are_clear_errors(tmp_path: Path, capsys) -> None:
    _known_bag(tmp_path / "cut", np.zeros((400, 2)))
    mcap = tmp_path / "cut" / "cut_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "metadata.yaml").write_text("this: [is not: a bag\n")
    code = main(["analyze", str(tmp_path / "cut"), str(tmp_path / "junk"),
                 str(tmp_path / "nothing"), "--out", str(tmp_path / "an"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    assert "truncated" in err and "arnnedvsc bag reindex" in err
    assert "junk" in err and "nothing" in err and "Traceback" not in err


def test_two_namespaces_need_a_choice(tmp_path: Path, capsys) -> None:
    _known_bag(tmp_path / "two", np.tile([0.1, 0.0], (100, 1)), ns="/a", second_ns="/b")
    assert main(["analyze", str(tmp_path / "two"), "--out", str(tmp_path / "an"),
                 "--quiet"]) == 1
    assert "--namespace" in capsys.readouterr().err
    assert main(["analyze", str(tmp_path / "two"), "--out", str(tmp_path / "an"), "--quiet",
                 "--no-plots", "--namespace", "b"]) == 0
    m = json.loads((tmp_path / "an" / "metrics.json").read_text())["two"]
    assert m["rms_v"] == pytest.approx(0.1)


def test_a_bag_cut_short_analyses_what_it_holds(tmp_path: Path, capsys) -> None:
    """A recording truncated mid-file (a killed recorder), repaired by `bag reindex`: the
    analysis says where the samples end, lists each topic's extent, and its metrics, pose
    included, are those of a run as long as what is left (a shorter sim: a second run)."""
    bag = tmp_path / "cut"
    assert main(["sim", "--config", str(CONFIG), "--duration", "2", "--out",
                 str(tmp_path / "sim"), "--no-plots", "--quiet", "--bag", str(bag)]) == 0
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.55)])
    assert main(["bag", "reindex", str(bag), "--no-backup"]) == 0
    capsys.readouterr()
    # what is left, by a second reader: the last sample stamps and each topic's count
    stamps: dict[str, list[int]] = {}
    with mcap.open("rb") as fh:
        for _, channel, _, msg in make_reader(fh, decoder_factories=[DecoderFactory()]
                                              ).iter_decoded_messages():
            st = getattr(getattr(msg, "header", None), "stamp", None)
            if st is not None:
                stamps.setdefault(channel.topic, []).append(st.sec * 10**9 + st.nanosec)
    first = min(stamps["/wheel_states"])
    # the last sample with both a state and a reference (each topic is cut on its own)
    k_last = round((min(max(stamps["/wheel_states"]), max(stamps["/reference"])) - first)
                   / 1e9 / H)
    assert 0 < k_last < 799  # cut: fewer than the 800 samples of the run
    assert main(["analyze", str(bag), "--out", str(tmp_path / "an"), "--quiet",
                 "--no-plots"]) == 0
    printed = capsys.readouterr().out
    assert f"the samples end at t = {k_last * H:.3f} s of the 2 s run" in printed
    for topic in ("/wheel_states", "/ground_truth/odom", "/controller/state"):
        n = len(stamps[topic])
        assert f"{topic}: t = 0.000 .. " in printed and f", {n} messages" in printed
    assert "incomplete bag" in printed.split("what it shows:")[1]
    m = json.loads((tmp_path / "an" / "metrics.json").read_text())["cut"]
    assert m["steps"] == k_last + 1 and m["pose_samples"] == k_last + 1
    # the same closed loop run for exactly that long gives the same numbers
    assert main(["sim", "--config", str(CONFIG), "--duration", str((k_last + 1) * H),
                 "--out", str(tmp_path / "short"), "--no-plots", "--quiet"]) == 0
    short = json.loads((tmp_path / "short" / "metrics.json").read_text())
    assert short["steps"] == k_last + 1
    for key in ("rms_v", "rms_omega", "rms_pos", "max_pos_err", "final_pos_err"):
        assert math.isfinite(m[key]) and m[key] == pytest.approx(short[key], rel=1e-9), key


def test_pose_metrics_use_the_samples_that_have_a_pose() -> None:
    from arnnedvsc_ros.core.simulation.metrics import pose_where_known

    n = 400
    t = np.arange(n) * H
    pose_d = np.column_stack([t, np.zeros(n), np.zeros(n)])
    pose = pose_d + np.column_stack([np.zeros(n), np.full(n, 0.02), np.zeros(n)])
    pose[:100, 1] = pose_d[:100, 1] + 0.01
    pose[300:] = np.nan  # odometry ended at sample 300
    z = np.zeros((n, 2))
    m = pose_where_known(t, z, z, z, pose, pose_d)
    assert m["pose_samples"] == 300
    assert m["rms_pos"] == pytest.approx(math.sqrt((100 * 0.01**2 + 200 * 0.02**2) / 300))
    assert m["max_pos_err"] == pytest.approx(0.02) and m["final_pos_err"] == pytest.approx(0.02)


def test_the_wire_of_a_bag_is_told_by_its_record_then_by_its_joint_names() -> None:
    from arnnedvsc_ros.analysis.wire_version import is_paper_wire

    assert not is_paper_wire({"wire": "rep103", "parameters": "x"}, wire.PAPER_JOINTS)
    assert is_paper_wire({"parameters": "x"}, wire.JOINTS)  # ours, from before the version
    assert is_paper_wire({}, list(wire.PAPER_JOINTS))  # ros2 bag record, old names
    assert not is_paper_wire({}, ["left_wheel_joint", "right_wheel_joint"])
