"""Vectorized decoding of fixed-layout messages: a whole batch into numpy columns at once.

No Python loop runs per message. When every message of a batch has the same size and sits at
a constant stride (the usual case: one frame_id, written back to back), the batch is viewed as
a 2-D byte array and each field is a column slice. Otherwise each field is gathered with one
fancy-indexing operation over all messages.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from ingest.fixed_layout import FixedLayout, Leaf, Serialization
from ingest.raw_messages import RawBatch


class LayoutMismatch(ValueError):
    """Some messages of a batch are not laid out as the plan says (they go to the slow path)."""


def _column(
    buf: NDArray[np.uint8], starts: NDArray[np.int64], leaf: Leaf, order: str, stride: int | None
) -> NDArray:
    nbytes = leaf.itemsize * leaf.count
    dtype = np.dtype(order + leaf.dtype)
    n = starts.shape[0]
    shape = (n, leaf.count) if leaf.is_array else (n,)
    if stride is not None and n:
        # the field at a constant stride, viewed with its own dtype (unaligned where the stride
        # says so) and copied as whole items, not byte by byte
        strides = (stride, leaf.itemsize) if leaf.is_array else (stride,)
        view = np.ndarray(shape, dtype, buffer=buf, offset=int(starts[0]), strides=strides)
        values = view.copy()
    else:
        raw = buf[starts[:, None] + np.arange(nbytes, dtype=np.int64)]
        values = raw.view(dtype).reshape(shape)
    if dtype.byteorder == '>':
        values = values.astype(dtype.newbyteorder('='))
    return values


def decode_fixed(
    batch: RawBatch, layout: FixedLayout, leaves: Iterable[Leaf], *, strings: str = 'none'
) -> tuple[dict[str, NDArray], NDArray[np.object_] | tuple[str, ...] | None]:
    """Decode the chosen leaves of every message in a batch.

    Args:
        batch: Messages of one channel sharing one buffer.
        layout: The plan of the channel's message type.
        leaves: The leaves to decode (from ``layout.leaves``).
        strings: What to return of the string field: ``'none'``, ``'distinct'`` (a tuple of
            the distinct values, in order of appearance) or ``'all'`` (one per message).

    Returns:
        Columns by leaf path (shape (N,) or (N, count)), and the strings as asked.

    Raises:
        LayoutMismatch: If a message is shorter than the plan, or the batch mixes byte orders.
    """
    buf = batch.buffer
    offs = batch.offsets
    n = offs.shape[0]
    sizes = batch.sizes
    cdr = layout.serialization is Serialization.CDR
    order = '<'
    if cdr:
        if n and int(sizes.min()) < 4:
            msg = 'message shorter than its CDR encapsulation header'
            raise LayoutMismatch(msg)
        flags = buf[offs + 1] if n else np.zeros(0, np.uint8)
        little = flags & 1
        if n and not (little.all() or not little.any()):
            msg = 'batch mixes CDR byte orders'
            raise LayoutMismatch(msg)
        order = '<' if (n == 0 or little[0]) else '>'
        origin = offs + 4
    else:
        origin = offs
    stride = None
    if n > 1:
        d = np.diff(offs)
        if bool((d == d[0]).all()) and bool((sizes == sizes[0]).all()) and d[0] >= sizes[0]:
            stride = int(d[0])
    elif n == 1:
        stride = int(sizes[0])
    end = offs + sizes
    cols: dict[str, NDArray] = {}
    prefix = {leaf.path: off for leaf, off in layout.prefix}
    wanted = list(leaves)
    slack = 4 if cdr else 1  # CDR writers may pad the end to 4 bytes
    if layout.string_path is None:
        _check_end(end - (origin + layout.fixed_size), slack)
        for leaf in wanted:
            off = prefix[leaf.path]
            cols[leaf.path] = _column(buf, origin + off, leaf, order, stride)
        return cols, None
    len_pos = origin + layout.string_offset
    if n and int((len_pos + 4 - end).max()) > 0:
        msg = 'message ends before its string length'
        raise LayoutMismatch(msg)
    slen = (
        buf[len_pos[:, None] + np.arange(4, dtype=np.int64)]
        .view(order + 'u4')
        .reshape(-1)
        .astype(np.int64)
        if n
        else np.zeros(0, np.int64)
    )
    after = layout.string_offset + 4 + slen  # string end, relative to the origin
    if cdr:
        residue = after % 8
        base = after - residue
    else:
        residue = np.zeros(n, dtype=np.int64)
        base = after
    uniform = n == 0 or bool((residue == residue[0]).all())
    if uniform and n and bool((slen == slen[0]).all()) and stride is not None:
        pass  # constant stride survives the variable part
    else:
        stride = None
    tail_sizes = np.asarray(layout.size_after_string, dtype=np.int64)[residue]
    _check_end(end - (origin + base + residue + tail_sizes), slack)
    for leaf in wanted:
        if leaf.path in prefix:
            cols[leaf.path] = _column(buf, origin + prefix[leaf.path], leaf, order, stride)
            continue
        if uniform:
            table = dict((lf.path, off) for lf, off in layout.suffix[int(residue[0]) if n else 0])
            cols[leaf.path] = _column(buf, origin + base + table[leaf.path], leaf, order, stride)
        else:
            shape = (n, leaf.count) if leaf.is_array else (n,)
            out = np.empty(shape, dtype=np.dtype(leaf.dtype))
            for r in np.unique(residue):
                rows = np.flatnonzero(residue == r)
                table = dict((lf.path, off) for lf, off in layout.suffix[int(r)])
                out[rows] = _column(
                    buf, (origin + base + table[leaf.path])[rows], leaf, order, None
                )
            cols[leaf.path] = out
    text: NDArray[np.object_] | tuple[str, ...] | None = None
    if strings != 'none':
        if stride is not None and n:
            # One stride and one length: if every row's bytes equal the first, one string.
            first = int(len_pos[0]) + 4
            width = int(slen[0])
            rows = np.lib.stride_tricks.as_strided(
                buf[first:], shape=(n, width), strides=(stride, 1), writeable=False
            )
            if bool((rows == rows[0]).all()):
                raw = rows[0].tobytes()
                value = (raw[:-1] if cdr and raw.endswith(b'\x00') else raw).decode(
                    'utf-8', errors='replace'
                )
                text = (value,) if strings == 'distinct' else np.full(n, value, dtype=object)
        if text is None:
            every = _strings(buf, len_pos + 4, slen, cdr)
            text = tuple(dict.fromkeys(every.tolist())) if strings == 'distinct' else every
    return cols, text


def _check_end(extra: NDArray[np.int64], slack: int) -> None:
    """Every message must end where the plan ends (give or take the writer's end padding)."""
    if extra.size and (int(extra.min()) < 0 or int(extra.max()) >= slack):
        msg = f'message sizes differ from the type definition by {int(extra.min())}..{int(extra.max())} bytes'
        raise LayoutMismatch(msg)


def _strings(
    buf: NDArray[np.uint8], starts: NDArray[np.int64], lengths: NDArray[np.int64], cdr: bool
) -> NDArray[np.object_]:
    """Decode one string per message, grouping messages by string length (few groups)."""
    out = np.empty(starts.shape[0], dtype=object)
    text_len = lengths - 1 if cdr else lengths
    text_len = np.maximum(text_len, 0)
    for length in np.unique(text_len):
        rows = np.flatnonzero(text_len == length)
        if length == 0:
            out[rows] = ''
            continue
        raw = buf[starts[rows][:, None] + np.arange(int(length), dtype=np.int64)]
        fixed = raw.view(f'S{int(length)}').reshape(-1)
        uniq, inverse = np.unique(fixed, return_inverse=True)
        decoded = np.array([u.decode('utf-8', errors='replace') for u in uniq], dtype=object)
        out[rows] = decoded[inverse.reshape(-1)]
    return out


__all__ = ['LayoutMismatch', 'decode_fixed']
