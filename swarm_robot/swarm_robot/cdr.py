"""Serialized messages of one type, many at a time: the CDR codec of the swarm's topics.

A per-robot process sends and receives hundreds of small messages a tick, a batch process a
few large ones; turning them into Python message objects (rclpy's conversion) cost more than
the rules' share. This module reads and writes the bytes that rclpy hands over with
`raw=True` subscriptions and takes in `publish(bytes)`: plain CDR, little endian
(encapsulation header 00 01 00 00), each primitive aligned to its size (at most 8) from the
end of the header, a sequence or string as a uint32 count followed by its elements. It walks
a message type's fields once for a whole batch and moves every field's bytes in one numba
call, so its cost per message is a few microseconds; one message alone (a batch topic's,
hundreds of kB) is read from and written into its bytes directly, one numpy copy per field
(`decode_one`, `encode_one`). Sequences of messages of fixed fields of one type
(geometry_msgs/Point) are sequences of their values; a message made of one sequence of
messages (a MarkerArray) is written item by item (`encode_sequence`).
tests/test_cdr.py checks it against rclpy's own serialization.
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
_SEQUENCE = re.compile(r"^sequence<([\w/]+)>$")


@dataclass(frozen=True)
class Leaf:
    """One primitive field of a message type, nested fields flattened to a dotted path:
    `count` values (1, or N for a fixed array) or, if `sequence`, a counted run of elements
    of `count` values each (more than 1 for a sequence of messages of fixed fields of one
    type, such as geometry_msgs/Point); dtype None is a string."""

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
        elif sequence and (element := _uniform(_message_type(sequence[1]))):
            out.append(Leaf(name, element.dtype, element.count, sequence=True))
        elif "/" in kind and "<" not in kind and "[" not in kind:
            out.extend(
                Leaf(f"{name}.{leaf.path}", leaf.dtype, leaf.count, leaf.sequence)
                for leaf in leaves(_message_type(kind))
            )
        else:
            raise TypeError(f"{msg_type.__name__}.{name}: {kind} not supported")
    return tuple(out)


def _message_type(name: str) -> type:
    package, type_name = name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), type_name)


def _uniform(msg_type: type) -> Leaf | None:
    """A message type of fixed fields of one primitive type as one Leaf of all its values."""
    found = leaves(msg_type)
    if any(leaf.sequence or leaf.dtype != found[0].dtype for leaf in found):
        return None
    return Leaf("", found[0].dtype, sum(leaf.count for leaf in found))


FIXED, SEQUENCE = 0, 1


@cache
def _columns(msg_type: type) -> dict[str, int]:
    """The index of each leaf in `leaves`, by path."""
    return {leaf.path: j for j, leaf in enumerate(leaves(msg_type))}


@cache
def _table(msg_type: type) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kind, value size in bytes, count) of each leaf, for the kernels."""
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
def _bytes(kind: int, size: int, count: int, n: int) -> int:
    """Bytes of n values of a fixed leaf, or n elements of a sequence leaf."""
    return n * size * (count if kind == SEQUENCE else 1)


@njit(cache=True)
def _walk(
    buf: np.ndarray,
    base: np.ndarray,
    room: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    count: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each leaf's values start in each message (bytes from base[i]), how many values
    (fixed) or elements (sequence) there are, and whether the message held together (a bad
    one gets no values)."""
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
            offset += _bytes(kind[j], size[j], count[j], n[i, j])
            if offset > room[i]:
                ok[i] = False
                break
        if not ok[i]:
            at[i, :] = 0
            for j in range(k):
                n[i, j] = count[j] if kind[j] == FIXED else 0
    return at, n, ok


@njit(cache=True)
def _copy(to: np.ndarray, source: np.ndarray) -> None:
    """to[:] = source, as a loop (numba's slice assignment is ~15 times slower)."""
    for q in range(to.size):
        to[q] = source[q]


@njit(cache=True)
def _chunks(nbytes: np.ndarray) -> np.ndarray:
    """Where each leaf's bytes (nbytes (M, K), all messages one after the other) start in one
    buffer, each run 8-aligned, and the buffer's size (entry K)."""
    m, k = nbytes.shape
    start = np.zeros(k + 1, np.int64)
    for j in range(k):
        run = 0
        for i in range(m):
            run += nbytes[i, j]
        start[j + 1] = start[j] + (run + 7) // 8 * 8
    return start


@njit(cache=True)
def _gather(
    buf: np.ndarray, base: np.ndarray, at: np.ndarray, nbytes: np.ndarray, ok: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each leaf's bytes (nbytes[i, j] from base[i] + at[i, j]) of every message one after
    the other, in one buffer (zeros for a bad message), and where each leaf's run starts."""
    start = _chunks(nbytes)
    out = np.zeros(start[-1], np.uint8)
    for j in range(nbytes.shape[1]):
        w = start[j]
        for i in range(base.size):
            b, c = base[i] + at[i, j], nbytes[i, j]
            if ok[i]:
                _copy(out[w : w + c], buf[b : b + c])
            w += c
    return out, start


@njit(cache=True)
def _layout(
    buf: np.ndarray,
    base: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    count: np.ndarray,
    n: np.ndarray,
    origin: int,
    write: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Where each leaf's values go in each message (offsets in the payload, where the
    message starts at `origin`: 0, or where it sits inside another) when it holds n[i, j]
    elements of sequence leaf j, and where each message ends; with `write`, also each
    sequence's uint32 count into buf (payload offset 0 of message i at buf[base[i]])."""
    m, k = n.shape
    at = np.zeros((m, k), np.int64)
    end = np.zeros(m, np.int64)
    for i in range(m):
        offset = origin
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
            offset += _bytes(kind[j], size[j], count[j], n[i, j])
        end[i] = offset
    return at, end


@njit(cache=True)
def _scatter(
    buf: np.ndarray, base: np.ndarray, at: np.ndarray, nbytes: np.ndarray, data: np.ndarray
) -> None:
    """buf[base[i] + at[i, j] ...] = the next nbytes[i, j] bytes of leaf j's run in data
    (laid out as _gather's output), for every message and leaf."""
    start = _chunks(nbytes)
    for j in range(nbytes.shape[1]):
        r = start[j]
        for i in range(base.size):
            b, c = base[i] + at[i, j], nbytes[i, j]
            _copy(buf[b : b + c], data[r : r + c])
            r += c


def _nbytes(n: np.ndarray, kind: np.ndarray, size: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Bytes of each leaf given n (..., K) values (fixed) or elements (sequence): `_bytes`
    for whole arrays."""
    return n * size * np.where(kind == SEQUENCE, count, 1)


@dataclass
class Decoded:
    """Fields of M messages: a fixed field (M, count) (count 1 squeezed to (M,)), a sequence
    concatenated over the messages with its lengths (M,) in `lengths`, a string as a sequence
    of its UTF-8 bytes and terminating NUL; `ok` (M,) is false for messages that are
    truncated, not little-endian CDR, or whose counts run past their end (their fixed values
    are zeros and their sequences empty)."""

    fields: dict[str, np.ndarray]
    lengths: dict[str, np.ndarray]
    ok: np.ndarray


def decode(msg_type: type, raws: list[bytes]) -> Decoded:
    """The fields of serialized messages of `msg_type`."""
    sizes = np.array([len(r) for r in raws], np.int64)
    buf = np.frombuffer(b"".join(raws), np.uint8)
    base = np.cumsum(sizes) - sizes + len(HEADER)
    room = np.maximum(sizes - len(HEADER), 0)
    kind, size, count = _table(msg_type)
    at, n, ok = _walk(buf, base, room, kind, size, count)
    ok &= np.array([raw[: len(HEADER)] == HEADER for raw in raws], bool)
    n[~ok] = np.where(kind == FIXED, count, 0)
    nbytes = _nbytes(n, kind, size, count)
    out, start = _gather(buf, base, at, nbytes, ok)
    end = start[:-1] + nbytes.sum(axis=0)
    fields, lengths = {}, {}
    for j, leaf in enumerate(leaves(msg_type)):
        values = out[start[j] : end[j]].view(leaf.dtype or np.uint8)
        if leaf.sequence:
            fields[leaf.path], lengths[leaf.path] = values, n[:, j]
        else:
            fields[leaf.path] = values if leaf.count == 1 else values.reshape(-1, leaf.count)
    return Decoded(fields, lengths, ok)


def decode_one(msg_type: type, raw: bytes) -> dict[str, np.ndarray] | None:
    """The fields of one serialized message, as `decode` gives those of [raw] (M = 1), each
    copied once straight from `raw`; None if it is truncated or not little-endian CDR (a
    batch message of hundreds of kB: no join, no byte loop)."""
    if raw[: len(HEADER)] != HEADER:
        return None
    buf = np.frombuffer(raw, np.uint8)
    kind, size, count = _table(msg_type)
    room = np.array([len(raw) - len(HEADER)])
    at, n, ok = _walk(buf, np.array([len(HEADER)]), room, kind, size, count)
    if not ok[0]:
        return None
    fields = {}
    nbytes = _nbytes(n[0], kind, size, count)
    for leaf, offset, length in zip(leaves(msg_type), at[0].tolist(), nbytes.tolist(), strict=True):
        start = len(HEADER) + offset
        field = buf[start : start + length].view(leaf.dtype or np.uint8).copy()
        fields[leaf.path] = field if leaf.sequence or leaf.count == 1 else field.reshape(1, -1)
    return fields


def encode(msg_type: type, m: int, fields: dict[str, object], lengths: dict) -> list[bytes]:
    """M serialized messages of `msg_type`: a fixed field from fields[path], (M,) or
    (M, count), or a scalar for all; a sequence from its values concatenated over the
    messages and `lengths[path]` (M,) elements; a string from a str for all, or as `decode`
    gives it; absent fields empty or zero, paths that are no field ignored."""
    buf, starts, sizes = _encoded(msg_type, m, fields, lengths, None)
    out = buf.tobytes()
    return [out[a:b] for a, b in zip(starts.tolist(), (starts + sizes).tolist(), strict=True)]


def encode_one(msg_type: type, fields: dict[str, object], origin: int | None = None) -> bytes:
    """One serialized message of `msg_type` (fields as for `encode`, each sequence as long as
    its values); with `origin`, only its bytes as they sit inside another message from
    payload offset `origin` on."""
    found = leaves(msg_type)
    lengths = {
        leaf.path: [np.size(fields[leaf.path]) // leaf.count]
        for leaf in found
        if leaf.sequence and not isinstance(fields.get(leaf.path, ""), str)
    }
    return _encoded(msg_type, 1, fields, lengths, origin)[0].tobytes()


def encode_sequence(item_type: type, items: list[dict[str, object]]) -> bytes:
    """A serialized message whose one field is a sequence of `item_type` messages (such as a
    visualization_msgs/MarkerArray), item k from the fields items[k] (as for `encode_one`)."""
    body = struct.pack("<I", len(items))
    for fields in items:
        body += encode_one(item_type, fields, len(body))
    return HEADER + body + bytes(-len(body) % 4)


def _encoded(
    msg_type: type, m: int, fields: dict[str, object], lengths: dict, origin: int | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bytes, start and size of each message in them) of `encode`, or with `origin` of
    `encode_one`."""
    found, column = leaves(msg_type), _columns(msg_type)
    kind, size, count = _table(msg_type)
    n = np.zeros((m, len(found)), np.int64)
    n[:, [j for j, leaf in enumerate(found) if leaf.dtype is None]] = 1  # "" is its NUL
    values = {}
    for path, value in fields.items():
        j = column.get(path)
        if j is None:
            continue
        if isinstance(value, str):
            text = value.encode() + b"\0"
            value, n[:, j] = np.tile(np.frombuffer(text, np.uint8), m), len(text)
        elif found[j].sequence:
            n[:, j] = lengths.get(path, 0)
        values[j] = np.asarray(value)
    none = np.zeros(0, np.int64)
    _, end = _layout(np.zeros(0, np.uint8), none, kind, size, count, n, origin or 0, False)
    sizes = end - origin if origin is not None else (end + 3) // 4 * 4 + len(HEADER)
    starts = np.cumsum(sizes) - sizes
    buf = np.zeros(int(sizes.sum()), np.uint8)
    if origin is None:
        header = np.frombuffer(HEADER, np.uint8)
        buf[(starts[:, None] + np.arange(len(HEADER))).ravel()] = np.tile(header, m)
    base = starts + len(HEADER) if origin is None else starts - origin
    at, _ = _layout(buf, base, kind, size, count, n, origin or 0, True)
    nbytes = _nbytes(n, kind, size, count)
    if m == 1:  # straight into place: one numpy copy per field
        for j, value in values.items():
            first = int(base[0] + at[0, j])
            run = buf[first : first + int(nbytes[0, j])]
            run.view(found[j].dtype or np.uint8)[:] = value.reshape(-1)
        return buf, starts, sizes
    start = _chunks(nbytes)
    stop = (start[:-1] + nbytes.sum(axis=0)).tolist()
    data, start = np.zeros(start[-1], np.uint8), start.tolist()
    for j, value in values.items():
        leaf = found[j]
        target = data[start[j] : stop[j]].view(leaf.dtype or np.uint8)
        if leaf.sequence:
            target[:] = value.reshape(-1)
        elif leaf.count == 1:
            target[:] = value
        else:
            target.reshape(m, leaf.count)[:] = value.reshape(-1, leaf.count)
    _scatter(buf, base, at, nbytes, data)
    return buf, starts, sizes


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
                offset += count * size * leaf.count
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
