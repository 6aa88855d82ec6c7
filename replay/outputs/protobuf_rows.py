"""Protobuf messages for many rows at once: numpy columns in, one ``bytes`` per row out.

The replay writes some 300,000 messages per 90-minute pass; building a protobuf object per
message costs more than the whole filter. This encoder follows a message's descriptor (the
field numbers and types are read from it, never written here) and lays out every row's wire
bytes with array operations: scalars as fixed 8-byte or varint fields, strings and nested
messages as length-delimited fields, repeated messages as a sequence of optional elements.
Every field given is written, zero or not (a proto3 parser reads an explicit default as the
default), and a nested message or an element marked absent in a row is left out of that row.

Columns are keyed by field name; a nested message takes a dict of its own columns; a
repeated message field takes a list of ``(present mask (N,), columns)`` per element. Values
are arrays of N or scalars (one value for every row; a ``str`` for a string field).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.decode import is_repeated

# FieldDescriptor type codes (google.protobuf.descriptor.FieldDescriptor.TYPE_*)
_DOUBLE, _FLOAT, _INT64, _UINT64, _INT32, _BOOL, _STRING, _MESSAGE = 1, 2, 3, 4, 5, 8, 9, 11
_UINT32, _ENUM = 13, 14
# fixed-width numbers: type code → (numpy dtype, wire type)
_FIXED = {
    _DOUBLE: ('<f8', 1), _FLOAT: ('<f4', 5), 6: ('<u8', 1), 7: ('<u4', 5), 15: ('<i4', 5),
    16: ('<i8', 1),
}  # fmt: skip
_VARINT_TYPES = {_INT64, _UINT64, _INT32, _BOOL, _UINT32, _ENUM}

# (N, W) bytes and how many of them each row uses, always the first ones (an int when every
# row uses all W). A message is a flat list of parts side by side (a nested message's parts
# among its parent's, after its key and length): they are laid out once, for the whole
# message, and packed at the very end.
Part = tuple[NDArray[np.uint8], NDArray[np.int64] | int]


def _varint(values: NDArray[np.uint64]) -> Part:
    """Base-128 varints of non-negative integers (as wide as the largest, each row its length)."""
    v = np.asarray(values, dtype=np.uint64)
    top = int(v.max(initial=0))
    width = max(1, (top.bit_length() + 6) // 7)  # bytes of the largest value's varint
    groups = np.empty((len(v), width), np.uint8)
    lengths = np.ones(len(v), np.int64)
    for k in range(width):  # a column at a time: width is at most 10
        groups[:, k] = (v >> np.uint64(7 * k)) & np.uint64(0x7F)
        if k:  # one byte per started group of 7 bits
            lengths += v >= (np.uint64(1) << np.uint64(7 * k))
    for k in range(width - 1):  # the continuation bit on every byte but a row's last
        groups[:, k] |= (lengths > k + 1).astype(np.uint8) << 7
    return groups, lengths


def _fixed(values: NDArray, dtype: str, n: int) -> Part:
    data = (
        np.broadcast_to(np.asarray(values, dtype=dtype), (n,)).copy().view(np.uint8).reshape(n, -1)
    )
    return data, data.shape[1]


def _row_bytes(parts: list[Part], n: int) -> NDArray[np.int64]:
    """Bytes each row uses in ``parts``."""
    size = np.zeros(n, np.int64)
    for _, used in parts:
        size += used
    return size


def _key(number: int, wire: int, n: int) -> Part:
    """A field's key, the same in every row: encoded once, repeated as a view."""
    data, used = _varint(np.array([(number << 3) | wire], dtype=np.uint64))
    width = int(used[0])
    return np.broadcast_to(data[:, :width], (n, width)), width


def _length_delimited(
    number: int, body: list[Part], present: NDArray[np.bool_] | None, n: int
) -> list[Part]:
    parts = [_key(number, 2, n), _varint(_row_bytes(body, n).astype(np.uint64)), *body]
    if present is not None:  # absent rows: none of the field's bytes used
        parts = [(data, np.where(present, used, 0)) for data, used in parts]
    return parts


def _encode(descriptor: Any, columns: dict[str, Any], n: int) -> list[Part]:
    parts = []
    for fd in sorted(descriptor.fields, key=lambda f: f.number):
        if fd.name not in columns:
            continue
        value = columns[fd.name]
        if fd.type == _MESSAGE and is_repeated(fd):  # repeated message: optional elements
            for present, sub in value:
                body = _encode(fd.message_type, sub, n)
                parts += _length_delimited(fd.number, body, np.asarray(present, bool), n)
        elif fd.type == _MESSAGE:
            parts += _length_delimited(fd.number, _encode(fd.message_type, value, n), None, n)
        elif fd.type == _STRING:
            if isinstance(value, str):  # one string for every row: encoded once, repeated
                parts += [
                    (np.broadcast_to(d, (n, d.shape[1])), int(np.asarray(u).reshape(-1)[0]))
                    for d, u in _strings(fd.number, np.array([value]), 1)
                ]
            else:
                parts += _strings(fd.number, value, n)
        elif fd.type in _FIXED:
            dtype, wire = _FIXED[fd.type]
            parts += [_key(fd.number, wire, n), _fixed(value, dtype, n)]
        elif fd.type in _VARINT_TYPES:
            v = np.broadcast_to(np.asarray(value), (n,))
            if np.any(v < 0):
                msg = f'{descriptor.full_name}.{fd.name}: negative varints are not encoded here'
                raise ValueError(msg)
            parts += [_key(fd.number, 0, n), _varint(v.astype(np.uint64))]
        else:
            msg = f'{descriptor.full_name}.{fd.name}: field type {fd.type} is not encoded here'
            raise TypeError(msg)
    unknown = set(columns) - {f.name for f in descriptor.fields}
    if unknown:
        msg = f'{descriptor.full_name}: no field {sorted(unknown)[0]!r}'
        raise KeyError(msg)
    return parts


def _strings(number: int, values: Any, n: int) -> list[Part]:
    """A string field that takes one of a few values per row (each encoded once)."""
    uniques, index = np.unique(np.asarray(values), return_inverse=True)
    encoded = [str(u).encode() for u in uniques]
    width = max((len(e) for e in encoded), default=0)
    table = np.zeros((len(encoded), width), np.uint8)
    for i, e in enumerate(encoded):
        table[i, : len(e)] = np.frombuffer(e, np.uint8)
    lens = np.array([len(e) for e in encoded], np.int64)
    body = (table[index], lens[index])
    return _length_delimited(number, [body], None, len(index))


# rows encoded at a time: the layout of a block (its parts, the (rows, W) bytes and their mask)
# is several times the block's encoded bytes, so a channel of 54,000 wide rows is laid out in
# pieces instead of all at once (varints are canonical: a block's bytes are the same rows'
# bytes of the whole)
BLOCK_ROWS = 8192


def _cut(value: Any, a: int, b: int, n: int) -> Any:
    """Rows [a, b) of one column: an array of ``n`` is sliced, a one-for-all value kept."""
    if isinstance(value, (str, bytes)) or np.ndim(value) == 0:
        return value
    arr = np.asarray(value)
    return arr[a:b] if len(arr) == n else value


def _block(descriptor: Any, columns: dict[str, Any], a: int, b: int, n: int) -> dict[str, Any]:
    """Rows [a, b) of a message's columns, nested and repeated messages alike."""
    fields = {fd.name: fd for fd in descriptor.fields}
    out: dict[str, Any] = {}
    for name, value in columns.items():
        fd = fields.get(name)  # an unknown name is kept: ``_encode`` says what it is
        if fd is not None and fd.type == _MESSAGE and is_repeated(fd):
            out[name] = [
                (_cut(present, a, b, n), _block(fd.message_type, sub, a, b, n))
                for present, sub in value
            ]
        elif fd is not None and fd.type == _MESSAGE:
            out[name] = _block(fd.message_type, value, a, b, n)
        else:
            out[name] = _cut(value, a, b, n)
    return out


def _packed(parts: list[Part], n: int) -> NDArray[np.uint8]:
    """The rows' bytes, each row's parts side by side, each part's bytes a prefix of its columns."""
    width = sum(d.shape[1] for d, _ in parts)
    data = np.empty((n, width), np.uint8)
    used = np.empty((n, width), bool)
    at = 0
    for d, u in parts:
        w = d.shape[1]
        data[:, at : at + w] = d
        if isinstance(u, int):
            used[:, at : at + w] = u == w or np.arange(w) < u
        else:
            np.less(np.arange(w)[None, :], u[:, None], out=used[:, at : at + w])
        at += w
    return data[used]


def encode_columns(
    descriptor: Any, columns: dict[str, Any], n: int
) -> tuple[NDArray[np.uint8], NDArray[np.int64]]:
    """Every row's serialized message, concatenated (uint8), and each row's end offset in them."""
    if n == 0:
        return np.zeros(0, np.uint8), np.zeros(0, np.int64)  # a channel with no message
    flats, sizes = [], []
    for a in range(0, n, BLOCK_ROWS):
        b = min(n, a + BLOCK_ROWS)
        block = columns if (a, b) == (0, n) else _block(descriptor, columns, a, b, n)
        parts = _encode(descriptor, block, b - a)
        flats.append(_packed(parts, b - a))
        sizes.append(_row_bytes(parts, b - a))
    flat = flats[0] if len(flats) == 1 else np.concatenate(flats)
    return flat, np.cumsum(np.concatenate(sizes), dtype=np.int64)


def encode_rows(descriptor: Any, columns: dict[str, Any], n: int) -> list[bytes]:
    """Each row's serialized message (see the module docstring for ``columns``)."""
    data, ends = encode_columns(descriptor, columns, n)
    flat, bounds = data.tobytes(), ends.tolist()
    return [flat[a:b] for a, b in zip([0, *bounds[:-1]], bounds, strict=True)]


def timestamp_columns(t_ns: NDArray[np.int64]) -> dict[str, NDArray[np.int64]]:
    """``google.protobuf.Timestamp`` columns of UTC ns epochs (seconds, nanos)."""
    sec, nsec = np.divmod(np.asarray(t_ns, dtype=np.int64), 1_000_000_000)
    return {'seconds': sec, 'nanos': nsec}


__all__ = ['encode_columns', 'encode_rows', 'timestamp_columns']
