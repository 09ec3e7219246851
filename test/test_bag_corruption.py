"""Flipped bytes in real bag files: `bag info`, `analyze`, `bag reindex` never show a traceback.

Any damage is either one line on stderr (exit 1) or a warning naming the skipped chunks and
their message counts; a chunk whose data changed while its CRC did not is never read as
if it were fine.
"""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from arnnedvsc_ros import params
from arnnedvsc_ros.bag.simbag import write_trace
from arnnedvsc_ros.cli import main
from arnnedvsc_ros.commands.sim import run_values

CONFIG = Path(__file__).resolve().parents[1] / "config" / "dmr_circle.yaml"
# an uncompressed chunk record: opcode, length, start, end, size, crc, "" (u32), records (u64)
RECORDS_AT = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same 1 s offline run as an uncompressed and as a zstd bag (small chunks)."""
    root = tmp_path_factory.mktemp("corrupt")
    values = params.load(str(CONFIG), {"sim.duration": 1.0})
    trace = run_values(values)
    out = {}
    for name, compression in (("plain", None), ("zstd", "zstd")):
        out[name] = write_trace(trace, values, root / name, compression=compression,
                                split_size=None)
    return out


def _copy(src: Path, dst: Path) -> tuple[Path, Path]:
    shutil.copytree(src, dst)
    return dst, next(dst.glob("*.mcap"))


def _flip(file: Path, offset: int, mask: int = 0xFF) -> None:
    data = bytearray(file.read_bytes())
    data[offset] ^= mask
    file.write_bytes(bytes(data))


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _summary(file: Path):
    with file.open("rb") as fh:
        return make_reader(fh).get_summary()


def _chunk_counts(file: Path, number: int) -> dict[str, int]:
    """Messages per topic in chunk ``number`` (1-based) of the intact ``file``, by the mcap
    library's own stream reader."""
    chunks = [r for r in StreamReader(str(file), emit_chunks=True).records
              if isinstance(r, Chunk)]
    topics = {c.id: c.topic for c in _summary(file).channels.values()}
    counts: dict[str, int] = {}
    for rec in breakup_chunk(chunks[number - 1]):
        if isinstance(rec, Message):
            counts[topics[rec.channel_id]] = counts.get(topics[rec.channel_id], 0) + 1
    return counts


def _one_line_errors(err: str) -> None:
    assert "Traceback" not in err
    for line in err.strip().splitlines():
        assert line.startswith("arnnedvsc "), line


def test_changed_data_with_the_old_crc_is_skipped_and_named(bags, tmp_path: Path,
                                                            capsys) -> None:
    """One byte inside a wheel_states message of chunk 2 changes; its chunk CRC does not."""
    bag, file = _copy(bags["plain"], tmp_path / "changed")
    intact = bags["plain"] / file.name
    summary = _summary(file)
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3 and all(c.compression == "" for c in chunks)
    second = chunks[1]
    wheel = next(c.id for c in summary.channels.values() if c.topic == "/wheel_states")
    # the first wheel_states message in that chunk: the top byte of its last velocity
    # (the last 4 bytes of the message are the empty effort sequence's length)
    records = second.chunk_start_offset + RECORDS_AT
    with file.open("rb") as fh:
        fh.seek(second.message_index_offsets[wheel] + 15)  # opcode, length, channel, size
        _log, rel = struct.unpack("<QQ", fh.read(16))
        fh.seek(records + rel + 1)
        (length,) = struct.unpack("<Q", fh.read(8))
    _flip(file, records + rel + 9 + length - 5, 0x40)
    in_chunk = _chunk_counts(intact, 2)
    lost = in_chunk["/wheel_states"]
    assert lost > 0

    code, _out, err = _cli(capsys, "bag", "info", str(bag))
    assert code == 0
    _one_line_errors(err)
    assert f"damaged chunk 2 of {len(chunks)} in {file.name}" in err and "CRC mismatch" in err
    assert f"{lost} /wheel_states" in err

    code, out, err = _cli(capsys, "analyze", str(bag), "--out", str(tmp_path / "an"),
                          "--quiet", "--no-plots")
    assert code == 0 and "Traceback" not in err
    m = json.loads((tmp_path / "an" / "metrics.json").read_text())["changed"]
    said = f"/wheel_states: {lost} messages skipped in damaged chunk 2 of {len(chunks)}"
    assert any(n.startswith(said) for n in m["notes"]), m["notes"]
    assert said in out
    good = json.loads(_analyze(capsys, bags["plain"], tmp_path / "an_good"))["plain"]
    assert m["steps"] == good["steps"] - lost

    code, out, err = _cli(capsys, "bag", "reindex", str(bag))
    assert code == 0 and "Traceback" not in err
    assert f"skipped damaged chunk 2 in {file.name}" in out and "CRC mismatch" in out
    code, _out, err = _cli(capsys, "bag", "info", str(bag))
    assert code == 0 and err == ""  # the rewritten file is whole again
    _analyze(capsys, bag, tmp_path / "an_repaired")  # ... and remembers what it lost
    m = json.loads((tmp_path / "an_repaired" / "metrics.json").read_text())["changed"]
    assert m["steps"] == good["steps"] - lost
    assert any(n.startswith("repaired by `arnnedvsc bag reindex`, which skipped: "
                            f"{file.name}: damaged chunk 2 in {file.name}") for n in m["notes"])
    with file.open("rb") as fh:
        counts = make_reader(fh).get_summary().statistics.channel_message_counts
    total = sum(_summary(intact).statistics.channel_message_counts.values())
    assert sum(counts.values()) == total - sum(in_chunk.values())


def _analyze(capsys, bag: Path, out: Path) -> str:
    code, _o, err = _cli(capsys, "analyze", str(bag), "--out", str(out), "--quiet",
                         "--no-plots")
    assert code == 0, err
    return (out / "metrics.json").read_text()


def _positions(file: Path, n: int) -> list[int]:
    """Spread offsets plus every structural spot: header, chunk headers, message indexes,
    metadata records, summary, footer."""
    size = file.stat().st_size
    summary = _summary(file)
    spots = {8, 20, size - 9, size - 12, size - 20, size - 30}
    for ci in summary.chunk_indexes[:2]:
        spots.update({ci.chunk_start_offset + k for k in (0, 9, 30, 45, 60)})
        spots.update(o + 3 for o in list(ci.message_index_offsets.values())[:1])
    spots.update(m.offset + 20 for m in summary.metadata_indexes[:2])
    spots.update(range(0, size, max(1, size // n)))
    return sorted(s for s in spots if 0 <= s < size)


@pytest.mark.parametrize("kind", ["plain", "zstd"])
def test_flipped_bytes_never_give_a_traceback(bags, tmp_path: Path, capsys, kind: str) -> None:
    src = bags[kind]
    file0 = next(src.glob("*.mcap"))
    intact = json.loads(_analyze(capsys, src, tmp_path / "intact"))[kind]
    outcomes = {"error": 0, "warning": 0, "clean": 0}
    for i, offset in enumerate(_positions(file0, 12)):
        bag, file = _copy(src, tmp_path / f"b{i}")
        _flip(file, offset)
        for argv in (["bag", "info", str(bag)],
                     ["analyze", str(bag), "--out", str(tmp_path / f"a{i}"), "--quiet",
                      "--no-plots"],
                     ["bag", "reindex", str(bag)],
                     ["analyze", str(bag), "--out", str(tmp_path / f"r{i}"), "--quiet",
                      "--no-plots"]):
            try:
                code, _out, err = _cli(capsys, *argv)
            except Exception as exc:  # a traceback would be this, in a process
                pytest.fail(f"byte {offset} flipped: {' '.join(argv[:2])} raised {exc!r}")
            assert code in (0, 1), (offset, argv, err)
            _one_line_errors(err)
            if argv[0] == "bag" and argv[1] == "info":
                outcomes["error" if code else ("warning" if err else "clean")] += 1
            if argv[0] == "analyze" and code == 0:  # also after reindex: the bag says
                _same_unless_said(intact, argv[3], bag.name, offset)
        shutil.rmtree(bag)
    # the flips hit chunks, indexes and the summary alike: all three outcomes occur
    assert outcomes["error"] and outcomes["warning"], outcomes


def _same_unless_said(intact: dict, out: str, name: str, offset: int) -> None:
    """No silent wrong numbers: metrics differ from the intact bag's only with a note."""
    m = json.loads((Path(out) / "metrics.json").read_text())[name]
    said = [n for n in m["notes"] if "skipped" in n or "unreadable" in n or "damaged" in n
            or "repaired" in n]
    if said:
        return
    skip = {"wall_s", "notes", "missing", "inputs"}
    diff = {k: (v, m.get(k)) for k, v in intact.items() if k not in skip and m.get(k) != v}
    assert not diff, (f"byte {offset} flipped: metrics of {out} changed without a note: "
                      f"{diff}; notes: {m['notes']}")


def test_flipped_metadata_yaml_is_one_line(bags, tmp_path: Path, capsys) -> None:
    src = bags["plain"]
    intact = json.loads(_analyze(capsys, src, tmp_path / "intact"))["plain"]
    text = (src / "metadata.yaml").read_bytes()
    for i, offset in enumerate(range(0, len(text), max(1, len(text) // 12))):
        bag, _ = _copy(src, tmp_path / f"m{i}")
        _flip(bag / "metadata.yaml", offset)
        for argv in (["bag", "info", str(bag)],
                     ["analyze", str(bag), "--out", str(tmp_path / f"a{i}"), "--quiet",
                      "--no-plots"]):
            try:
                code, _out, err = _cli(capsys, *argv)
            except Exception as exc:
                pytest.fail(f"metadata.yaml byte {offset} flipped: {argv[0]} raised {exc!r}")
            assert code in (0, 1)
            _one_line_errors(err)
            if argv[0] == "analyze" and code == 0:
                _same_unless_said(intact, argv[3], bag.name, offset)
        shutil.rmtree(bag)
