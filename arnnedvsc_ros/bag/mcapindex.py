"""Fetch one channel's messages from an indexed MCAP file, a whole chunk at a time, with numpy.

The ``mcap`` readers build a Python object per message (~150 k messages/s);
a 1-hour 400 Hz run has 1.44 M messages per topic. With the summary's chunk
indexes and each chunk's message index we can instead jump to the chunk,
decompress it once and find every message of one channel by vectorised
offset arithmetic, never touching the other topics' records.

Every chunk is checked first (:mod:`~arnnedvsc_ros.bag.chunks`: framing, size, CRC); a
damaged one is skipped and listed in ``damaged`` with its message counts. A message index
that does not fit its (intact) chunk is not trusted: the chunk's records are walked instead.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
from mcap.reader import make_reader

from arnnedvsc_ros.bag.chunks import (
    MESSAGE,
    ChunkError,
    DamagedChunk,
    message_index,
    read_chunk,
    walk_messages,
)

_MESSAGE_DATA = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log, publish


@dataclass
class ChannelChunk:
    """One chunk's messages of one channel: a byte buffer plus per-message positions."""

    buffer: np.ndarray  # uint8, the decompressed chunk records
    log_time: np.ndarray  # int64 ns
    start: np.ndarray  # int64 offset of each message's data in ``buffer``
    length: np.ndarray  # int64 data length


def channel_chunks(fh: BinaryIO, topic: str, damaged: list[DamagedChunk] | None = None
                   ) -> Iterator[ChannelChunk] | None:
    """Chunks of ``topic`` in file order, or None when the file lacks the needed indexes.

    Chunks that fail their checks are appended to ``damaged`` (when given) and skipped.
    """
    try:
        summary = make_reader(fh).get_summary()
    except Exception:  # any unreadable summary just means "use the slow path"
        return None
    if summary is None or not summary.chunk_indexes:
        return None
    ids = {c.id for c in summary.channels.values() if c.topic == topic}
    if not ids:
        return iter(())
    if any(not ci.message_index_offsets for ci in summary.chunk_indexes):
        return None
    indexes = sorted(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset)
    return _iterate(fh, indexes, ids, [] if damaged is None else damaged)


def _iterate(fh: BinaryIO, indexes: list, ids: set[int], damaged: list[DamagedChunk]
             ) -> Iterator[ChannelChunk]:
    name = getattr(fh, "name", "?")
    for number, ci in enumerate(indexes, start=1):
        offsets = {i: ci.message_index_offsets[i] for i in ids if i in ci.message_index_offsets}
        if not offsets:
            continue
        index_end = ci.chunk_start_offset + ci.chunk_length + ci.message_index_length
        counts: dict[int, int | None] = {}
        pairs_by_id: dict[int, np.ndarray | None] = {}
        for cid, off in offsets.items():
            try:
                pairs_by_id[cid] = message_index(fh, off, cid, index_end)
                counts[cid] = len(pairs_by_id[cid])
            except ChunkError:
                pairs_by_id[cid], counts[cid] = None, None
        try:
            records = read_chunk(fh, ci.chunk_start_offset, ci.chunk_length)
            buf = np.frombuffer(records, dtype=np.uint8)
            found = _indexed(buf, pairs_by_id, ids)
            if found is None:  # the index does not fit the checked data: trust the data
                found = _walked(records, ids)
        except ChunkError as exc:
            damaged.append(DamagedChunk(Path(str(name)).name, number, len(indexes),
                                        ci.chunk_start_offset, str(exc), counts))
            continue
        if len(found[0]):
            yield ChannelChunk(buf, *found)


def _indexed(buf: np.ndarray, pairs_by_id: dict[int, np.ndarray | None], ids: set[int]
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(log time, data start, data length) from the message index, or None if it lies."""
    if any(p is None for p in pairs_by_id.values()):
        return None
    parts = [p for p in pairs_by_id.values() if p is not None and len(p)]
    if not parts:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = np.concatenate(parts)
    pairs = pairs[np.argsort(pairs[:, 1], kind="stable")]  # file order inside the chunk
    rec = pairs[:, 1].astype(np.int64)
    if rec.min() < 0 or rec.max() + _MESSAGE_DATA > len(buf):
        return None
    # record length: 8 little-endian bytes after the opcode, gathered for every message
    reclen = buf[rec[:, None] + 1 + np.arange(8)].copy().view("<u8").ravel()
    channel = buf[rec[:, None] + 9 + np.arange(2)].copy().view("<u2").ravel()
    log_time = buf[rec[:, None] + 15 + np.arange(8)].copy().view("<u8").ravel()
    ok = ((buf[rec] == MESSAGE) & np.isin(channel, list(ids))
          & (reclen >= _MESSAGE_DATA - 9) & (reclen <= len(buf) - rec - 9)
          & (log_time == pairs[:, 0]))
    if not ok.all():
        return None
    reclen = reclen.astype(np.int64)
    return pairs[:, 0].astype(np.int64), rec + _MESSAGE_DATA, reclen - (_MESSAGE_DATA - 9)


def _walked(records: bytes, ids: set[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same from the chunk's own records (ChunkError if they do not parse either)."""
    rows = [(t, start, n) for cid, t, start, n in walk_messages(records) if cid in ids]
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    a = np.asarray(rows, dtype=np.int64)
    return a[:, 0], a[:, 1], a[:, 2]


def raw_messages(fh: BinaryIO, topics: set[str], damaged: list[DamagedChunk]
                 ) -> Iterator[tuple[str, int, bytes]] | None:
    """``(topic, log time, CDR bytes)`` of ``topics`` in log-time order, from checked chunks
    only (a damaged one is appended to ``damaged`` and skipped); None without chunk indexes.

    Chunks are opened lazily in order of their first message, so memory holds the chunks
    whose time ranges overlap, not the file.
    """
    import heapq

    try:
        summary = make_reader(fh).get_summary()
    except Exception:  # the caller checked the file; an unreadable summary: no fast path
        return None
    if summary is None or not summary.chunk_indexes:
        return None
    names = {c.id: c.topic for c in summary.channels.values() if c.topic in topics}
    order = sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time,
                                                        c.chunk_start_offset))
    number = {ci.chunk_start_offset: n for n, ci in enumerate(
        sorted(order, key=lambda c: c.chunk_start_offset), start=1)}
    name = Path(str(getattr(fh, "name", "?"))).name

    def generate() -> Iterator[tuple[str, int, bytes]]:
        heap: list[tuple[int, int, int, str, bytes]] = []
        seq, i = 0, 0
        while i < len(order) or heap:
            # open every chunk that may hold a message before the earliest one in hand
            while i < len(order) and (not heap or order[i].message_start_time <= heap[0][0]):
                ci = order[i]
                i += 1
                if ci.message_index_offsets and not set(names) & set(ci.message_index_offsets):
                    continue
                try:
                    records = read_chunk(fh, ci.chunk_start_offset, ci.chunk_length)
                    found = walk_messages(records)
                except ChunkError as exc:
                    damaged.append(DamagedChunk(name, number[ci.chunk_start_offset],
                                                len(order), ci.chunk_start_offset, str(exc)))
                    continue
                for cid, log_time, start, length in found:
                    if cid in names:
                        heapq.heappush(heap, (log_time, seq, cid, names[cid],
                                              records[start:start + length]))
                        seq += 1
            if heap:
                log_time, _, _, topic, data = heapq.heappop(heap)
                yield topic, log_time, data

    return generate()
