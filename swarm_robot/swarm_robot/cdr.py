"""Serialized messages of one type, many at a time: the CDR codec of the per-robot topics.

A per-robot process sends and receives hundreds of small messages a tick; turning each into
a Python message object (rclpy's conversion) cost 90-170 us, more than the rules' share. This
module reads and writes the bytes that rclpy hands over with `raw=True` subscriptions and
takes in `publish(bytes)`: plain CDR, little endian (encapsulation header 00 01 00 00), each
primitive aligned to its size (at most 8) from the end of the header, a sequence or string
as a uint32 count followed by its elements. It walks a message type's fields once for a
whole batch, with one numpy gather per field over all messages, so its cost per message is
a few microseconds. tests/test_cdr.py checks it against rclpy's own serialization.
"""

from __future__ import annotations

import importlib
import re
import struct
from dataclasses import dataclass
from functools import cache

import numpy as np
from numba import njit

HEADER = b"\x00\x01\x00\x00"
"""Encapsulation: CDR, little endian."""

_PRIMITIVES = {
    "boolean": np.dtype(np.bool_),
    "octet": np.dtype(np.uint8),
    "uint8": np.dtype(np.uint8),
    "int8": np.dtype(np.int8),
    "int16": np.dtype("<i2"),
    "uint16": np.dtype("<u2"),
    "int32": np.dtype("<i4"),
    "uint32": np.dtype("<u4"),
    "int64": np.dtype("<i8"),
    "uint64": np.dtype("<u8"),
    "float": np.dtype("<f4"),
    "double": np.dtype("<f8"),
}
_ARRAY = re.compile(r"^(\w+)\[(\d+)\]$")
_SEQUENCE = re.compile(r"^sequence<(\w+)>$")


@dataclass(frozen=True)
class Leaf:
    """One primitive field of a message type, nested fields flattened to a dotted path:
    `count` values (1, or N for a fixed array) or, if `sequence`, a counted run of them;
    dtype None is a string."""

    path: str
    dtype: np.dtype | None
    count: int = 1
    sequence: bool = False


@cache
def leaves(msg_type: type) -> tuple[Leaf, ...]:
    """The primitive fields of a message type in wire order."""
    out: list[Leaf] = []
    for name, kind in msg_type.get_fields_and_field_types().items():
        if kind in _PRIMITIVES:
            out.append(Leaf(name, _PRIMITIVES[kind]))
        elif kind == "string":
            out.append(Leaf(name, None, sequence=True))
        elif (array := _ARRAY.match(kind)) and array[1] in _PRIMITIVES:
            out.append(Leaf(name, _PRIMITIVES[array[1]], int(array[2])))
        elif (sequence := _SEQUENCE.match(kind)) and sequence[1] in _PRIMITIVES:
            out.append(Leaf(name, _PRIMITIVES[sequence[1]], sequence=True))
        elif "/" in kind and "<" not in kind and "[" not in kind:
            package, type_name = kind.split("/")
            nested = getattr(importlib.import_module(f"{package}.msg"), type_name)
            out.extend(
                Leaf(f"{name}.{leaf.path}", leaf.dtype, leaf.count, leaf.sequence)
                for leaf in leaves(nested)
            )
        else:
            raise TypeError(f"{msg_type.__name__}.{name}: {kind} not supported")
    return tuple(out)


FIXED, SEQUENCE = 0, 1


def _table(msg_type: type) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kind, element size in bytes, count) of each leaf, for the kernels."""
    found = leaves(msg_type)
    kind = np.array([SEQUENCE if leaf.sequence else FIXED for leaf in found], np.int64)
    size = np.array([1 if leaf.dtype is None else leaf.dtype.itemsize for leaf in found])
    count = np.array([leaf.count for leaf in found], np.int64)
    return kind, size.astype(np.int64), count


@njit(cache=True)
def _align(offset: int, size: int) -> int:
    size = min(size, 8)
    return (offset + size - 1) // size * size


@njit(cache=True)
def _walk(
    buf: np.ndarray,
    base: np.ndarray,
    room: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    count: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each leaf's values start in each message (bytes from base[i]), how many there
    are, and whether the message held together (a bad one gets no values)."""
    m, k = base.size, kind.size
    at = np.zeros((m, k), np.int64)
    n = np.zeros((m, k), np.int64)
    ok = np.ones(m, np.bool_)
    for i in range(m):
        offset = 0
        for j in range(k):
            if kind[j] == FIXED:
                offset = _align(offset, size[j])
                at[i, j], n[i, j] = offset, count[j]
            else:
                offset = _align(offset, 4)
                if offset + 4 > room[i]:
                    ok[i] = False
                    break
                p = base[i] + offset
                c = np.int64(buf[p]) | np.int64(buf[p + 1]) << 8
                c |= np.int64(buf[p + 2]) << 16 | np.int64(buf[p + 3]) << 24
                offset += 4
                if c > 0:
                    offset = _align(offset, size[j])
                at[i, j], n[i, j] = offset, c
            offset += n[i, j] * size[j]
            if offset > room[i]:
                ok[i] = False
                break
        if not ok[i]:
            at[i, :] = 0
            for j in range(k):
                n[i, j] = count[j] if kind[j] == FIXED else 0
    return at, n, ok


@njit(cache=True)
def _gather(
    buf: np.ndarray, base: np.ndarray, at: np.ndarray, nbytes: np.ndarray, ok: np.ndarray
) -> np.ndarray:
    """The bytes nbytes[i] from base[i] + at[i] of every message one after the other (zeros
    for a bad message)."""
    out = np.zeros(nbytes.sum(), np.uint8)
    w = 0
    for i in range(base.size):
        if ok[i]:
            out[w : w + nbytes[i]] = buf[base[i] + at[i] : base[i] + at[i] + nbytes[i]]
        w += nbytes[i]
    return out


@njit(cache=True)
def _layout(
    buf: np.ndarray,
    base: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    count: np.ndarray,
    n: np.ndarray,
    write: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Where each leaf's values go in each message (bytes after the header) when it holds
    n[i, j] values of sequence leaf j, and each message's size in bytes with its header;
    with `write`, also each sequence's uint32 count into buf."""
    m, k = n.shape
    at = np.zeros((m, k), np.int64)
    sizes = np.zeros(m, np.int64)
    for i in range(m):
        offset = 0
        for j in range(k):
            if kind[j] == FIXED:
                offset = _align(offset, size[j])
                n[i, j] = count[j]
            else:
                offset = _align(offset, 4)
                if write:
                    for b in range(4):
                        buf[base[i] + offset + b] = (n[i, j] >> (8 * b)) & 0xFF
                offset += 4
                if n[i, j] > 0:
                    offset = _align(offset, size[j])
            at[i, j] = offset
            offset += n[i, j] * size[j]
        sizes[i] = _align(offset, 4) + 4
    return at, sizes


@njit(cache=True)
def _scatter(
    buf: np.ndarray, base: np.ndarray, at: np.ndarray, nbytes: np.ndarray, data: np.ndarray
) -> None:
    """buf[base[i] + at[i] ...] = the next nbytes[i] bytes of data, for every message."""
    r = 0
    for i in range(base.size):
        buf[base[i] + at[i] : base[i] + at[i] + nbytes[i]] = data[r : r + nbytes[i]]
        r += nbytes[i]


@dataclass
class Decoded:
    """Fields of M messages: a fixed field (M, count) (count 1 squeezed to (M,)), a sequence
    concatenated over the messages with its lengths (M,) in `lengths`; `ok` (M,) is false for
    messages that are truncated, not little-endian CDR, or whose counts run past their end
    (their fixed values are zeros and their sequences empty)."""

    fields: dict[str, np.ndarray]
    lengths: dict[str, np.ndarray]
    ok: np.ndarray


def decode(msg_type: type, raws: list[bytes]) -> Decoded:
    """The fields of serialized messages of `msg_type` (strings are skipped)."""
    sizes = np.array([len(r) for r in raws], np.int64)
    buf = np.frombuffer(b"".join(raws), np.uint8)
    base = np.cumsum(sizes) - sizes + len(HEADER)
    room = np.maximum(sizes - len(HEADER), 0)
    kind, size, count = _table(msg_type)
    at, n, ok = _walk(buf, base, room, kind, size, count)
    ok &= np.array([raw[: len(HEADER)] == HEADER for raw in raws], bool)
    n[~ok] = np.where(kind == FIXED, count, 0)
    fields, lengths = {}, {}
    for j, leaf in enumerate(leaves(msg_type)):
        if leaf.dtype is None:
            continue
        start = np.ascontiguousarray(at[:, j])
        values = _gather(buf, base, start, n[:, j] * size[j], ok).view(leaf.dtype)
        if leaf.sequence:
            fields[leaf.path], lengths[leaf.path] = values, np.where(ok, n[:, j], 0)
        else:
            fields[leaf.path] = values if leaf.count == 1 else values.reshape(-1, leaf.count)
    return Decoded(fields, lengths, ok)


def encode(msg_type: type, m: int, fields: dict[str, np.ndarray], lengths: dict) -> list[bytes]:
    """M serialized messages of `msg_type`: a fixed field from fields[path], (M,) or
    (M, count), or a scalar for all; a sequence from its values concatenated over the
    messages and `lengths[path]` (M,); strings and absent fields empty or zero."""
    found = leaves(msg_type)
    kind, size, count = _table(msg_type)
    n = np.zeros((m, len(found)), np.int64)
    for j, leaf in enumerate(found):
        if leaf.sequence:
            n[:, j] = 1 if leaf.dtype is None else lengths.get(leaf.path, 0)
    none = np.zeros(0, np.int64)
    _, sizes = _layout(np.zeros(0, np.uint8), none, kind, size, count, n, False)
    starts = np.cumsum(sizes) - sizes
    buf = np.zeros(int(sizes.sum()), np.uint8)
    header = np.frombuffer(HEADER, np.uint8)
    buf[(starts[:, None] + np.arange(len(HEADER))).ravel()] = np.tile(header, m)
    base = starts + len(HEADER)
    at, _ = _layout(buf, base, kind, size, count, n, True)
    for j, leaf in enumerate(found):
        if leaf.dtype is None or leaf.path not in fields:
            continue
        values = fields[leaf.path]
        if not leaf.sequence:
            values = np.broadcast_to(values, (m, leaf.count) if leaf.count > 1 else (m,))
        data = np.array(values, leaf.dtype).reshape(-1).view(np.uint8)
        _scatter(buf, base, np.ascontiguousarray(at[:, j]), n[:, j] * size[j], data)
    out = buf.tobytes()
    return [out[a:b] for a, b in zip(starts.tolist(), (starts + sizes).tolist(), strict=True)]


def peek(msg_type: type, raw: bytes, paths: tuple[str, ...]) -> tuple:
    """The values of the fixed fields `paths` of one serialized message, read up to the last
    of them (fast when they come before the long sequences); ValueError if it is truncated
    or not little-endian CDR."""
    if raw[: len(HEADER)] != HEADER:
        raise ValueError("not little-endian CDR")
    found: dict[str, object] = {}
    offset = 0
    try:
        for leaf in leaves(msg_type):
            if len(found) == len(paths):
                break
            if leaf.sequence:
                offset = -(-offset // 4) * 4
                (count,) = _UINT32.unpack_from(raw, len(HEADER) + offset)
                size = 1 if leaf.dtype is None else leaf.dtype.itemsize
                offset += 4
                if count:
                    offset = -(-offset // min(size, 8)) * min(size, 8)
                offset += count * size
            else:
                step = min(leaf.dtype.itemsize, 8)
                offset = -(-offset // step) * step
                if leaf.path in paths:
                    (found[leaf.path],) = _struct(leaf.dtype).unpack_from(raw, len(HEADER) + offset)
                offset += leaf.count * leaf.dtype.itemsize
    except struct.error as error:
        raise ValueError(f"truncated: {error}") from error
    return tuple(found[path] for path in paths)


_UINT32 = struct.Struct("<I")


@cache
def _struct(dtype: np.dtype) -> struct.Struct:
    """The struct format of one little-endian value of a numpy dtype."""
    if dtype.kind == "b":
        return struct.Struct("<?")
    codes = {"u": "BHIQ", "i": "bhiq", "f": "  fd"}[dtype.kind]
    return struct.Struct("<" + codes[dtype.itemsize.bit_length() - 1])
