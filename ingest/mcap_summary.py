"""The MCAP summary section: find the footer, check the summary's CRC, read its indexes.

A summary is used only when it is sound: its CRC matches, its records parse, it lists one
chunk index per chunk and every index points at a chunk record. Otherwise the reason goes to
the reader's warnings and the reader falls back to linear reading.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ingest.damage import Damage, Notice
from ingest.mcap_records import (
    MAGIC,
    Channel,
    ChunkIndex,
    Footer,
    Opcode,
    RecordError,
    Schema,
    Statistics,
    parse_record,
)
from ingest.mcap_walk import Overrun, iter_records

_FOOTER_SEARCH = 1 << 16


@dataclass(frozen=True)
class McapSummary:
    """What the summary section says (only what this reader uses)."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    chunk_indexes: list[ChunkIndex]
    statistics: Statistics | None
    summary_start: int


def find_footer(
    path: Path, read_at: Callable[[int, int], bytes], size: int
) -> tuple[int, Footer] | None:
    """Locate the footer record just before the closing magic (it may carry padding)."""
    if size < 2 * len(MAGIC) + 29:
        return None
    tail_len = min(size - len(MAGIC), _FOOTER_SEARCH)
    tail_start = size - tail_len
    tail = read_at(tail_start, tail_len)
    if tail[-len(MAGIC) :] != MAGIC:
        return None
    end = len(tail) - len(MAGIC)
    for rel in range(end - 29, -1, -1):
        if tail[rel] != Opcode.FOOTER:
            continue
        (length,) = struct.unpack_from('<Q', tail, rel + 1)
        if rel + 9 + length == end and length >= 20:
            rec = parse_record(Opcode.FOOTER, tail[rel + 9 : rel + 9 + length])
            assert isinstance(rec, Footer)
            return tail_start + rel, rec
    return None


def read_summary(
    path: Path, read_at: Callable[[int, int], bytes], size: int, warnings: list[Damage | Notice]
) -> McapSummary | None:
    """The summary if it is sound, else ``None`` with the reason appended to ``warnings``."""
    found = find_footer(path, read_at, size)
    if found is None:
        warnings.append(
            Notice(path, 'no footer at the end of the file (cut short?); reading linearly')
        )
        return None
    footer_offset, footer = found
    if footer.summary_start == 0:
        return None
    if not 8 <= footer.summary_start <= footer_offset:
        warnings.append(
            Notice(
                path,
                f'footer gives summary start {footer.summary_start}, outside the file; reading linearly',
            )
        )
        return None
    body = read_at(footer.summary_start, footer_offset - footer.summary_start)
    if footer.summary_crc:
        crc_bytes = body + read_at(footer_offset, 1 + 8 + 8 + 8)
        computed = zlib.crc32(crc_bytes)
        if computed != footer.summary_crc:
            warnings.append(
                Notice(
                    path,
                    f'byte {footer.summary_start}: summary CRC expected {footer.summary_crc:#010x}, '
                    f'computed {computed:#010x}; reading linearly',
                )
            )
            return None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunk_indexes: list[ChunkIndex] = []
    statistics: Statistics | None = None
    try:
        for _, _, rec in iter_records(memoryview(body)):
            if isinstance(rec, Schema):
                schemas.setdefault(rec.id, rec)
            elif isinstance(rec, Channel):
                channels.setdefault(rec.id, rec)
            elif isinstance(rec, ChunkIndex):
                chunk_indexes.append(rec)
            elif isinstance(rec, Statistics):
                statistics = rec
    except (RecordError, Overrun) as err:
        warnings.append(Notice(path, f'summary section unreadable ({err}); reading linearly'))
        return None
    if not chunk_indexes and (statistics is None or statistics.message_count > 0):
        # Nothing to locate messages with: the data section must be read in full.
        return None
    if statistics is not None and statistics.chunk_count != len(chunk_indexes):
        warnings.append(
            Notice(
                path,
                f'summary lists {len(chunk_indexes)} chunk indexes for {statistics.chunk_count} chunks; reading linearly',
            )
        )
        return None
    for ci in chunk_indexes:
        ok = (
            ci.chunk_start_offset + ci.chunk_length <= footer.summary_start
            and ci.chunk_start_offset >= 8
        )
        if ok:
            ok = read_at(ci.chunk_start_offset, 1) == bytes([Opcode.CHUNK])
        if not ok:
            warnings.append(
                Notice(
                    path,
                    f'chunk index points at byte {ci.chunk_start_offset}, where no chunk starts; reading linearly',
                )
            )
            return None
    return McapSummary(schemas, channels, chunk_indexes, statistics, footer.summary_start)


__all__ = ['McapSummary', 'find_footer', 'read_summary']
