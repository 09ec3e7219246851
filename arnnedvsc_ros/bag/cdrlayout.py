"""Where each field sits in one CDR message, so a whole topic can be decoded with numpy.

A ROS 2 message's byte layout depends only on its string lengths and sequence
counts. :func:`layout` walks one serialized message (little-endian XCDR1, what
every ROS 2 RMW sends) using the rosbags field definitions and returns the
offset of every numeric field plus the offsets of every length prefix. Messages
of the same size whose length prefixes are all identical therefore share the
layout, and :mod:`arnnedvsc_ros.bag.arrays` slices them all at once.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np
from rosbags.interfaces import Nodetype

from arnnedvsc_ros.bag import schema

_PRIMITIVES: dict[str, str] = {
    "bool": "u1", "byte": "u1", "char": "u1", "uint8": "u1", "int8": "i1",
    "uint16": "<u2", "int16": "<i2", "uint32": "<u4", "int32": "<i4",
    "uint64": "<u8", "int64": "<i8", "float32": "<f4", "float64": "<f8",
}
_HEADER = 4  # CDR encapsulation header; alignment counts from after it


class LayoutError(ValueError):
    """The message cannot be laid out (big-endian, truncated, unknown type, ...)."""


@dataclass(frozen=True)
class Slot:
    """A numeric field: ``count`` values of ``dtype`` at byte ``offset`` (count None: scalar)."""

    offset: int
    dtype: str
    count: int | None


@dataclass
class Layout:
    """The numeric fields (dotted paths) and length prefixes of one serialized message."""

    size: int
    slots: dict[str, Slot] = field(default_factory=dict)
    prefixes: list[int] = field(default_factory=list)


def _align(pos: int, n: int) -> int:
    rel = pos - _HEADER
    return pos + (-rel % n)


def layout(data: bytes | memoryview, msgtype: str) -> Layout:
    """Lay out one CDR message of ``msgtype``; raises LayoutError if it does not fit."""
    if len(data) < _HEADER or data[1] != 0x01:
        raise LayoutError("not little-endian CDR")
    out = Layout(size=len(data))
    try:
        end = _walk(bytes(data), _HEADER, msgtype, "", out)
    except (struct.error, KeyError, IndexError) as exc:
        raise LayoutError(f"{msgtype}: {exc}") from None
    if end > len(data):
        raise LayoutError(f"{msgtype}: message shorter than its fields")
    return out


def _u32(buf: bytes, pos: int, out: Layout) -> tuple[int, int]:
    pos = _align(pos, 4)
    out.prefixes.append(pos)
    (value,) = struct.unpack_from("<I", buf, pos)
    return value, pos + 4


def _walk(buf: bytes, pos: int, msgtype: str, prefix: str, out: Layout) -> int:
    _, fields = schema.typestore().fielddefs[msgtype]
    if not fields:  # empty messages carry one placeholder byte
        return pos + 1
    for name, (kind, detail) in fields:
        path = prefix + name
        if kind == Nodetype.BASE:
            pos = _base(buf, pos, detail[0], path, None, out)
        elif kind == Nodetype.NAME:
            pos = _walk(buf, pos, detail, path + ".", out)
        else:
            (subkind, subdetail), length = detail
            if kind == Nodetype.SEQUENCE:
                length, pos = _u32(buf, pos, out)
            if subkind == Nodetype.BASE:
                pos = _base(buf, pos, subdetail[0], path, length, out)
            else:
                for i in range(length):
                    pos = _walk(buf, pos, subdetail, f"{path}[{i}].", out)
    return pos


def _base(buf: bytes, pos: int, typename: str, path: str, count: int | None,
          out: Layout) -> int:
    if typename in ("string", "wstring"):
        unit = 1 if typename == "string" else 4
        for _ in range(1 if count is None else count):
            length, pos = _u32(buf, pos, out)
            pos += length * unit
        return pos
    dtype = _PRIMITIVES[typename]
    size = np.dtype(dtype).itemsize
    if count != 0:
        pos = _align(pos, size)
    out.slots[path] = Slot(pos, dtype, count)
    return pos + size * (1 if count is None else count)
