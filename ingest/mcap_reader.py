"""MCAP reading: indexed when the summary is sound, linear otherwise, with salvage after damage.

The reader parses the file's records itself (``mcap_records``) so that every problem can be
reported with its byte offset, and so that a chunk's messages can be handed on as one byte
buffer with offset arrays (``RawBatch``) for vectorized decoding. Compression is ``zstd``
(zstandard), ``lz4`` (lz4 frame) or none.

Time windows are half-open: ``start_ns`` inclusive, ``stop_ns`` exclusive, integer nanoseconds
of log time.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zstandard
from numpy.typing import NDArray

from ingest.damage import Damage, Notice
from ingest.errors import CrcError, FormatError, TruncatedError
from ingest.log_reader import LogReader
from ingest.mcap_linear import LinearReading
from ingest.mcap_records import (
    MAGIC,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Header,
    Opcode,
    Record,
    RecordError,
    Schema,
    Statistics,
    parse_record,
)
from ingest.mcap_summary import McapSummary, read_summary
from ingest.mcap_walk import (
    RECORD_HEAD,
    count_messages,
    decompress,
    gather_u64,
    iter_all_records,
    uniform_stride,
    window,
)
from ingest.raw_messages import ChannelInfo, RawBatch, RawMessage

#: Threads reading and decompressing chunks ahead of the decoding (two were slower here:
#: the decoding thread then waits for the GIL more than it gains).
PREFETCH_THREADS = 1
# Message record: opcode u8, length u64, channel_id u16, sequence u32, log_time u64,
# publish_time u64, then the data.
_MESSAGE_DATA_OFFSET = 1 + 8 + 2 + 4 + 8 + 8


@dataclass
class _Inventory:
    """Schemas and channels met so far."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    infos: dict[int, ChannelInfo] = field(default_factory=dict)

    def add(self, record: Record) -> None:
        if isinstance(record, Schema):
            self.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            self.channels.setdefault(record.id, record)

    def info(self, channel_id: int) -> ChannelInfo | None:
        info = self.infos.get(channel_id)
        if info is not None:
            return info
        chan = self.channels.get(channel_id)
        if chan is None:
            return None
        schema = self.schemas.get(chan.schema_id)
        info = ChannelInfo(
            id=chan.id,
            topic=chan.topic,
            encoding=chan.message_encoding,
            schema_name=schema.name if schema else '',
            schema_encoding=schema.encoding if schema else '',
            schema_data=schema.data if schema else b'',
            metadata=dict(chan.metadata),
        )
        self.infos[channel_id] = info
        return info


class McapReader(LinearReading, LogReader):
    """Reader of one MCAP file.

    Opening reads the magic and tries the summary; when the summary is absent, its CRC fails or
    it contradicts the data section, the reader says why in ``warnings`` and reads linearly.
    Damage met while reading (a file cut short, a chunk whose CRC fails, a record that overruns
    its container) is salvaged: everything readable is kept and a ``Damage`` is appended to
    ``warnings``. With ``strict=True`` the first damage raises instead.

    Args:
        path: The ``.mcap`` file.
        strict: Raise on the first damage instead of salvaging.
        use_index: Use the summary when it is sound (``False`` forces linear reading).

    Raises:
        FormatError: If the file does not start with the MCAP magic.
    """

    format_name = 'mcap'

    def __init__(self, path: Path | str, *, strict: bool = False, use_index: bool = True) -> None:
        self.path = Path(path)
        self.strict = strict
        self.warnings: list[Damage | Notice] = []
        self._file = self.path.open('rb')
        self._size = self.path.stat().st_size
        head = self._file.read(len(MAGIC))
        if head != MAGIC:
            self._file.close()
            raise FormatError(
                self.path,
                0,
                'the MCAP magic 89 4D 43 41 50 30 0D 0A',
                head.hex(' ') or 'an empty file',
            )
        self.header: Header | None = None
        self.summary: McapSummary | None = (
            read_summary(self.path, self._read_at, self._size, self.warnings) if use_index else None
        )
        self._inventory = _Inventory()
        self._scanned = False
        if self.summary is not None:
            self._inventory.schemas.update(self.summary.schemas)
            self._inventory.channels.update(self.summary.channels)

    # ----------------------------------------------------------------- life cycle
    def close(self) -> None:
        """Close the file."""
        self._file.close()

    @property
    def indexed(self) -> bool:
        """True when messages are located through the summary's chunk indexes."""
        return self.summary is not None

    # ----------------------------------------------------------------- damage
    def _damage(self, offset: int, what: str, lost: str, exc: Exception | None = None) -> None:
        if self.strict:
            if exc is not None:
                raise exc
            raise TruncatedError(self.path, offset, 'a complete record', what)
        self.warnings.append(Damage(self.path, offset, what, lost))

    # ----------------------------------------------------------------- summary
    def _read_at(self, offset: int, size: int) -> bytes:
        # pread keeps no shared file position, so the prefetch thread can read concurrently.
        return os.pread(self._file.fileno(), size, offset)

    # ----------------------------------------------------------------- public API
    @property
    def schemas(self) -> dict[int, Schema]:
        """Schemas by id (a linear file is scanned once to find them)."""
        self._ensure_inventory()
        return dict(self._inventory.schemas)

    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """Channels by id (a linear file is scanned once to find them)."""
        self._ensure_inventory()
        out = {}
        for cid in sorted(self._inventory.channels):
            info = self._inventory.info(cid)
            if info is not None:
                out[cid] = info
        return out

    @property
    def statistics(self) -> Statistics | None:
        """The summary's Statistics record, if the file has a sound summary with one."""
        return self.summary.statistics if self.summary else None

    @property
    def expected_counts(self) -> dict[str, int]:
        """Message count per topic from the Statistics record (empty without one)."""
        stats = self.statistics
        if stats is None:
            return {}
        out: dict[str, int] = {}
        chans = self.channels
        for cid, n in stats.channel_message_counts.items():
            if cid in chans:
                out[chans[cid].topic] = out.get(chans[cid].topic, 0) + n
        return out

    def _ensure_inventory(self) -> None:
        if self._scanned:
            return
        self._scanned = True
        if self.summary is not None and self.summary.channels:
            known = self.summary.schemas
            if all(
                ch.schema_id == 0 or ch.schema_id in known for ch in self.summary.channels.values()
            ):
                return
        # Channels live in the data section (possibly inside chunks): one pass finds them.
        saved = list(self.warnings)
        for _ in self._iter_linear(None, None, None, discover_only=True):
            pass
        self.warnings = saved

    def iter_batches(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[RawBatch]:
        """Yield undecoded messages chunk by chunk, one batch per channel and chunk.

        Args:
            topics: Topics to keep (all when ``None``).
            start_ns: Keep log times at or after this, integer ns (inclusive).
            stop_ns: Keep log times before this, integer ns (exclusive).

        Yields:
            Batches in chunk order; rows within a batch in file order.
        """
        wanted = None if topics is None else set(topics)
        self._ensure_inventory()
        if self.summary is not None:
            yield from self._iter_indexed(wanted, start_ns, stop_ns)
        else:
            yield from self._iter_linear(wanted, start_ns, stop_ns)

    def iter_messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
        *,
        log_time_order: bool = True,
    ) -> Iterator[RawMessage]:
        """Yield undecoded messages one at a time.

        Args:
            topics: Topics to keep (all when ``None``).
            start_ns: Inclusive start of the log-time window, integer ns.
            stop_ns: Exclusive end of the log-time window, integer ns.
            log_time_order: Sort by log time across chunks (stable); otherwise file order.

        Yields:
            Messages.
        """
        if not log_time_order:
            for batch in self.iter_batches(topics, start_ns, stop_ns):
                yield from batch.iter_messages()
            return
        # Chunks may overlap in time: merge each run of overlapping chunks before yielding.
        pending: list[RawMessage] = []
        horizon = -1
        for batch, chunk_start, chunk_end in self._iter_with_spans(topics, start_ns, stop_ns):
            if pending and chunk_start > horizon:
                pending.sort(key=lambda m: m.log_time_ns)
                yield from pending
                pending = []
            pending.extend(batch.iter_messages())
            horizon = max(horizon, chunk_end)
        pending.sort(key=lambda m: m.log_time_ns)
        yield from pending

    def _iter_with_spans(
        self, topics: Iterable[str] | None, start_ns: int | None, stop_ns: int | None
    ) -> Iterator[tuple[RawBatch, int, int]]:
        self._ensure_inventory()
        if self.summary is not None:
            # Sorting by start time makes the overlap merge in iter_messages exact.
            for batch in self._iter_indexed(
                None if topics is None else set(topics), start_ns, stop_ns, by_start_time=True
            ):
                yield batch, int(batch.log_time_ns[0]), int(batch.log_time_ns[-1])
        else:
            # Linear order carries no promise: merge everything.
            for batch in self._iter_linear(
                None if topics is None else set(topics), start_ns, stop_ns
            ):
                yield batch, -1, 2**63 - 1

    # ----------------------------------------------------------------- indexed
    def _iter_indexed(
        self,
        wanted: set[str] | None,
        start_ns: int | None,
        stop_ns: int | None,
        *,
        by_start_time: bool = False,
    ) -> Iterator[RawBatch]:
        assert self.summary is not None
        indexes = list(self.summary.chunk_indexes)
        if by_start_time:
            indexes.sort(key=lambda ci: ci.message_start_time)
        wanted_ids: set[int] | None = None
        if wanted is not None and self.summary.channels:
            wanted_ids = {cid for cid, ch in self.summary.channels.items() if ch.topic in wanted}
        selected = [
            ci
            for ci in indexes
            if not (start_ns is not None and ci.message_end_time < start_ns)
            and not (stop_ns is not None and ci.message_start_time >= stop_ns)
            and not (
                wanted_ids is not None
                and ci.message_index_offsets
                and not (wanted_ids & ci.message_index_offsets.keys())
            )
        ]
        # Read and decompress the next chunks in a thread (zstd, lz4 and crc32 release the GIL)
        # while this one is decoded: on two cores that hides most of the decompression. The
        # chunk's message indexes, which follow it, come in the same read.
        with ThreadPoolExecutor(max_workers=PREFETCH_THREADS) as pool:
            ahead: deque[tuple[ChunkIndex, Future]] = deque()
            todo = iter(selected)
            for ci in todo:
                ahead.append((ci, pool.submit(self._read_chunk_and_indexes, ci)))
                if len(ahead) > PREFETCH_THREADS:
                    break
            while ahead:
                ci, future = ahead.popleft()
                nxt = next(todo, None)
                if nxt is not None:
                    ahead.append((nxt, pool.submit(self._read_chunk_and_indexes, nxt)))
                data, indexes = future.result()
                if data is None:
                    continue
                yield from self._chunk_batches(
                    ci, data, wanted, wanted_ids, start_ns, stop_ns, indexes
                )

    def _read_chunk_and_indexes(self, ci: ChunkIndex) -> tuple[bytes | None, bytes | None]:
        """The chunk decompressed and, when they follow it, its message indexes' bytes."""
        first = min(ci.message_index_offsets.values(), default=-1)
        end = ci.chunk_start_offset + ci.chunk_length
        if first != end or not ci.message_index_length:
            return self._read_chunk_at(ci.chunk_start_offset, ci.chunk_length), None
        raw = self._read_at(ci.chunk_start_offset, ci.chunk_length + ci.message_index_length)
        indexes = raw[ci.chunk_length :]
        return self._read_chunk_at(ci.chunk_start_offset, ci.chunk_length, raw), indexes

    def _chunk_batches(
        self,
        ci: ChunkIndex,
        data: bytes,
        wanted: set[str] | None,
        wanted_ids: set[int] | None,
        start_ns: int | None,
        stop_ns: int | None,
        indexes: bytes | None = None,
    ) -> Iterator[RawBatch]:
        assert self.summary is not None
        inv = self._inventory
        offsets_by_channel: dict[int, NDArray[np.int64]] | None = None
        if ci.message_index_offsets and ci.message_index_length:
            offsets_by_channel = self._read_message_indexes(ci, wanted_ids, indexes)
        if offsets_by_channel is None:
            yield from self._batches_from_walk(
                data, ci.chunk_start_offset, wanted, start_ns, stop_ns
            )
            return
        # Schemas and channels inside the chunk may be missing from the summary.
        if not self.summary.channels:
            self._walk_for_inventory(data, ci.chunk_start_offset)
        for cid, offs in offsets_by_channel.items():
            info = inv.info(cid)
            if info is None or (wanted is not None and info.topic not in wanted):
                continue
            # A message index may point outside its chunk (damage): keep what lies inside,
            # report the rest.
            inside = (offs >= 0) & (offs + _MESSAGE_DATA_OFFSET <= len(data))
            if inside.any():
                ends = (
                    offs[inside]
                    + 9
                    + gather_u64(np.frombuffer(data, dtype=np.uint8), offs[inside] + 1).astype(
                        np.int64
                    )
                )
                whole = np.zeros_like(inside)
                whole[np.flatnonzero(inside)] = (ends >= offs[inside] + _MESSAGE_DATA_OFFSET) & (
                    ends <= len(data)
                )
                inside = whole
            if not inside.all():
                self._damage(
                    ci.chunk_start_offset,
                    f'the message index of channel {cid} points outside its chunk ({int((~inside).sum())} of {inside.size} entries)',
                    'those messages',
                )
                offs = offs[inside]
                if not offs.size:
                    continue
            batch = self._batch_from_offsets(info, data, offs)
            yield from window(batch, start_ns, stop_ns)

    def _read_message_indexes(
        self, ci: ChunkIndex, wanted_ids: set[int] | None, region: bytes | None = None
    ) -> dict[int, NDArray[np.int64]] | None:
        """Each wanted channel's message offsets in the chunk, from its MessageIndex records.

        ``region``: those records' bytes when already read (else they are read here).
        """
        first = min(ci.message_index_offsets.values())
        if region is None:
            region = self._read_at(first, ci.message_index_length)
        if len(region) != ci.message_index_length:
            return None
        out: dict[int, NDArray[np.int64]] = {}
        for cid, off in ci.message_index_offsets.items():
            if wanted_ids is not None and cid not in wanted_ids:
                continue
            rel = off - first
            if rel < 0 or rel + 15 > len(region) or region[rel] != Opcode.MESSAGE_INDEX:
                return None
            (length,) = struct.unpack_from('<Q', region, rel + 1)
            (cid2,) = struct.unpack_from('<H', region, rel + 9)
            (nbytes,) = struct.unpack_from('<I', region, rel + 11)
            if cid2 != cid or nbytes % 16 or rel + 15 + nbytes > len(region) or nbytes + 6 > length:
                return None
            pairs = np.frombuffer(region, dtype='<u8', count=nbytes // 8, offset=rel + 15)
            # File order (offset order) is the recording order; streams sort by time later.
            out[cid] = np.sort(pairs[1::2].astype(np.int64))
        return out

    def _read_chunk_at(self, offset: int, length: int, raw: bytes | None = None) -> bytes | None:
        """The chunk record at ``offset`` decompressed (``raw``: its bytes, when already read)."""
        raw = self._read_at(offset, length) if raw is None else raw[:length]
        if len(raw) < 9:
            self._damage(offset, 'file ends inside a Chunk record', 'the chunk')
            return None
        opcode, rec_len = RECORD_HEAD.unpack_from(raw, 0)
        content = memoryview(raw)[9 : 9 + rec_len]
        if opcode != Opcode.CHUNK or len(content) != rec_len:
            self._damage(
                offset, 'chunk index points at bytes that are not a whole Chunk record', 'the chunk'
            )
            return None
        try:
            chunk = parse_record(Opcode.CHUNK, content)
        except RecordError as err:
            self._damage(offset, f'malformed Chunk record ({err})', 'the chunk')
            return None
        assert isinstance(chunk, Chunk)
        return self._decompress_chunk(chunk, offset)

    def _decompress_chunk(self, chunk: Chunk, offset: int) -> bytes | None:
        try:
            data = decompress(chunk.compression, chunk.records, chunk.uncompressed_size)
        except (zstandard.ZstdError, RuntimeError, ValueError, OverflowError, MemoryError) as err:
            self._damage(
                offset,
                f'chunk ({chunk.compression or "uncompressed"}) cannot be decompressed: {err}',
                'every message of this chunk',
                FormatError(self.path, offset, 'a decompressible chunk', str(err)),
            )
            return None
        if len(data) != chunk.uncompressed_size:
            self._damage(
                offset,
                f'chunk decompresses to {len(data)} bytes, its header says {chunk.uncompressed_size}',
                'every message of this chunk',
                FormatError(
                    self.path,
                    offset,
                    f'{chunk.uncompressed_size} uncompressed bytes',
                    str(len(data)),
                ),
            )
            return None
        if chunk.uncompressed_crc:
            computed = zlib.crc32(data)
            if computed != chunk.uncompressed_crc:
                n = count_messages(data)
                self._damage(
                    offset,
                    f'chunk CRC expected {chunk.uncompressed_crc:#010x}, computed {computed:#010x}',
                    f"the chunk's {n} messages (not used: their bytes cannot be trusted)",
                    CrcError(self.path, offset, 'chunk', chunk.uncompressed_crc, computed),
                )
                return None
        return data

    def _batch_from_offsets(
        self, info: ChannelInfo, data: bytes, record_offsets: NDArray[np.int64]
    ) -> RawBatch:
        buf = np.frombuffer(data, dtype=np.uint8)
        offs = record_offsets
        n = offs.shape[0]
        stride = uniform_stride(offs)
        if (
            stride is not None
            and n
            and int(offs[0]) + stride * (n - 1) + _MESSAGE_DATA_OFFSET <= buf.shape[0]
        ):
            # Records back to back at one size: view the fixed header fields as strided columns.
            rows = np.lib.stride_tricks.as_strided(
                buf[int(offs[0]) :],
                shape=(n, _MESSAGE_DATA_OFFSET),
                strides=(stride, 1),
                writeable=False,
            )
            head = np.ascontiguousarray(rows)
            lengths = head[:, 1:9].copy().view('<u8').reshape(-1).astype(np.int64)
            seq = head[:, 11:15].copy().view('<u4').reshape(-1).astype(np.int64)
            log_t = head[:, 15:23].copy().view('<u8').reshape(-1).astype(np.int64)
            pub_t = head[:, 23:31].copy().view('<u8').reshape(-1).astype(np.int64)
        else:
            lengths = gather_u64(buf, offs + 1).astype(np.int64)
            seq = np.zeros(n, dtype=np.int64)
            if n:
                seq_idx = offs[:, None] + 11 + np.arange(4, dtype=np.int64)
                seq = buf[seq_idx].view('<u4').reshape(-1).astype(np.int64)
            log_t = gather_u64(buf, offs + 15).astype(np.int64)
            pub_t = gather_u64(buf, offs + 23).astype(np.int64)
        return RawBatch(info, log_t, pub_t, seq, buf, offs + _MESSAGE_DATA_OFFSET, lengths - 22)


__all__ = ['DataEnd', 'McapReader', 'McapSummary', 'iter_all_records']
