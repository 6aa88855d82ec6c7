"""Layout plans for messages whose bytes are at fixed places, but for one string.

A message qualifies when, flattened, it holds only primitives and fixed-size arrays of
primitives, and at most one string (in practice ``header.frame_id``). Every leaf before the
string sits at a fixed offset; every leaf after it sits at a fixed offset from the string's
end, once CDR alignment is accounted for. CDR aligns each primitive to its own size (at most
8) relative to the byte after the 4-byte encapsulation header, so the offsets after the string
depend on the string's end modulo 8: the plan holds one table per residue. ROS 1
serialization has no alignment and no NUL terminator.

Leaf names are dotted paths (``angular_velocity.x``, ``header.stamp.sec``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from rosbags.interfaces import Nodetype

PRIMITIVES: dict[str, str] = {
    'bool': '?',
    'byte': 'u1',
    'char': 'u1',
    'int8': 'i1',
    'uint8': 'u1',
    'int16': 'i2',
    'uint16': 'u2',
    'int32': 'i4',
    'uint32': 'u4',
    'int64': 'i8',
    'uint64': 'u8',
    'float32': 'f4',
    'float64': 'f8',
}


class Serialization(Enum):
    """Wire formats the plans describe."""

    CDR = 'cdr'
    ROS1 = 'ros1'


@dataclass(frozen=True)
class Leaf:
    """One primitive (or fixed array of primitives) of a flattened message.

    Attributes:
        path: Dotted field path.
        dtype: numpy dtype code without byte order (``'f8'``).
        count: 1 for a scalar, the length for a fixed array.
        is_array: True for a fixed array (even of length 1).
    """

    path: str
    dtype: str
    count: int
    is_array: bool

    @property
    def itemsize(self) -> int:
        """Size of one element in bytes."""
        return np.dtype(self.dtype).itemsize


@dataclass(frozen=True)
class FixedLayout:
    """Where each leaf of a message type sits.

    Attributes:
        msgtype: The message type.
        serialization: CDR or ROS 1.
        prefix: Leaves before the string, with their offsets from the data origin.
        string_path: The string's path, or ``None`` when the message has no string.
        string_offset: Offset of the string's u32 length from the origin.
        suffix: For CDR, eight tables (one per residue of the string end modulo 8) of
            leaf offsets from the 8-aligned base below the string end; for ROS 1, one table
            of offsets from the string end.
        size_after_string: Bytes after the string for each residue (the fixed tail length).
        fixed_size: Size of a message with no string, from the origin (0 when it has one).
    """

    msgtype: str
    serialization: Serialization
    prefix: tuple[tuple[Leaf, int], ...]
    string_path: str | None
    string_offset: int
    suffix: tuple[tuple[tuple[Leaf, int], ...], ...]
    size_after_string: tuple[int, ...]
    fixed_size: int = 0

    @property
    def leaves(self) -> list[Leaf]:
        """All numeric leaves in message order."""
        return [leaf for leaf, _ in self.prefix] + [leaf for leaf, _ in self.suffix[0]]


class NotFixed(Exception):
    """The message type has a sequence, a second string, or another variable-size part."""


def flatten(fielddefs: dict, msgtype: str, prefix: str = '') -> list[Leaf | str]:
    """Flatten a message type into leaves; a string appears as its path (``str``).

    Args:
        fielddefs: A rosbags typestore's ``fielddefs``.
        msgtype: The type to flatten.
        prefix: Path prefix for nested calls.

    Returns:
        Leaves in wire order; strings as bare path strings.

    Raises:
        NotFixed: If the type has a sequence or an array of strings or of messages.
    """
    out: list[Leaf | str] = []
    _, fields = fielddefs[msgtype]
    for name, desc in fields:
        path = f'{prefix}{name}'
        kind, detail = desc
        if kind == Nodetype.BASE:
            base = detail[0]
            if base == 'string':
                out.append(path)
            elif base in PRIMITIVES:
                out.append(Leaf(path, PRIMITIVES[base], 1, is_array=False))
            else:
                msg = f'{path}: unsupported base type {base}'
                raise NotFixed(msg)
        elif kind == Nodetype.NAME:
            if detail in ('builtin_interfaces/msg/Time', 'builtin_interfaces/msg/Duration') and (
                detail not in fielddefs
            ):
                out.append(Leaf(f'{path}.sec', 'i4', 1, is_array=False))
                out.append(Leaf(f'{path}.nanosec', 'u4', 1, is_array=False))
            else:
                out.extend(flatten(fielddefs, detail, f'{path}.'))
        elif kind == Nodetype.ARRAY:
            (inner_kind, inner), count = detail
            if inner_kind == Nodetype.BASE and inner[0] in PRIMITIVES:
                out.append(Leaf(path, PRIMITIVES[inner[0]], int(count), is_array=True))
            else:
                msg = f'{path}: array of non-primitive elements'
                raise NotFixed(msg)
        else:
            msg = f'{path}: variable-length sequence'
            raise NotFixed(msg)
    return out


def _place(leaves: list[Leaf], start: int, align: bool) -> tuple[list[tuple[Leaf, int]], int]:
    pos = start
    placed = []
    for leaf in leaves:
        size = leaf.itemsize
        if align and size > 1:
            pos += (-pos) % min(size, 8)
        placed.append((leaf, pos))
        pos += size * leaf.count
    return placed, pos


def plan_layout(fielddefs: dict, msgtype: str, serialization: Serialization) -> FixedLayout:
    """Build the layout plan of a message type.

    Args:
        fielddefs: A rosbags typestore's ``fielddefs``.
        msgtype: The type, normalized (``pkg/msg/Name``).
        serialization: CDR (ROS 2) or ROS 1.

    Returns:
        The plan.

    Raises:
        NotFixed: If the type's layout is not fixed after its one string.
    """
    items = flatten(fielddefs, msgtype)
    strings = [i for i, item in enumerate(items) if isinstance(item, str)]
    if len(strings) > 1:
        msg = f'{msgtype}: more than one string'
        raise NotFixed(msg)
    align = serialization is Serialization.CDR
    if not strings:
        leaves = [i for i in items if isinstance(i, Leaf)]
        placed, end = _place(leaves, 0, align)
        return FixedLayout(
            msgtype,
            serialization,
            tuple(placed),
            None,
            0,
            ((),) * (8 if align else 1),
            (0,) * 8,
            end,
        )
    cut = strings[0]
    head = [i for i in items[:cut] if isinstance(i, Leaf)]
    tail = [i for i in items[cut + 1 :] if isinstance(i, Leaf)]
    placed, end = _place(head, 0, align)
    string_offset = end + ((-end) % 4 if align else 0)
    suffix = []
    sizes = []
    for residue in range(8 if align else 1):
        table, tail_end = _place(tail, residue, align)
        suffix.append(tuple(table))
        sizes.append(tail_end - residue)
    return FixedLayout(
        msgtype,
        serialization,
        tuple(placed),
        str(items[cut]),
        string_offset,
        tuple(suffix),
        tuple(sizes),
    )


__all__ = ['FixedLayout', 'Leaf', 'NotFixed', 'Serialization', 'flatten', 'plan_layout']
