"""``read_arrays``: numeric fields of one topic as numpy arrays, fast enough for hour-long runs.

Indexed MCAP files (ours, and ``ros2 bag record -s mcap``) take the vectorised
path of :mod:`~arnnedvsc_ros.bag.mcapindex` + :mod:`~arnnedvsc_ros.bag.cdrlayout`;
anything else (no index, varying layouts, big-endian CDR) falls back to rosbags'
deserializer one message at a time, giving the same numbers, only slower.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from arnnedvsc_ros.bag import metadata, schema
from arnnedvsc_ros.bag.cdrlayout import Layout, LayoutError, layout
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.mcapindex import ChannelChunk, channel_chunks
from arnnedvsc_ros.bag.reader import find_topic, open_bag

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
                  sink: dict[str, list[np.ndarray]]) -> None:
    order = np.arange(len(chunk.start))
    for size in np.unique(chunk.length):
        rows = order[chunk.length == size]
        while len(rows):
            try:
                values, rows_left = _fast_rows(chunk, rows, msgtype, fields)
            except LayoutError:
                values, rows_left = _slow_rows(chunk, rows[:1], msgtype, fields), rows[1:]
                good = rows[:1]
            else:
                good = rows[~np.isin(rows, rows_left)]
            sink["log_time"].append(chunk.log_time[good])
            for name in fields:
                sink[name].append(values[name])
            rows = rows_left


def _slow_rows(chunk: ChannelChunk, rows: np.ndarray, msgtype: str,
               fields: list[str]) -> dict[str, np.ndarray]:
    store = schema.typestore()
    msgs = [store.deserialize_cdr(
        chunk.buffer[chunk.start[r]:chunk.start[r] + chunk.length[r]].tobytes(), msgtype)
        for r in rows]
    return {name: np.asarray([np.asarray(extract(m, name)) for m in msgs]) for name in fields}


def read_arrays(path: str | Path, topic: str, fields: list[str]) -> dict[str, np.ndarray]:
    """Numeric ``fields`` of every ``topic`` message, in log-time order, plus ``log_time``.

    A field is a dotted path into the message (``position``, ``header.stamp``,
    ``pose.pose.position.x``, ``layout.dim[0].size``); sequences give an (n, k)
    array, Time messages int64 nanoseconds. Raises BagError for a missing topic
    or field, or when a sequence changes length within the topic.
    """
    directory = Path(path)
    info = metadata.read(directory) if directory.is_dir() else None
    if info is None:
        raise BagError(f"{directory}: not a bag directory")
    name, msgtype = find_topic(info, topic, directory)
    sink: dict[str, list[np.ndarray]] = {k: [] for k in ["log_time", *fields]}
    for rel in info["relative_file_paths"]:
        file = directory / rel
        if not file.is_file():
            raise BagError(f"{file}: listed in metadata.yaml but missing; "
                           f"run `arnnedvsc bag reindex {directory}`")
        with file.open("rb") as fh:
            chunks = channel_chunks(fh, name) if rel.endswith(".mcap") else None
            if chunks is not None:
                for chunk in chunks:
                    _decode_chunk(chunk, msgtype, fields, sink)
                continue
        with open_bag(directory, files=[rel]) as bag:  # unindexed: the slow, general path
            for _, _, stamp, msg in bag.messages(topics=[name]):
                sink["log_time"].append(np.asarray([stamp], dtype=np.int64))
                for f in fields:
                    sink[f].append(np.asarray([extract(msg, f)]))
    return _finish(sink, topic)


def _finish(sink: dict[str, list[np.ndarray]], topic: str) -> dict[str, np.ndarray]:
    if not sink["log_time"]:
        return {k: np.zeros(0) if k != "log_time" else np.zeros(0, dtype=np.int64) for k in sink}
    times = np.concatenate(sink["log_time"])
    order = np.argsort(times, kind="stable")
    out = {"log_time": times[order]}
    for name, parts in sink.items():
        if name == "log_time":
            continue
        shapes = {p.shape[1:] for p in parts}
        if len(shapes) > 1:
            raise BagError(f"{topic}: field {name!r} changes length within the bag "
                           f"({sorted(shapes)}); read it with open_bag() instead")
        out[name] = np.concatenate(parts)[order]
    return out
