"""Walking MCAP record streams: record iteration, chunk decompression, the streamed view.

These are the free functions the reader builds on; ``iter_all_records`` is the streamed view
of a whole file that the MCAP conformance suite checks.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path

import lz4.frame
import numpy as np
import zstandard
from numpy.typing import NDArray

from ingest.errors import FormatError
from ingest.mcap_records import (
    MAGIC,
    RECORD_NAMES,
    Chunk,
    Footer,
    MessageIndex,
    Opcode,
    Record,
    RecordError,
    parse_record,
)
from ingest.raw_messages import RawBatch, in_window

RECORD_HEAD = struct.Struct('<BQ')


def decompress(compression: str, data: memoryview | bytes, size: int) -> bytes:
    """A chunk's records, decompressed (``zstd``, ``lz4`` frame, or none)."""
    if compression == '':
        return bytes(data)
    if compression == 'zstd':
        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if compression == 'lz4':
        return lz4.frame.decompress(bytes(data))
    msg = f'unsupported chunk compression {compression!r}'
    raise ValueError(msg)


def gather_u64(buf: NDArray[np.uint8], offsets: NDArray[np.int64]) -> NDArray[np.uint64]:
    """Read a little-endian u64 at each offset of ``buf``, vectorized."""
    idx = offsets[:, None] + np.arange(8, dtype=np.int64)
    return buf[idx].view('<u8').reshape(-1)


class Overrun(ValueError):
    """A record claims more bytes than its container holds."""


def iter_records(
    view: memoryview, only: tuple[int, ...] | None = None
) -> Iterator[tuple[int, int, Record]]:
    """Yield (opcode, offset, record) for the records of a byte view; raise on overruns."""
    pos = 0
    end = len(view)
    while pos < end:
        if pos + 9 > end:
            msg = f'record header at byte {pos} cut short'
            raise Overrun(msg)
        opcode, length = RECORD_HEAD.unpack_from(view, pos)
        if pos + 9 + length > end:
            msg = f'record at byte {pos} claims {length} bytes'
            raise Overrun(msg)
        if only is None or opcode in only:
            rec = parse_record(opcode, view[pos + 9 : pos + 9 + length])
            if rec is not None:
                yield opcode, pos, rec
        pos += 9 + length


def uniform_stride(offsets: NDArray[np.int64]) -> int | None:
    """The constant step between offsets, or ``None`` (fewer than two, or uneven)."""
    if offsets.shape[0] < 2:
        return None
    d = np.diff(offsets)
    step = int(d[0])
    return step if step > 0 and bool((d == step).all()) else None


def count_messages(data: bytes) -> int:
    """How many Message records a chunk's records hold (0 past damage)."""
    count = 0
    try:
        for _ in iter_records(memoryview(data), only=(Opcode.MESSAGE,)):
            count += 1
    except (RecordError, Overrun):
        pass
    return count


def record_name(opcode: int) -> str:
    """The record type's name for an opcode (``unknown (opcode 0x..)`` otherwise)."""
    return RECORD_NAMES.get(opcode, f'unknown (opcode {opcode:#04x})')


def window(batch: RawBatch, start_ns: int | None, stop_ns: int | None) -> Iterator[RawBatch]:
    """The batch's rows in ``[start_ns, stop_ns)``; nothing when none is left."""
    if start_ns is not None or stop_ns is not None:
        keep = in_window(batch.log_time_ns, start_ns, stop_ns)
        if not keep.all():
            batch = batch.select(keep)
    if len(batch):
        yield batch


def iter_all_records(path: Path | str) -> Iterator[tuple[int, Record]]:
    """Yield every record of a file in file order with chunk contents inline (no MessageIndex).

    This is the streamed view the MCAP conformance suite checks; it raises on damage.

    Args:
        path: The ``.mcap`` file.

    Yields:
        (byte offset, record) pairs; records inside a chunk carry the chunk's offset.

    Raises:
        FormatError: On a bad magic or a malformed record.
    """
    path = Path(path)
    raw = path.read_bytes()
    if raw[: len(MAGIC)] != MAGIC:
        raise FormatError(path, 0, 'the MCAP magic', raw[:8].hex(' '))
    view = memoryview(raw)[len(MAGIC) :]
    try:
        for _, pos, rec in iter_records(view):
            off = pos + len(MAGIC)
            if isinstance(rec, Chunk):
                data = decompress(rec.compression, rec.records, rec.uncompressed_size)
                for _, _, inner in iter_records(memoryview(data)):
                    if not isinstance(inner, MessageIndex):
                        yield off, inner
            elif not isinstance(rec, MessageIndex):
                yield off, rec
            if isinstance(rec, Footer):
                return
    except (RecordError, Overrun) as err:
        raise FormatError(path, None, 'well-formed records', str(err)) from err


__all__ = [
    'RECORD_HEAD',
    'Overrun',
    'count_messages',
    'decompress',
    'gather_u64',
    'iter_all_records',
    'iter_records',
    'record_name',
    'uniform_stride',
    'window',
]
