"""An indexed, zstd-chunked MCAP written from columns: every channel's messages at once.

The ``mcap`` library and the Foxglove SDK write a message per call (about 1.2 µs each in the
SDK, most of it the record and index bookkeeping); a replay's 400,000 messages then cost half
a second before any encoding. Here a channel's messages come as arrays (log times, and their
encoded payloads as one buffer with end offsets); the message records of each chunk are laid
out with array operations, chunks are compressed on a thread pool (zstd releases the GIL), and
every other record (header, schemas, channels, metadata, chunks, indexes, statistics, summary
offsets, footer) is the ``mcap`` library's own (``mcap.records``).

Layout (MCAP v0): magic, header, the schemas and channels, the metadata, then chunks in time
order, each followed by its message indexes; the data end; a summary repeating schemas and
channels, with the statistics, chunk indexes and metadata indexes, and the summary offsets;
the footer and magic. The messages are sorted by log time across channels (stable: messages
of one epoch keep the order they were given in), so no chunk goes back in time.
"""

from __future__ import annotations

import itertools
import struct
import zlib
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import IO

import numpy as np
from numpy.typing import NDArray

MAGIC = b'\x89MCAP0\r\n'
#: A message record's fixed part: opcode, record length, channel, sequence, log and publish time.
_MESSAGE = np.dtype(
    [('op', 'u1'), ('length', '<u8'), ('channel', '<u2'), ('sequence', '<u4'),
     ('log_time', '<u8'), ('publish_time', '<u8')]
)  # fmt: skip
_MESSAGE_OPCODE, _MESSAGE_INDEX_OPCODE = 0x05, 0x07
CHUNK_BYTES = 1 << 20  # uncompressed records per chunk, as the mcap library's default


@dataclass(frozen=True)
class ChannelMessages:
    """One channel's messages: log times (int64 ns) and payloads (one buffer, end offsets).

    ``payload`` is ``bytes`` or any contiguous buffer of bytes (a uint8 array).
    """

    channel_id: int
    log_time: NDArray[np.int64]
    payload: bytes | NDArray[np.uint8]
    ends: NDArray[np.int64]

    @classmethod
    def from_list(cls, channel_id: int, log_time: NDArray[np.int64], messages: Sequence[bytes]):
        """From one ``bytes`` per message."""
        ends = np.cumsum([len(m) for m in messages], dtype=np.int64)
        return cls(channel_id, np.asarray(log_time, np.int64), b''.join(messages), ends)


def _message_records(
    channel: NDArray[np.uint16], log_time: NDArray[np.int64], sequence: NDArray[np.uint32],
    payload: NDArray[np.uint8], src_start: NDArray[np.int64], size: NDArray[np.int64],
) -> tuple[NDArray[np.uint8], NDArray[np.int64]]:  # fmt: skip
    """The records of a chunk's messages, in order, and each record's offset in them."""
    fixed = _MESSAGE.itemsize
    head = np.empty(len(size), _MESSAGE)
    head['op'] = _MESSAGE_OPCODE
    head['length'] = fixed - 9 + size  # everything after the opcode and the length itself
    head['channel'] = channel
    head['sequence'] = sequence
    head['log_time'] = log_time
    head['publish_time'] = log_time
    record = fixed + size
    start = np.cumsum(record) - record
    out = np.empty(int(record.sum()), np.uint8)
    # which bytes are heads: each record is its head then its payload (masks fill in order)
    spans = np.column_stack([np.full(len(size), fixed), size]).ravel()
    is_head = np.repeat(np.tile(np.array([True, False]), len(size)), spans)
    out[is_head] = head.view(np.uint8)
    # each payload byte's source: its message's start in the payload buffer plus its rank in
    # the message, that is its place among all payload bytes less the message's first place
    # (int32 within a chunk: the index is the largest temporary here)
    index = np.int32 if payload.size < 2**31 else np.int64
    src = np.repeat((src_start - (np.cumsum(size) - size)).astype(index), size)
    src += np.arange(src.size, dtype=index)
    np.logical_not(is_head, out=is_head)
    out[is_head] = payload[src]
    return out, start


def _chunk_payloads(
    payloads: Sequence[NDArray[np.uint8]], which: NDArray[np.int64], start: NDArray[np.int64],
    size: NDArray[np.int64],
) -> tuple[NDArray[np.uint8], NDArray[np.int64]]:  # fmt: skip
    """The payload bytes one chunk's messages need, and each message's start in them.

    Per channel the span from its first message's start to its last one's end, copied once:
    a channel's messages in a chunk are consecutive in its payloads when its log times come in
    order (the usual case: the span is exactly their bytes), and any span holds them anyway.
    The payloads of the whole file are never joined into one buffer.
    """
    at = np.empty(len(which), np.int64)
    pieces, filled = [], 0
    for k in np.unique(which).tolist():
        pick = which == k
        lo, hi = int(start[pick].min()), int((start[pick] + size[pick]).max())
        pieces.append(payloads[k][lo:hi])
        at[pick] = start[pick] - lo + filled
        filled += hi - lo
    joined = np.concatenate(pieces) if pieces else np.zeros(0, np.uint8)
    return joined, at


def _message_indexes(channel, log_time, offsets) -> tuple[bytes, dict[int, int]]:
    """The chunk's MessageIndex records and where each channel's record starts in them.

    One record per channel, of (log time, record offset in the chunk) pairs.
    """
    parts, starts, at = [], {}, 0
    for ch in np.unique(channel).tolist():
        pick = channel == ch
        pairs = np.column_stack([log_time[pick], offsets[pick]]).astype('<u8').tobytes()
        body = struct.pack('<HI', ch, len(pairs)) + pairs
        parts.append(struct.pack('<BQ', _MESSAGE_INDEX_OPCODE, len(body)) + body)
        starts[ch] = at
        at += len(parts[-1])
    return b''.join(parts), starts


def _plan_chunks(record_bytes: NDArray[np.int64], chunk_bytes: int) -> list[tuple[int, int]]:
    """[start, end) message ranges whose records fill about ``chunk_bytes`` each."""
    bounds = [0]
    total = np.cumsum(record_bytes)
    while bounds[-1] < len(record_bytes):
        base = total[bounds[-1] - 1] if bounds[-1] else 0
        bounds.append(max(bounds[-1] + 1, int(np.searchsorted(total, base + chunk_bytes))))
    bounds[-1] = len(record_bytes)
    return list(itertools.pairwise(bounds))


@dataclass(frozen=True)
class _Sorted:
    """Every message sorted by log time across channels (stable), as columns.

    ``which`` is each message's place in the ``messages`` given, ``start`` its start in that
    channel's payloads, ``size`` its payload's length.
    """

    log_time: NDArray[np.int64]
    channel: NDArray[np.uint16]
    sequence: NDArray[np.uint32]
    which: NDArray[np.int64]
    start: NDArray[np.int64]
    size: NDArray[np.int64]


def _sorted_messages(messages: Sequence[ChannelMessages]) -> _Sorted:
    """The messages of every channel in one log-time order (messages of one time keep theirs)."""

    def joined(per_channel, dtype) -> NDArray:
        return np.concatenate(per_channel) if messages else np.zeros(0, dtype)

    log_time = joined([m.log_time for m in messages], np.int64)
    order = np.argsort(log_time, kind='stable')
    columns = (
        log_time,
        joined([np.full(len(m.log_time), m.channel_id, np.uint16) for m in messages], np.uint16),
        joined([np.arange(len(m.log_time), dtype=np.uint32) for m in messages], np.uint32),
        joined([np.full(len(m.log_time), k, np.int64) for k, m in enumerate(messages)], np.int64),
        joined([np.concatenate([[0], m.ends[:-1]]) for m in messages], np.int64),
        joined([np.diff(np.concatenate([[0], m.ends])) for m in messages], np.int64),
    )
    return _Sorted(*(c[order] for c in columns))


class _Output:
    """The stream and the offset written so far; records built with the ``mcap`` library's builder."""

    def __init__(self, stream: IO[bytes]) -> None:
        from mcap.data_stream import RecordBuilder

        self.stream, self.builder, self.written = stream, RecordBuilder(), 0

    def raw(self, data: bytes) -> int:
        """Write ``data`` as it is; returns its offset."""
        at = self.written
        self.stream.write(data)
        self.written += len(data)
        return at

    def record(self, record) -> tuple[int, int]:
        """Write one ``mcap.records`` record; returns its offset and length."""
        record.write(self.builder)
        length = self.builder.count
        return self.raw(self.builder.end()), length


def _write_chunks(
    out: _Output, sorted_: _Sorted, payloads: Sequence[NDArray[np.uint8]], chunk_bytes: int,
    workers: int,
) -> list:  # fmt: skip
    """The chunks, each followed by its message indexes; returns their ``ChunkIndex`` records."""
    import zstandard
    from mcap.records import Chunk, ChunkIndex

    m = sorted_
    ranges = _plan_chunks(_MESSAGE.itemsize + m.size, chunk_bytes)

    def build(r: tuple[int, int]):
        a, b = r
        payload, at = _chunk_payloads(payloads, m.which[a:b], m.start[a:b], m.size[a:b])
        records, offsets = _message_records(
            m.channel[a:b], m.log_time[a:b], m.sequence[a:b], payload, at, m.size[a:b]
        )
        # the records themselves are not kept: the chunks compressed ahead of the writer hold
        # only their compressed bytes
        packed = zstandard.ZstdCompressor().compress(records)
        return records.size, zlib.crc32(records), packed, offsets

    chunk_indexes = []
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        for (a, b), (raw_size, crc, packed, offsets) in zip(
            ranges, pool.map(build, ranges), strict=True
        ):
            t0, t1 = int(m.log_time[a:b].min()), int(m.log_time[a:b].max())
            chunk_start, chunk_length = out.record(
                Chunk(
                    message_start_time=t0, message_end_time=t1, uncompressed_size=raw_size,
                    uncompressed_crc=crc, compression='zstd', data=packed,
                )
            )  # fmt: skip
            index, starts = _message_indexes(m.channel[a:b], m.log_time[a:b], offsets)
            index_start = out.raw(index)
            chunk_indexes.append(
                ChunkIndex(
                    message_start_time=t0, message_end_time=t1, chunk_start_offset=chunk_start,
                    chunk_length=chunk_length,
                    message_index_offsets={ch: index_start + at for ch, at in starts.items()},
                    message_index_length=len(index), compression='zstd',
                    compressed_size=len(packed), uncompressed_size=raw_size,
                )
            )  # fmt: skip
    return chunk_indexes


def _write_summary(out: _Output, groups: list[tuple[int, list]]) -> None:
    """The summary section (the records of each group, then their offsets) and the footer."""
    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import Footer, SummaryOffset

    summary_start = out.written
    summary = RecordBuilder()
    offsets = []
    for opcode, records in groups:
        if not records:
            continue
        start = summary.count
        for record in records:
            record.write(summary)
        offsets.append(SummaryOffset(opcode, summary_start + start, summary.count - start))
    summary_offset_start = summary_start + summary.count
    for offset in offsets:
        offset.write(summary)
    summary_data = summary.end()
    footer_fields = struct.pack('<BQQQ', Opcode.FOOTER, 20, summary_start, summary_offset_start)
    crc = zlib.crc32(footer_fields, zlib.crc32(summary_data))
    out.raw(summary_data)
    out.record(
        Footer(
            summary_start=summary_start, summary_offset_start=summary_offset_start,
            summary_crc=crc,
        )
    )  # fmt: skip
    out.raw(MAGIC)


def write_mcap_columns(
    stream: IO[bytes],
    schemas: Sequence[tuple[int, str, str, bytes]],
    channels: Sequence[tuple[int, str, int, str]],
    messages: Sequence[ChannelMessages],
    *,
    metadata: Sequence[tuple[str, dict[str, str]]] = (),
    library: str = 'marmotte',
    chunk_bytes: int = CHUNK_BYTES,
    workers: int = 2,
) -> dict[int, int]:
    """Write the file; returns the message count per channel id.

    Args:
        stream: A binary stream opened for writing at offset 0.
        schemas: (id ≥ 1, name, encoding, data) of each schema.
        channels: (id, topic, schema id, message encoding) of each channel.
        messages: Each channel's messages (see ``ChannelMessages``).
        metadata: (name, key-value strings) records.
        library: The header's library field.
        chunk_bytes: Uncompressed records per chunk, about.
        workers: Threads compressing chunks.
    """
    from mcap.opcode import Opcode
    from mcap.records import Channel, DataEnd, Header, Metadata, MetadataIndex, Schema, Statistics

    schema_records = [Schema(id=i, name=n, encoding=e, data=d) for i, n, e, d in schemas]
    channel_records = [
        Channel(id=i, topic=t, message_encoding=enc, schema_id=s, metadata={})
        for i, t, s, enc in channels
    ]
    out = _Output(stream)
    out.raw(MAGIC)
    for record in (Header(profile='', library=library), *schema_records, *channel_records):
        record.write(out.builder)  # one write, as the header's section
    out.raw(out.builder.end())
    metadata_indexes = [
        MetadataIndex(*out.record(Metadata(name=name, metadata=dict(values))), name=name)
        for name, values in metadata
    ]
    m = _sorted_messages(messages)
    payloads = [np.frombuffer(c.payload, np.uint8) for c in messages]  # views, not copies
    chunk_indexes = _write_chunks(out, m, payloads, chunk_bytes, workers)
    out.record(DataEnd(data_section_crc=0))

    counts = {c.id: 0 for c in channel_records}
    ids, n = np.unique(m.channel, return_counts=True)
    counts.update(dict(zip(ids.tolist(), n.tolist(), strict=True)))
    statistics = Statistics(
        message_count=len(m.log_time), schema_count=len(schema_records),
        channel_count=len(channel_records), attachment_count=0,
        metadata_count=len(metadata_indexes), chunk_count=len(chunk_indexes),
        message_start_time=int(m.log_time.min()) if len(m.log_time) else 0,
        message_end_time=int(m.log_time.max()) if len(m.log_time) else 0,
        channel_message_counts=counts,
    )  # fmt: skip
    _write_summary(out, [
        (Opcode.SCHEMA, schema_records), (Opcode.CHANNEL, channel_records),
        (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, chunk_indexes),
        (Opcode.METADATA_INDEX, metadata_indexes),
    ])  # fmt: skip
    return counts


__all__ = ['CHUNK_BYTES', 'ChannelMessages', 'write_mcap_columns']
