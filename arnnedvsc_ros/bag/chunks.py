"""Checked access to the bytes of an MCAP file: chunks (framing, compression, CRC) and summary.

A bag on disk can have any byte flipped. The ``mcap`` library trusts what it reads (a flip
gives UnicodeDecodeError, struct errors or zstd errors, or, inside an uncompressed chunk,
silently wrong numbers), so everything the readers take from a file goes through here
first: a chunk is used only once its record parses, it decompresses to the size it
declares and its CRC32 matches (a CRC of 0 means "not computed", as the MCAP spec says).
A damaged chunk raises :class:`ChunkError`; the callers skip it and say so.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

import numpy as np

from arnnedvsc_ros.bag.errors import BagError

if TYPE_CHECKING:
    from mcap.summary import Summary

CHUNK, MESSAGE_INDEX, MESSAGE, FOOTER, CHANNEL = 0x06, 0x07, 0x05, 0x02, 0x04
_DATA_END = 0x0F
MAGIC = b"\x89MCAP0\r\n"
_FOOTER_BODY = 8 + 8 + 4  # summary_start, summary_offset_start, summary_crc
_FOOTER_RECORD = 1 + 8 + _FOOTER_BODY
# chunk header: opcode, length, start, end, uncompressed size, crc, compression (u32 + str)
_CHUNK_FIXED = 1 + 8 + 8 + 8 + 8 + 4 + 4
_MAX_COMPRESSION_NAME = 16
# bounds on what one chunk may decompress to (docs/bags.md): real chunks are <= a few MiB
# at ~8:1; lz4's format cannot exceed 255:1
CEILING_ENV = "ARNNEDVSC_BAG_MAX_CHUNK_MIB"
DEFAULT_MAX_CHUNK_MIB = 64.0
MAX_RATIO = 256
RATIO_SLACK = 64 * 1024

# verified chunks of this process: (file identity, offset); a topic-by-topic reader
# decompresses each chunk once per topic, the CRC need only be computed the first time
_VERIFIED: set[tuple[str, int, int, int]] = set()


class ChunkError(Exception):
    """One chunk cannot be used; the message says why (for the warning that skips it)."""


@dataclass
class DamagedChunk:
    """A skipped chunk: where it is, why, and how many messages it held per channel id."""

    file: str
    number: int  # 1-based position among the file's chunks
    total: int
    offset: int
    reason: str
    messages: dict[int, int | None] = field(default_factory=dict)

    def where(self) -> str:
        """``chunk 3 of 12 in run_0.mcap (byte 4096: CRC mismatch)``."""
        of = f" of {self.total}" if self.total else ""
        return f"chunk {self.number}{of} in {self.file} (byte {self.offset}: {self.reason})"


def _identity(fh: BinaryIO) -> tuple[str, int, int]:
    st = os.fstat(fh.fileno())
    return (f"{st.st_dev}:{st.st_ino}", st.st_size, st.st_mtime_ns)


def max_chunk_bytes() -> int:
    """The largest decompressed chunk any reader accepts (``ARNNEDVSC_BAG_MAX_CHUNK_MIB``)."""
    raw = os.environ.get(CEILING_ENV, "")
    try:
        mib = float(raw) if raw else DEFAULT_MAX_CHUNK_MIB
    except ValueError:
        mib = DEFAULT_MAX_CHUNK_MIB
    return int(max(mib, 1.0) * (1 << 20))


def check_declared(size: int, compressed: int, compression: str) -> None:
    """ChunkError unless a chunk may decompress to ``size`` bytes (before any work on it).

    At most :func:`max_chunk_bytes`, and, when compressed, at most :data:`MAX_RATIO` times its
    compressed length (plus :data:`RATIO_SLACK`): what real bags show is ~8:1.
    """
    ceiling = max_chunk_bytes()
    if size > ceiling:
        raise ChunkError(f"declares {size} bytes decompressed, over the {ceiling >> 20} MiB "
                         f"limit per chunk (raise it with {CEILING_ENV}=MIB)")
    if compression and size > MAX_RATIO * compressed + RATIO_SLACK:
        raise ChunkError(f"declares {size} bytes from {compressed} compressed, over "
                         f"{MAX_RATIO}:1")


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    """``data`` decompressed to at most ``size`` bytes (one more would be an error)."""
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        # not decompress(max_output_size=): it trusts a frame's own content size instead
        with zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True) as rd:
            parts, got = [], 0
            while got <= size:
                part = rd.read(size + 1 - got)
                if not part:
                    break
                parts.append(part)
                got += len(part)
        if got > size:
            raise ChunkError(f"zstd data inflates past its declared {size} bytes")
        return b"".join(parts)
    if compression == "lz4":
        import lz4.frame

        out = lz4.frame.LZ4FrameDecompressor()
        # one byte over the declared size proves a lie without inflating the rest
        data = out.decompress(data, max_length=size + 1)
        if len(data) > size:
            raise ChunkError(f"lz4 data inflates past its declared {size} bytes")
        return data
    raise ChunkError(f"unknown compression {compression[:_MAX_COMPRESSION_NAME]!r}")


def parse_chunk(raw: bytes, verified: bool = False) -> bytes:
    """The decompressed records of one chunk record ``raw`` (opcode included), checked.

    ``verified``: the CRC was checked before (skip recomputing it).
    """
    if len(raw) < _CHUNK_FIXED or raw[0] != CHUNK:
        raise ChunkError("no chunk record at this offset")
    (length,) = struct.unpack_from("<Q", raw, 1)
    if length != len(raw) - 9:
        raise ChunkError(f"record length {length} does not match the index ({len(raw) - 9})")
    size, crc, name_len = struct.unpack_from("<QII", raw, 1 + 8 + 8 + 8)
    if name_len > _MAX_COMPRESSION_NAME or _CHUNK_FIXED + name_len + 8 > len(raw):
        raise ChunkError("malformed chunk header")
    try:
        compression = raw[_CHUNK_FIXED:_CHUNK_FIXED + name_len].decode("ascii")
    except UnicodeDecodeError:
        raise ChunkError("malformed compression name") from None
    pos = _CHUNK_FIXED + name_len
    (records_len,) = struct.unpack_from("<Q", raw, pos)
    if pos + 8 + records_len != len(raw):
        raise ChunkError("chunk data length does not match the record")
    check_declared(size, records_len, compression)
    try:
        data = _decompress(compression, raw[pos + 8:], size)
    except ChunkError:
        raise
    except Exception as exc:  # zstd/lz4 raise their own types for corrupt frames
        raise ChunkError(f"{compression} data does not decompress ({exc})") from None
    if len(data) != size:
        raise ChunkError(f"decompresses to {len(data)} bytes, not {size}")
    if not verified and crc != 0 and zlib.crc32(data) != crc:
        raise ChunkError("CRC mismatch")
    return data


def read_chunk(fh: BinaryIO, offset: int, length: int) -> bytes:
    """The checked, decompressed records of the chunk record at ``offset`` (``length`` bytes)."""
    key = (*_identity(fh), offset)
    if offset < 0 or length < 0 or offset + length > key[1]:
        raise ChunkError(f"chunk of {length} bytes at byte {offset} runs past the end of the "
                         f"file ({key[1]} bytes)")
    fh.seek(offset)
    raw = fh.read(length)
    if len(raw) != length:
        raise ChunkError("chunk runs past the end of the file")
    data = parse_chunk(raw, verified=key in _VERIFIED)
    _VERIFIED.add(key)
    return data


def message_index(fh: BinaryIO, offset: int, channel_id: int, end: int) -> np.ndarray:
    """(log_time, offset) pairs of one message index record, as a (n, 2) uint64 array.

    ChunkError when the record is not a message index of ``channel_id`` or runs past
    ``end`` (the end of the chunk's index block).
    """
    end = min(end, os.fstat(fh.fileno()).st_size)  # a lying index ends at the file's end
    fh.seek(offset)
    head = fh.read(1 + 8 + 2 + 4)
    if len(head) < 15 or head[0] != MESSAGE_INDEX:
        raise ChunkError("no message index record at its offset")
    length, cid, count_bytes = struct.unpack_from("<QHI", head, 1)
    if cid != channel_id or count_bytes % 16 or offset + 15 + count_bytes > end \
            or length != 2 + 4 + count_bytes:
        raise ChunkError("malformed message index")
    data = fh.read(count_bytes)
    if len(data) != count_bytes:
        raise ChunkError("message index runs past the end of the file")
    return np.frombuffer(data, dtype="<u8").reshape(-1, 2)


def walk_messages(records: bytes) -> list[tuple[int, int, int, int]]:
    """(channel id, log time, data start, data length) of every message record in a chunk.

    The slow but index-free way, for a chunk whose message index does not fit its data.
    """
    out: list[tuple[int, int, int, int]] = []
    pos, end = 0, len(records)
    while pos + 9 <= end:
        opcode = records[pos]
        (length,) = struct.unpack_from("<Q", records, pos + 1)
        body = pos + 9
        if body + length > end:
            raise ChunkError("a record runs past the end of the chunk")
        if opcode == MESSAGE:
            if length < 2 + 4 + 8 + 8:
                raise ChunkError("malformed message record")
            cid, _seq, log_time = struct.unpack_from("<HIQ", records, body)
            out.append((cid, log_time, body + 22, length - 22))
        pos = body + length
    return out


def check_summary_crc(fh: BinaryIO, size: int) -> None:
    """BagError unless the footer's summary CRC matches (0 = not computed: nothing to check)."""
    if size < len(MAGIC) * 2 + _FOOTER_RECORD:
        raise BagError("too short for an MCAP file with a footer")
    fh.seek(size - len(MAGIC) - _FOOTER_RECORD)
    footer = fh.read(_FOOTER_RECORD)
    opcode, length, summary_start, _offsets, crc = struct.unpack("<BQQQI", footer)
    if opcode != FOOTER or length != _FOOTER_BODY:
        raise BagError("malformed footer")
    if crc == 0 or summary_start == 0:
        return
    footer_at = size - len(MAGIC) - _FOOTER_RECORD
    if not len(MAGIC) <= summary_start <= footer_at:
        raise BagError("the footer points outside the file")
    fh.seek(summary_start)
    summary = fh.read(footer_at - summary_start)
    actual = zlib.crc32(footer[:1 + 8 + 8 + 8], zlib.crc32(summary))
    if actual != crc:
        raise BagError("summary CRC mismatch")


def check_summary(fh: BinaryIO, size: int, summary: Summary | None) -> None:
    """BagError unless the summary's indexes fit the file: every chunk and message index
    inside it, every chunk's declared size within bounds (:func:`check_declared`), and no
    channel id defined twice (the mcap reader would keep one silently and read the other
    topic's messages as it)."""
    if summary is None:
        return
    for ci in summary.chunk_indexes:
        if ci.chunk_start_offset + ci.chunk_length + ci.message_index_length > size or \
                any(off + 15 > size for off in ci.message_index_offsets.values()):
            raise BagError(f"the chunk index at byte {ci.chunk_start_offset} points past the "
                           f"end of the file ({size} bytes)")
        try:
            check_declared(ci.uncompressed_size, ci.compressed_size, ci.compression)
        except ChunkError as exc:
            raise BagError(f"the chunk at byte {ci.chunk_start_offset} {exc}") from None
    seen: dict[int, bytes] = {}
    for body in _summary_records(fh, size, CHANNEL):
        (cid,) = struct.unpack_from("<H", body)
        if seen.setdefault(cid, body) != body:
            raise BagError(f"channel id {cid} is defined twice, with different topics or "
                           "schemas; the messages cannot be told apart")


def _summary_records(fh: BinaryIO, size: int, opcode: int) -> Iterator[bytes]:
    """Bodies of the summary section's records of ``opcode`` (lengths checked first)."""
    fh.seek(size - len(MAGIC) - _FOOTER_RECORD)
    _op, _len, start, _offsets, _crc = struct.unpack("<BQQQI", fh.read(_FOOTER_RECORD))
    end = size - len(MAGIC) - _FOOTER_RECORD
    if start == 0 or not len(MAGIC) <= start <= end:
        return
    pos = start
    while pos + 9 <= end:
        fh.seek(pos)
        op, length = struct.unpack("<BQ", fh.read(9))
        if pos + 9 + length > end:
            raise BagError(f"a summary record at byte {pos} claims {length} bytes, past the "
                           "footer")
        if op == opcode:
            body = fh.read(length)
            if len(body) >= 2:
                yield body
        pos += 9 + length


def verify_chunks(fh: BinaryIO, summary: Summary) -> list[DamagedChunk]:
    """Check every chunk the summary indexes; the damaged ones with their message counts."""
    indexes = sorted(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset)
    name = Path(str(getattr(fh, "name", "?"))).name
    out: list[DamagedChunk] = []
    for number, ci in enumerate(indexes, start=1):
        try:
            read_chunk(fh, ci.chunk_start_offset, ci.chunk_length)
        except ChunkError as exc:
            end = ci.chunk_start_offset + ci.chunk_length + ci.message_index_length
            counts: dict[int, int | None] = {}
            for cid, off in ci.message_index_offsets.items():
                try:
                    counts[cid] = len(message_index(fh, off, cid, end))
                except ChunkError:
                    counts[cid] = None
            out.append(DamagedChunk(name, number, len(indexes), ci.chunk_start_offset,
                                    str(exc), counts))
    return out


def first_damage(fh: BinaryIO, summary: Summary | None, ids: set[int] | None = None
                 ) -> str | None:
    """Where and why the first unusable chunk is (None: all sound), before a library reads
    them unbounded (rosbags' and mcap's readers inflate a chunk with no size limit).

    ``ids``: only the chunks that hold these channels (all when None). A file whose summary
    indexes no chunks is walked record by record, every length checked against its size.
    """
    name = Path(str(getattr(fh, "name", "?"))).name
    if summary is not None and summary.chunk_indexes:
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            if ids is not None and ci.message_index_offsets and \
                    not ids & set(ci.message_index_offsets):
                continue
            try:
                read_chunk(fh, ci.chunk_start_offset, ci.chunk_length)
            except ChunkError as exc:
                return f"chunk at byte {ci.chunk_start_offset} of {name}: {exc}"
        return None
    size = os.fstat(fh.fileno()).st_size
    pos = len(MAGIC)
    while pos + 9 <= size:
        fh.seek(pos)
        opcode, length = struct.unpack("<BQ", fh.read(9))
        if pos + 9 + length > size:
            return f"record at byte {pos} of {name} claims {length} bytes, past the end"
        if opcode in (FOOTER, _DATA_END):
            break
        if opcode == CHUNK:
            try:
                read_chunk(fh, pos, 9 + length)
            except ChunkError as exc:
                return f"chunk at byte {pos} of {name}: {exc}"
        pos += 9 + length
    return None


def describe_counts(chunk: DamagedChunk, topics: dict[int, str]) -> str:
    """``400 /wheel_states, 400 /odom`` (``?`` where the message index is damaged too)."""
    if not chunk.messages:
        return "an unknown number of messages"
    return ", ".join(f"{'?' if n is None else n} {topics.get(cid, f'channel {cid}')}"
                     for cid, n in sorted(chunk.messages.items()))


__all__ = ["ChunkError", "DamagedChunk", "check_declared", "check_summary", "check_summary_crc",
           "describe_counts", "first_damage", "max_chunk_bytes", "message_index", "parse_chunk",
           "read_chunk", "verify_chunks", "walk_messages"]
