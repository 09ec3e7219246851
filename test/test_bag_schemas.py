"""Every schema a bag stores parses with parsers that are not ours, under Foxglove's name rule.

rosbags (the library that generates the text) and mcap-ros2-support (a vendored copy of
rosidl_adapter's .msg parser) both accept ``MSG: pkg/msg/Type`` and ``MSG: pkg/Type``
alike, so on their own they would not catch the defect Foxglove reported. Foxglove's
@foxglove/rosmsg finds a field's type by the exact spelling of the field line
(``std_msgs/Header``); the strict check below applies that rule on top of rosidl's parse.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2._vendor.rosidl_adapter.parser import parse_message_string
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import get_types_from_msg

from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.writer import BagWriter
from arnnedvsc_ros.cli import main

CONFIG = Path(__file__).resolve().parents[1] / "config" / "dmr_circle.yaml"
DELIMITER = "=" * 80
# every type the recorder subscribes to by default, and what offline bags write
RECORDED_TYPES = [
    "sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray", "nav_msgs/msg/Odometry",
    "nav_msgs/msg/Path", "std_msgs/msg/Header", "diagnostic_msgs/msg/DiagnosticArray",
    "rosgraph_msgs/msg/Clock", "rcl_interfaces/msg/ParameterEvent", "rcl_interfaces/msg/Log",
]


def sections(text: str) -> list[tuple[str | None, str]]:
    """(name on the ``MSG:`` line or None for the top level, body) of a ros2msg text."""
    out: list[tuple[str | None, str]] = []
    for i, part in enumerate(text.split("\n" + DELIMITER + "\n")):
        if i == 0:
            out.append((None, part))
            continue
        first, _, body = part.partition("\n")
        match = re.fullmatch(r"MSG: (\S+)", first)
        assert match, f"section {i} starts with {first!r}, not 'MSG: <type>'"
        out.append((match.group(1), body))
    return out


def strict_parse(msgtype: str, text: str) -> dict[str, object]:
    """Parse ``text`` with rosidl's parser, one section at a time, and resolve each complex
    field type by its spelling (``pkg/Type``) to exactly one ``MSG:`` section, as Foxglove's
    parser does. Returns the parsed specs by name; AssertionError names what is wrong."""
    specs: dict[str, object] = {}
    for name, body in sections(text):
        full = msgtype.replace("/msg/", "/") if name is None else name
        assert full.count("/") == 1, f"{msgtype}: section name {full!r} is not 'pkg/Type'"
        pkg, short = full.split("/")
        assert full not in specs, f"{msgtype}: {full} defined twice"
        specs[full] = parse_message_string(pkg, short, body)
    for full, spec in specs.items():
        for f in spec.fields:
            if f.type.is_primitive_type():
                continue
            wanted = f"{f.type.pkg_name}/{f.type.type}"
            assert wanted in specs, (f"{msgtype}: field {full}.{f.name} of type {wanted} has "
                                     f"no 'MSG: {wanted}' section (sections: {sorted(specs)})")
    return specs


def stored_schemas(bag: Path) -> dict[str, tuple[str, str]]:
    """Schema name -> (encoding, text) over every MCAP file of ``bag``."""
    out: dict[str, tuple[str, str]] = {}
    for file in sorted(bag.glob("*.mcap")):
        with file.open("rb") as fh:
            summary = make_reader(fh).get_summary()
        for s in summary.schemas.values():
            out[s.name] = (s.encoding, s.data.decode())
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A bag holding every recorded type (one default-constructed message each)."""
    path = tmp_path_factory.mktemp("schemas") / "all_types"
    store = schema.typestore()
    with BagWriter(path) as bag:
        for i, msgtype in enumerate(RECORDED_TYPES):
            topic = f"/t{i}"
            bag.add_topic(topic, msgtype)
            msg = _default(store, msgtype)
            bag.write(topic, 1_000 + i, store.serialize_cdr(msg, msgtype))
    return path


def _default(store, msgtype: str) -> object:
    """A message of ``msgtype`` with zero / empty fields (built from rosbags' field defs)."""
    from rosbags.interfaces import Nodetype

    cls = store.types[msgtype]
    _, fields = store.fielddefs[msgtype]
    values = {}
    for name, (kind, detail) in fields:
        if kind == Nodetype.BASE:
            values[name] = "" if detail[0] == "string" else (False if detail[0] == "bool"
                                                              else 0)
        elif kind == Nodetype.NAME:
            values[name] = _default(store, detail)
        elif kind == Nodetype.ARRAY:
            (sub, subdetail), length = detail
            if sub == Nodetype.BASE and subdetail[0] != "string":
                values[name] = np.zeros(length, dtype=float)
            else:
                values[name] = [_default(store, subdetail) if sub == Nodetype.NAME else ""
                                for _ in range(length)]
        else:
            (sub, subdetail), _ = detail
            values[name] = np.zeros(0) if sub == Nodetype.BASE and subdetail[0] != "string" \
                else []
    return cls(**values)


def test_strict_check_catches_the_long_separator_name() -> None:
    """The check itself: the old ``MSG: std_msgs/msg/Header`` spelling must fail it."""
    good = schema.message_definition("nav_msgs/msg/Odometry")
    strict_parse("nav_msgs/msg/Odometry", good)
    bad = re.sub(r"^MSG: (\w+)/(\w+)$", r"MSG: \1/msg/\2", good, flags=re.MULTILINE)
    assert bad != good
    with pytest.raises(AssertionError, match="is not 'pkg/Type'"):
        strict_parse("nav_msgs/msg/Odometry", bad)


def test_separators_are_spelled_as_rosbag2_jazzy_writes_them() -> None:
    """rosbag2 Jazzy's LocalMessageDefinitionSource: empty line, 80 '=', 'MSG: pkg/Type'."""
    text = schema.message_definition("std_msgs/msg/Header")
    assert text == ("builtin_interfaces/Time stamp\nstring frame_id\n\n" + DELIMITER + "\n"
                    "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")


def test_every_stored_schema_parses_strictly(recorded: Path, tmp_path: Path, capsys) -> None:
    offline = tmp_path / "offline"
    assert main(["sim", "--config", str(CONFIG), "--duration", "0.05", "--no-plots", "--quiet",
                 "--out", str(tmp_path / "sim"), "--bag", str(offline)]) == 0
    capsys.readouterr()
    seen = {}
    for bag in (recorded, offline):
        seen.update(stored_schemas(bag))
    assert set(RECORDED_TYPES) <= set(seen)
    for msgtype, (encoding, text) in seen.items():
        assert encoding == "ros2msg"
        specs = strict_parse(msgtype, text)
        # the same text through rosbags' own msg parser gives the same set of types
        types = get_types_from_msg(text, msgtype)
        assert {k.replace("/msg/", "/") for k in types} == set(specs), msgtype


def test_mcap_ros2_decodes_with_the_stored_schemas(recorded: Path) -> None:
    """Decoding uses only the stored text (the decoder has no typestore of its own)."""
    file = next(recorded.glob("*.mcap"))
    with file.open("rb") as fh:
        decoded = {ch.topic: msg for _, ch, _, msg in
                   make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()}
    assert len(decoded) == len(RECORDED_TYPES)
    assert decoded["/t4"].frame_id == "" and decoded["/t4"].stamp.sec == 0
