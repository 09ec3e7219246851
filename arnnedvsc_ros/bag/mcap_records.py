"""The MCAP records a reindex keeps (schema, channel, message, metadata), parsed from their
raw bytes: one record outside a chunk, or every record inside a checked chunk.

The opcodes are those of the MCAP specification (CHUNK and MESSAGE_INDEX are in
:mod:`~arnnedvsc_ros.bag.chunks`).
"""

from __future__ import annotations

import struct
from io import BytesIO

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Message, Metadata, Schema

from arnnedvsc_ros.bag.chunks import ChunkError

SCHEMA, CHANNEL, MESSAGE, METADATA = 0x03, 0x04, 0x05, 0x0C
DATA_END, FOOTER = 0x0F, 0x02
KNOWN_OPCODES = set(range(0x01, 0x10))


def parse_record(opcode: int, body: bytes) -> object | None:
    """An MCAP record the rewrite keeps (schema, channel, message, metadata), else None."""
    stream = ReadDataStream(BytesIO(body))
    if opcode == SCHEMA:
        return Schema.read(stream)
    if opcode == CHANNEL:
        return Channel.read(stream)
    if opcode == MESSAGE:
        return Message.read(stream, len(body))
    if opcode == METADATA:
        return Metadata.read(stream)
    return None


def chunk_records(records: bytes) -> list[object]:
    """The kept records inside a checked chunk (ChunkError if they do not parse)."""
    out, pos = [], 0
    while pos + 9 <= len(records):
        opcode, length = struct.unpack_from("<BQ", records, pos)
        end = pos + 9 + length
        if end > len(records):
            raise ChunkError("a record runs past the end of the chunk")
        try:
            rec = parse_record(opcode, records[pos + 9:end])
        except Exception as exc:  # only reachable for a chunk without CRC
            raise ChunkError(f"a record does not parse ({type(exc).__name__})") from None
        if rec is not None:
            out.append(rec)
        pos = end
    return out
