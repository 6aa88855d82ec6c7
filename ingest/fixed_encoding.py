"""Vectorized encoding of fixed-layout messages from columns (the inverse of ``fixed_columns``)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from ingest.fixed_layout import FixedLayout, Serialization, plan_layout


def encode_fixed(
    layout: FixedLayout, columns: Mapping[str, ArrayLike], n: int, string: str = ''
) -> np.ndarray:
    """Serialize ``n`` messages of a fixed layout into one (n, size) byte array, little-endian.

    Leaves absent from ``columns`` are written as zeros. The string field (``header.frame_id``
    in practice) takes the same value in every message.

    Args:
        layout: The message type's plan.
        columns: Values by leaf path, each of shape (n,) or (n, count).
        n: Number of messages.
        string: The string field's value.

    Returns:
        uint8 array of shape (n, size); row ``i`` is message ``i``'s complete bytes
        (with the CDR encapsulation header for CDR).

    Raises:
        KeyError: If a column names no leaf of the layout.
    """
    cdr = layout.serialization is Serialization.CDR
    head = 4 if cdr else 0
    placed = list(layout.prefix)
    text = string.encode('utf-8')
    if layout.string_path is None:
        size = layout.fixed_size
    else:
        slen = len(text) + (1 if cdr else 0)
        after = layout.string_offset + 4 + slen
        residue = after % 8 if cdr else 0
        base = after - residue
        placed += [(leaf, base + off) for leaf, off in layout.suffix[residue]]
        size = base + residue + layout.size_after_string[residue]
    out = np.zeros((n, head + size), dtype=np.uint8)
    if cdr:
        out[:, 1] = 1  # CDR_LE
    if layout.string_path is not None:
        pos = head + layout.string_offset
        out[:, pos : pos + 4] = np.frombuffer(np.uint32(slen).tobytes(), np.uint8)
        if text:
            out[:, pos + 4 : pos + 4 + len(text)] = np.frombuffer(text, np.uint8)
    known = {leaf.path for leaf, _ in placed}
    for key in columns:
        if key not in known:
            raise KeyError(key)
    for leaf, off in placed:
        if leaf.path not in columns:
            continue
        values = np.asarray(columns[leaf.path], dtype='<' + leaf.dtype).reshape(n, leaf.count)
        start = head + off
        width = leaf.itemsize * leaf.count
        # an explicit width: a channel with no message (a sun sensor a whole pass in eclipse)
        out[:, start : start + width] = values.view(np.uint8).reshape(n, width)
    return out


def stamp_columns(t_ns: ArrayLike) -> dict[str, np.ndarray]:
    """``header.stamp.sec`` and ``header.stamp.nanosec`` columns of int64 ns epochs."""
    t = np.asarray(t_ns, dtype=np.int64)
    return {'header.stamp.sec': t // 1_000_000_000, 'header.stamp.nanosec': t % 1_000_000_000}


def member_columns(member: str, values: ArrayLike, axes: str = 'xyz') -> dict[str, np.ndarray]:
    """Leaf columns ``member.x``, ``member.y`` … of an (N, len(axes)) array."""
    v = np.asarray(values)
    return {f'{member}.{a}': v[:, i] for i, a in enumerate(axes)}


def encode_stamped(
    fielddefs: dict,
    msgtype: str,
    header_ns: ArrayLike,
    columns: Mapping[str, ArrayLike],
    frame_id: str = '',
) -> np.ndarray:
    """CDR rows (N, size) of a stamped fixed-layout type: the header from ``header_ns``."""
    layout = plan_layout(fielddefs, msgtype, Serialization.CDR)
    stamps = stamp_columns(header_ns)
    return encode_fixed(layout, {**stamps, **columns}, len(stamps['header.stamp.sec']), frame_id)


__all__ = ['encode_fixed', 'encode_stamped', 'member_columns', 'stamp_columns']
