"""Flipped bytes in real bag files: `bag info`, `analyze`, `bag reindex` never show a traceback.

Any damage is either one line on stderr (exit 1) or a warning naming the skipped chunks and
their message counts; a chunk whose data changed while its CRC did not is never read as
if it were fine.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from arnnedvsc_ros import params
from arnnedvsc_ros.bag.simbag import write_trace
from arnnedvsc_ros.cli import main
from arnnedvsc_ros.offline import run_set

CONFIG = Path(__file__).resolve().parents[1] / "config" / "dmr_circle.yaml"
pytest_plugins = ["disk_helpers"]  # the small_disk fixture
# an uncompressed chunk record: opcode, length, start, end, size, crc, "" (u32), records (u64)
RECORDS_AT = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same 1 s offline run as an uncompressed and as a zstd bag (small chunks)."""
    root = tmp_path_factory.mktemp("corrupt")
    values = params.load(str(CONFIG), {"sim.duration": 1.0})
    trace = run_set(values).trace
    out = {}
    for name, compression in (("plain", None), ("zstd", "zstd"), ("lz4", "lz4")):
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


# --- hostile bags: crafted, not flipped -----------------------------------------------------------
# Each case mutates a real bag in a way meant to make a reader leave its folder, eat memory or
# raise; every reader must answer in one line (or a warning), and must not open a file
# outside the bag folder (an audit hook records every open of this process).

_OPENED: list[str] = []
_WATCH = [False]


def _audit(event: str, args: tuple) -> None:
    if _WATCH[0] and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
        _OPENED.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)


def _run_watched(capsys, *argv: str) -> tuple[int, str, str, list[str]]:
    """``_cli`` recording the paths this process opens meanwhile (absolute, resolved)."""
    _OPENED.clear()
    _WATCH[0] = True
    try:
        code, out, err = _cli(capsys, *argv)
    finally:
        _WATCH[0] = False
    return code, out, err, [str(Path(p).resolve()) for p in _OPENED if not p.startswith("<")]


def _readers(bag: Path, tmp: Path) -> list[list[str]]:
    """Every bag-reading command on ``bag`` that needs no ROS graph."""
    return [["bag", "info", str(bag)],
            ["analyze", str(bag), "--out", str(tmp / "an"), "--quiet", "--no-plots"],
            ["resim", str(bag), "--out", str(tmp / "rs"), "--quiet", "--no-plots",
             "--duration", "0.05"]]


def _set_paths(bag: Path, paths) -> None:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["relative_file_paths"] = paths
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))


def _one_refusal(code: int, err: str, opened: list[str], outside: Path, *words: str) -> None:
    assert code == 1, err
    _one_line_errors(err)
    assert len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)
    assert not [p for p in opened if p.startswith(str(outside))], opened


@pytest.mark.parametrize("how", ["dotdot", "absolute", "symlink"])
def test_storage_files_outside_the_folder_are_refused(bags, tmp_path: Path, capsys,
                                                      how: str) -> None:
    outside = tmp_path / "outside"
    outside.mkdir()
    bag, file = _copy(bags["plain"], tmp_path / "inbox" / "bag")
    secret = outside / "secret.mcap"
    shutil.copy(file, secret)  # a valid bag file: only the folder rule can refuse it
    file.unlink()
    if how == "dotdot":
        entry = "../../outside/secret.mcap"
        _set_paths(bag, [entry])
    elif how == "absolute":
        entry = str(secret)
        _set_paths(bag, [entry])
    else:
        entry = file.name
        file.symlink_to(secret)
    for argv in _readers(bag, tmp_path):
        code, _out, err, opened = _run_watched(capsys, *argv)
        _one_refusal(code, err, opened, outside, repr(entry), "outside the bag folder",
                     "--allow-outside")
    # reindex reads the folder's own *.mcap, never metadata.yaml's list
    code, _out, err, opened = _run_watched(capsys, "bag", "reindex", str(bag))
    _one_refusal(code, err, opened, outside, *(
        [repr(entry), "outside the bag folder"] if how == "symlink" else ["no .mcap files"]))
    # said explicitly, the same bag reads (and really from outside)
    code, out, err, opened = _run_watched(capsys, "bag", "info", str(bag), "--allow-outside")
    assert code == 0, err
    assert str(secret) in opened and "Messages:" in out


def test_a_fifo_in_the_folder_is_never_opened(bags, tmp_path: Path, capsys) -> None:
    bag, file = _copy(bags["plain"], tmp_path / "fifo")
    file.unlink()
    os.mkfifo(file)  # opening it for reading would block this test forever
    for argv in [*_readers(bag, tmp_path), ["bag", "reindex", str(bag)]]:
        code, _out, err, opened = _run_watched(capsys, *argv)
        _one_refusal(code, err, opened, file, "is a FIFO", "regular files")


@pytest.mark.parametrize("paths", [[["a", "b"]], [{"x": 1}], [None], "plain_0.mcap", [7]])
def test_yaml_typed_paths_are_one_line(bags, tmp_path: Path, capsys, paths) -> None:
    bag, _file = _copy(bags["plain"], tmp_path / "typed")
    _set_paths(bag, paths)
    for argv in _readers(bag, tmp_path):
        code, _out, err, _opened = _run_watched(capsys, *argv)
        assert code == 1 and "relative_file_paths" in err, err
        _one_line_errors(err)


def _raw_summary(file: Path) -> list[tuple[int, int, int]]:
    """(position, opcode, length) of every record of the summary section, parsed here."""
    data = file.read_bytes()
    footer = len(data) - 8 - 29
    start = struct.unpack_from("<Q", data, footer + 9)[0]
    out, pos = [], start
    while pos < footer:
        op, length = struct.unpack_from("<BQ", data, pos)
        out.append((pos, op, length))
        pos += 9 + length
    return out


def _no_summary_crc(file: Path) -> None:
    """Zero the footer's summary CRC (0 = not computed), so a patched summary is read."""
    data = bytearray(file.read_bytes())
    data[len(data) - 8 - 4:len(data) - 8] = b"\0\0\0\0"
    file.write_bytes(bytes(data))


def _patch(file: Path, offset: int, fmt: str, *values) -> None:
    data = bytearray(file.read_bytes())
    struct.pack_into(fmt, data, offset, *values)
    file.write_bytes(bytes(data))


def _string_end(data: bytes, pos: int) -> int:
    return pos + 4 + struct.unpack_from("<I", data, pos)[0]


def test_duplicate_channel_ids_are_one_line(bags, tmp_path: Path, capsys) -> None:
    bag, file = _copy(bags["plain"], tmp_path / "dup")
    channels = [(pos, n) for pos, op, n in _raw_summary(file) if op == 0x04]
    assert len(channels) >= 2
    first = struct.unpack_from("<H", file.read_bytes(), channels[0][0] + 9)[0]
    _patch(file, channels[1][0] + 9, "<H", first)  # a second topic under the first one's id
    _no_summary_crc(file)
    for argv in _readers(bag, tmp_path):
        code, _out, err, _opened = _run_watched(capsys, *argv)
        assert code == 1 and f"channel id {first} is defined twice" in err, err
        _one_line_errors(err)
    assert _replay_error(bag, capsys)


def _replay_error(bag: Path, capsys) -> str:
    """`arnnedvsc replay`'s one line on a bag it refuses before starting ROS."""
    code, _out, err = _cli(capsys, "replay", str(bag), "--quiet", "--delay", "0")
    assert code == 1, err
    _one_line_errors(err)
    return err


def _chunk_indexes(file: Path) -> list[int]:
    return [pos for pos, op, _n in _raw_summary(file) if op == 0x08]


@pytest.mark.parametrize("what", ["chunk_length", "message_index_length"])
def test_huge_index_lengths_are_one_line(bags, tmp_path: Path, capsys, what: str) -> None:
    bag, file = _copy(bags["plain"], tmp_path / what)
    pos = _chunk_indexes(file)[0] + 9
    data = file.read_bytes()
    after_map = _string_end(data, pos + 32)  # start, end, chunk offset, chunk length, map
    _patch(file, pos + 24 if what == "chunk_length" else after_map, "<Q", 1 << 62)
    _no_summary_crc(file)
    for argv in _readers(bag, tmp_path):
        code, _out, err, _opened = _run_watched(capsys, *argv)
        assert code == 1 and "past the end of the file" in err, err
        _one_line_errors(err)
    assert "past the end of the file" in _replay_error(bag, capsys)


def test_a_huge_message_record_length_skips_its_chunk(bags, tmp_path: Path, capsys) -> None:
    """A message record claims 2^64 - 1 bytes inside an intact-looking chunk (CRC zeroed)."""
    from arnnedvsc_ros.commands.replay import messages

    bag, file = _copy(bags["plain"], tmp_path / "reclen")
    summary = _summary(file)
    second = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    wheel = next(c.id for c in summary.channels.values() if c.topic == "/wheel_states")
    records = second.chunk_start_offset + RECORDS_AT
    with file.open("rb") as fh:
        fh.seek(second.message_index_offsets[wheel] + 15)
        _log, rel = struct.unpack("<QQ", fh.read(16))
    _patch(file, records + rel + 1, "<Q", (1 << 64) - 1)
    _patch(file, second.chunk_start_offset + 1 + 8 + 8 + 8 + 8, "<I", 0)  # no CRC to catch it
    code, _out, err = _cli(capsys, "bag", "info", str(bag))
    assert code == 0 and "damaged chunk 2" in err and "runs past the end of the chunk" in err
    _one_line_errors(err)
    code, out, err = _cli(capsys, "analyze", str(bag), "--out", str(tmp_path / "an"),
                          "--quiet", "--no-plots")
    assert code == 0 and "Traceback" not in err
    assert "skipped in damaged chunk 2" in out and "runs past the end of the chunk" in out
    warned: list[str] = []
    sent = list(messages([file], {"/wheel_states"}, warned.append))
    assert warned and "chunk 2" in warned[0]
    total = _summary(bags["plain"] / file.name).statistics.channel_message_counts[wheel]
    assert len(sent) == total - _chunk_counts(bags["plain"] / file.name, 2)["/wheel_states"]
    times = [t for _topic, t, _data in sent]
    assert times == sorted(times)


def _bomb(compression: str, inflated: int, room: int) -> bytes:
    """A frame of ``inflated`` zero bytes, padded to exactly ``room`` bytes with a skippable
    frame (both formats skip magic 0x184D2A5?)."""
    zeros = b"\0" * inflated
    if compression == "zstd":
        import zstandard

        frame = zstandard.ZstdCompressor(level=19).compress(zeros)
    else:
        import lz4.frame

        frame = lz4.frame.compress(zeros)
    pad = room - len(frame) - 8
    assert pad >= 0, (len(frame), room)
    return frame + struct.pack("<II", 0x184D2A50, pad) + b"\0" * pad


@pytest.mark.parametrize("kind", ["zstd", "lz4"])
def test_a_chunk_inflating_past_its_declared_size_is_stopped(bags, tmp_path: Path, capsys,
                                                             kind: str) -> None:
    """The chunk still declares its real size; its data inflates to 8 MiB (lz4's ratio caps
    what fits) or 64 MiB: decompression stops one byte past the declared size."""
    bag, file = _copy(bags[kind], tmp_path / kind)
    summary = _summary(file)
    second = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    data = bytearray(file.read_bytes())
    at = second.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4
    records_at = _string_end(bytes(data), at)
    (room,) = struct.unpack_from("<Q", data, records_at)
    data[records_at + 8:records_at + 8 + room] = _bomb(kind, (64 if kind == "zstd" else 8) << 20,
                                                       room)
    file.write_bytes(bytes(data))
    code, _out, err = _cli(capsys, "bag", "info", str(bag))
    assert code == 0 and f"{kind} data inflates past its declared" in err, err
    _one_line_errors(err)
    code, out, err = _cli(capsys, "analyze", str(bag), "--out", str(tmp_path / "an"),
                          "--quiet", "--no-plots")
    assert code == 0 and "inflates past its declared" in out, (out, err)
    warned: list[str] = []
    from arnnedvsc_ros.commands.replay import messages

    list(messages([file], {"/wheel_states"}, warned.append))
    assert warned and "inflates past its declared" in warned[0]


def test_a_declared_bomb_is_refused_before_any_work(bags, tmp_path: Path, capsys) -> None:
    """A zstd chunk declaring 2 GiB decompressed (in its header and its index)."""
    bag, file = _copy(bags["zstd"], tmp_path / "declared")
    second = sorted(_summary(file).chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    _patch(file, second.chunk_start_offset + 1 + 8 + 8 + 8, "<Q", 2 << 30)
    pos = _chunk_indexes(file)[1] + 9
    data = file.read_bytes()
    at = _string_end(data, _string_end(data, pos + 32) + 8)  # map, index length, compression
    assert struct.unpack_from("<Q", data, at + 8)[0] == second.uncompressed_size
    _patch(file, at + 8, "<Q", 2 << 30)
    _no_summary_crc(file)
    for argv in _readers(bag, tmp_path):
        code, _out, err, _opened = _run_watched(capsys, *argv)
        assert code == 1 and "over the 64 MiB limit per chunk" in err, err
        assert "ARNNEDVSC_BAG_MAX_CHUNK_MIB" in err
        _one_line_errors(err)


def test_sim_bag_on_a_full_disk_is_complete_with_what_fit(tmp_path: Path, small_disk,
                                                           capsys) -> None:
    """`sim --bag` on a 2 MB filesystem (a 6 s run needs ~4 MB): one line, and a complete
    bag of the samples that fit, which every reader opens."""
    if small_disk is None:
        pytest.skip("no filesystem of our own to fill on this machine (tmpfs/loop mount)")
    bag = small_disk / "run"
    code, _out, err = _cli(capsys, "sim", "--config", str(CONFIG), "--duration", "6",
                           "--out", str(tmp_path / "out"), "--bag", str(bag), "--no-plots",
                           "--quiet")
    assert code == 1, err
    _one_line_errors(err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "no space left on device after" in lines[0], err
    assert "of 2400 samples; the bag is complete with what fit" in lines[0]
    kept = int(lines[0].split(" after ")[1].split(" of ")[0])
    assert 0 < kept < 2400
    assert (bag / "metadata.yaml").is_file() and not (bag / ".reserve").exists()
    code, _out, err = _cli(capsys, "bag", "info", str(bag))
    assert code == 0 and err == "", err  # every chunk whole, summary and footer in place
    with next(bag.glob("*.mcap")).open("rb") as fh:  # the mcap library's own count
        counts = make_reader(fh).get_summary().statistics.channel_message_counts
    topics = {c.id: c.topic for c in _summary(next(bag.glob("*.mcap"))).channels.values()}
    assert {topics[c]: n for c, n in counts.items()}["/wheel_states"] == kept
    m = json.loads(_analyze(capsys, bag, tmp_path / "an"))["run"]
    assert m["steps"] == kept


def _unindexed_with_bomb(file: Path, frame: bytes, declared: int) -> None:
    """Rewrite ``file`` without summary or message indexes (as a writer that never finished
    its index would leave it), its chunk 2's data replaced by an lz4 ``frame`` that declares
    ``declared`` bytes: readers must walk it, and the libraries would inflate it unbounded."""
    data = file.read_bytes()
    out, pos, n = bytearray(data[:8]), 8, 0
    while True:
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x0F:  # data end
            break
        body = data[pos:pos + 9 + length]
        if op == 0x06:
            n += 1
            if n == 2:
                start, end = struct.unpack_from("<QQ", data, pos + 9)
                rest = (struct.pack("<QQQI", start, end, declared, 0) + struct.pack("<I", 3)
                        + b"lz4" + struct.pack("<Q", len(frame)) + frame)
                body = struct.pack("<BQ", 0x06, len(rest)) + rest
        if op != 0x07:  # message indexes would point into the old layout
            out += body
        pos += 9 + length
    out += struct.pack("<BQI", 0x0F, 4, 0) + struct.pack("<BQQQI", 0x02, 20, 0, 0, 0) + data[:8]
    file.write_bytes(bytes(out))


def test_an_unindexed_lz4_bomb_is_walked_not_inflated(bags, tmp_path: Path, capsys) -> None:
    import lz4.frame

    bag, file = _copy(bags["lz4"], tmp_path / "unindexed")
    _unindexed_with_bomb(file, lz4.frame.compress(b"\0" * (64 << 20)), 1000)
    code, _out, err = _cli(capsys, "bag", "info", str(bag))
    assert code == 0 and "damaged chunk 2" in err and "inflates past its declared 1000" in err
    _one_line_errors(err)
    for argv in _readers(bag, tmp_path)[1:]:
        code, _out, err, _opened = _run_watched(capsys, *argv)
        assert code == 1 and "inflates past its declared 1000 bytes" in err, err
        _one_line_errors(err)
    assert "no chunk index to replay from" in _replay_error(bag, capsys)
    code, out, err = _cli(capsys, "bag", "reindex", str(bag))
    assert code == 0 and "inflates past its declared 1000 bytes" in out, (out, err)
