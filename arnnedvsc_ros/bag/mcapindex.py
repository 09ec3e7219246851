"""Fetch one channel's messages from an indexed MCAP file, a whole chunk at a time, with numpy.

The ``mcap`` readers build a Python object per message (~150 k messages/s);
a 1-hour 400 Hz run has 1.44 M messages per topic. With the summary's chunk
indexes and each chunk's message index we can instead jump to the chunk,
decompress it once and find every message of one channel by vectorised
offset arithmetic, never touching the other topics' records.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np
from mcap.reader import make_reader

from arnnedvsc_ros.bag.errors import BagError

_MESSAGE_DATA = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log, publish


@dataclass
class ChannelChunk:
    """One chunk's messages of one channel: a byte buffer plus per-message positions."""

    buffer: np.ndarray  # uint8, the decompressed chunk records
    log_time: np.ndarray  # int64 ns
    start: np.ndarray  # int64 offset of each message's data in ``buffer``
    length: np.ndarray  # int64 data length


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-not-found]

        return lz4.frame.decompress(data)
    raise BagError(f"unsupported MCAP chunk compression {compression!r}")


def _chunk_records(fh: BinaryIO, offset: int, length: int) -> bytes:
    fh.seek(offset)
    raw = fh.read(length)
    # opcode(1) len(8) start(8) end(8) uncompressed_size(8) crc(4) compression(str) records(u64+)
    pos = 1 + 8 + 8 + 8
    (size,) = struct.unpack_from("<Q", raw, pos)
    pos += 8 + 4
    (clen,) = struct.unpack_from("<I", raw, pos)
    compression = raw[pos + 4:pos + 4 + clen].decode()
    pos += 4 + clen
    (rlen,) = struct.unpack_from("<Q", raw, pos)
    return _decompress(compression, raw[pos + 8:pos + 8 + rlen], size)


def _message_index(fh: BinaryIO, offset: int) -> np.ndarray:
    fh.seek(offset)
    head = fh.read(1 + 8 + 2 + 4)
    (count_bytes,) = struct.unpack_from("<I", head, 11)
    pairs = np.frombuffer(fh.read(count_bytes), dtype="<u8").reshape(-1, 2)
    return pairs


def channel_chunks(fh: BinaryIO, topic: str) -> Iterator[ChannelChunk] | None:
    """Chunks of ``topic`` in file order, or None when the file lacks the needed indexes."""
    try:
        summary = make_reader(fh).get_summary()
    except Exception:  # any unreadable summary just means "use the slow path"
        return None
    if summary is None or not summary.chunk_indexes:
        return None
    ids = [c.id for c in summary.channels.values() if c.topic == topic]
    if not ids:
        return iter(())
    if any(not ci.message_index_offsets for ci in summary.chunk_indexes):
        return None
    indexes = sorted(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset)
    return _iterate(fh, indexes, set(ids))


def _iterate(fh: BinaryIO, indexes: list, ids: set[int]) -> Iterator[ChannelChunk]:
    for ci in indexes:
        offsets = [ci.message_index_offsets[i] for i in ids if i in ci.message_index_offsets]
        if not offsets:
            continue
        pairs = np.concatenate([_message_index(fh, o) for o in offsets])
        if len(pairs) == 0:
            continue
        pairs = pairs[np.argsort(pairs[:, 1], kind="stable")]  # file order inside the chunk
        records = np.frombuffer(_chunk_records(fh, ci.chunk_start_offset, ci.chunk_length),
                                dtype=np.uint8)
        rec = pairs[:, 1].astype(np.int64)
        # record length: 8 little-endian bytes after the opcode, gathered for every message
        length_bytes = records[rec[:, None] + 1 + np.arange(8)]
        reclen = length_bytes.copy().view("<u8").ravel().astype(np.int64)
        yield ChannelChunk(records, pairs[:, 0].astype(np.int64), rec + _MESSAGE_DATA,
                           reclen - (_MESSAGE_DATA - 9))
