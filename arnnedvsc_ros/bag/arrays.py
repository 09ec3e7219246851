"""``read_arrays``: numeric fields of one topic as numpy arrays, fast enough for hour-long runs.

Indexed MCAP files (ours, and ``ros2 bag record -s mcap``) take the vectorised
path of :mod:`~arnnedvsc_ros.bag.mcapindex` + :mod:`~arnnedvsc_ros.bag.cdrlayout`;
anything else (no index, varying layouts, big-endian CDR) falls back to rosbags'
deserializer one message at a time, giving the same numbers, only slower.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from arnnedvsc_ros.bag import folder, metadata, schema
from arnnedvsc_ros.bag.cdrlayout import Layout, LayoutError, layout
from arnnedvsc_ros.bag.chunks import DamagedChunk
from arnnedvsc_ros.bag.errors import BagError, BagWarning
from arnnedvsc_ros.bag.mcapindex import ChannelChunk, channel_chunks
from arnnedvsc_ros.bag.reader import check_file, find_topic, open_bag

_INDEX = re.compile(r"^(\w+)\[(\d+)\]$")


def _resolve(lay: Layout, name: str) -> tuple[str, ...]:
    """The slot paths behind a requested field (a Time message gives sec + nanosec)."""
    if name in lay.slots:
        return (name,)
    if f"{name}.sec" in lay.slots and f"{name}.nanosec" in lay.slots:
        return (f"{name}.sec", f"{name}.nanosec")
    raise KeyError(name)


def _gather(chunk: ChannelChunk, rows: np.ndarray, offset: int, dtype: str,
            count: int | None) -> np.ndarray:
    width = np.dtype(dtype).itemsize * (1 if count is None else count)
    if width == 0:
        return np.zeros((len(rows), 0), dtype=dtype)
    idx = chunk.start[rows][:, None] + offset + np.arange(width)
    values = chunk.buffer[idx].view(dtype)
    return values[:, 0] if count is None else values


def _combine(parts: list[np.ndarray]) -> np.ndarray:
    if len(parts) == 1:
        return parts[0]
    sec, nsec = parts
    return sec.astype(np.int64) * 1_000_000_000 + nsec.astype(np.int64)


def _fast_rows(chunk: ChannelChunk, rows: np.ndarray, msgtype: str,
               fields: list[str]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Decode ``rows`` sharing the first row's layout; returns values and the leftover rows."""
    first = int(rows[0])
    data = chunk.buffer[chunk.start[first]:chunk.start[first] + chunk.length[first]]
    lay = layout(data.tobytes(), msgtype)
    if lay.prefixes:
        pos = np.asarray(lay.prefixes)[:, None] + np.arange(4)
        probe = chunk.buffer[chunk.start[rows][:, None, None] + pos[None]]
        same = (probe == probe[0]).all(axis=(1, 2))
    else:
        same = np.ones(len(rows), dtype=bool)
    good = rows[same]
    out: dict[str, np.ndarray] = {}
    for name in fields:
        try:
            paths = _resolve(lay, name)
        except KeyError:
            raise BagError(f"{msgtype} has no numeric field {name!r}; numeric fields: "
                           f"{', '.join(lay.slots)}") from None
        out[name] = _combine([_gather(chunk, good, lay.slots[p].offset, lay.slots[p].dtype,
                                      lay.slots[p].count) for p in paths])
    return out, rows[~same]


def extract(msg: object, name: str) -> object:
    """The value of dotted field ``name`` of a deserialized message (Time becomes int ns)."""
    value = msg
    for part in name.split("."):
        match = _INDEX.match(part)
        if match:
            value = getattr(value, match.group(1))[int(match.group(2))]
        else:
            value = getattr(value, part)
    if hasattr(value, "sec") and hasattr(value, "nanosec"):
        return int(value.sec) * 1_000_000_000 + int(value.nanosec)
    return value


def _decode_chunk(chunk: ChannelChunk, msgtype: str, fields: list[str],
                  sink: dict[str, list[np.ndarray]]) -> int:
    """Decode every message of ``chunk`` into ``sink``; returns how many did not decode."""
    order = np.arange(len(chunk.start))
    bad = 0
    for size in np.unique(chunk.length):
        rows = order[chunk.length == size]
        while len(rows):
            try:
                values, rows_left = _fast_rows(chunk, rows, msgtype, fields)
            except LayoutError:
                one = _slow_row(chunk, int(rows[0]), msgtype, fields)
                rows_left = rows[1:]
                if one is None:
                    bad += 1
                    rows = rows_left
                    continue
                values, good = one, rows[:1]
            else:
                good = rows[~np.isin(rows, rows_left)]
            sink["log_time"].append(chunk.log_time[good])
            for name in fields:
                sink[name].append(values[name])
            rows = rows_left
    return bad


def _slow_row(chunk: ChannelChunk, row: int, msgtype: str,
              fields: list[str]) -> dict[str, np.ndarray] | None:
    """One message through rosbags' deserializer; None if its bytes are not a ``msgtype``."""
    data = chunk.buffer[chunk.start[row]:chunk.start[row] + chunk.length[row]].tobytes()
    try:
        msg = schema.typestore().deserialize_cdr(data, msgtype)
    except Exception:  # rosbags raises assorted errors for bytes that are not the type
        return None
    try:
        return {name: np.asarray([np.asarray(extract(msg, name))]) for name in fields}
    except (AttributeError, IndexError):
        raise BagError(f"{msgtype} has no field {', '.join(fields)}") from None


def read_arrays(path: str | Path, topic: str, fields: list[str], *,
                problems: list[str] | None = None) -> dict[str, np.ndarray]:
    """Numeric ``fields`` of every ``topic`` message, in log-time order, plus ``log_time``.

    A field is a dotted path into the message (``position``, ``header.stamp``,
    ``pose.pose.position.x``, ``layout.dim[0].size``); sequences give an (n, k)
    array, Time messages int64 nanoseconds. Raises BagError for a missing topic
    or field. What cannot be read is skipped and said in one line each, appended to
    ``problems`` (else issued as :class:`BagWarning`): messages whose sequence has another
    length than most of the topic's, and damaged chunks (with their message counts).
    """
    directory = Path(path)
    info = metadata.read(directory) if directory.is_dir() else None
    if info is None:
        raise BagError(f"{directory}: not a bag directory")
    name, msgtype = find_topic(info, topic, directory)
    sink: dict[str, list[np.ndarray]] = {k: [] for k in ["log_time", *fields]}
    for rel in folder.entries(info, directory / "metadata.yaml"):
        file = folder.storage_file(directory, rel)
        if not file.exists():
            raise BagError(f"{file}: listed in metadata.yaml but missing; "
                           f"run `arnnedvsc bag reindex {directory}`")
        check_file(file, directory)  # the summary's own CRC, before trusting its indexes
        damaged: list[DamagedChunk] = []
        with folder.open_regular(file) as fh:
            chunks = channel_chunks(fh, name, damaged) if rel.endswith(".mcap") else None
            if chunks is not None:
                bad = sum(_decode_chunk(chunk, msgtype, fields, sink) for chunk in chunks)
                for d in damaged:
                    counts = [d.messages.get(i) for i in d.messages]
                    n = "an unknown number of" if None in counts or not counts \
                        else str(sum(c or 0 for c in counts))
                    _warn(problems, f"{name}: {n} messages skipped in damaged {d.where()}")
                if bad:
                    _warn(problems, f"{name}: {bad} messages in {rel} are not valid {msgtype} "
                                    "and were skipped")
                continue
        with open_bag(directory, files=[rel]) as bag:  # unindexed: the slow, general path
            for _, _, stamp, msg in bag.messages(topics=[name]):
                sink["log_time"].append(np.asarray([stamp], dtype=np.int64))
                for f in fields:
                    sink[f].append(np.asarray([extract(msg, f)]))
    return _finish(sink, topic, problems)


def _finish(sink: dict[str, list[np.ndarray]], topic: str,
            problems: list[str] | None) -> dict[str, np.ndarray]:
    if not sink["log_time"]:
        return {k: np.zeros(0) if k != "log_time" else np.zeros(0, dtype=np.int64) for k in sink}
    keep = _common_shapes(sink, topic, problems)
    times = np.concatenate([t for t, k in zip(sink["log_time"], keep, strict=True) if k])
    order = np.argsort(times, kind="stable")
    out = {"log_time": times[order]}
    for name, parts in sink.items():
        if name != "log_time":
            out[name] = np.concatenate([p for p, k in zip(parts, keep, strict=True) if k])[order]
    return out


def _common_shapes(sink: dict[str, list[np.ndarray]], topic: str,
                   problems: list[str] | None) -> list[bool]:
    """Which batches to keep: those whose every field has the shape most messages have.

    A sequence that changes length within a topic (a node restarted with other joints, a
    hand-published message) must not cost the whole topic; the odd messages are dropped
    and counted instead.
    """
    sizes = [len(t) for t in sink["log_time"]]
    keep = [True] * len(sizes)
    for name, parts in sink.items():
        if name == "log_time":
            continue
        votes: dict[tuple[int, ...], int] = {}
        for part, n in zip(parts, sizes, strict=True):
            votes[part.shape[1:]] = votes.get(part.shape[1:], 0) + n
        if len(votes) < 2:
            continue
        common = max(votes, key=votes.get)
        odd = {shape: n for shape, n in votes.items() if shape != common}
        for i, part in enumerate(parts):
            if part.shape[1:] != common:
                keep[i] = False
        _warn(problems, f"{topic}: {sum(odd.values())} of {sum(sizes)} messages skipped: "
                        f"field {name!r} has shape {_shapes(odd)} in them, {list(common)} in "
                        "the others")
    return keep


def _shapes(shapes: dict[tuple[int, ...], int]) -> str:
    return ", ".join(f"{list(s)} ({n})" for s, n in sorted(shapes.items()))


def _warn(problems: list[str] | None, text: str) -> None:
    """Report something read_arrays skipped: into ``problems``, else as a BagWarning."""
    if problems is not None:
        problems.append(text)
    else:
        warnings.warn(BagWarning(text), stacklevel=3)
