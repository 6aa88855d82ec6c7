"""Walking inside MCAP chunks and reading a file linearly (no summary, or a damaged one).

``LinearReading`` is a part of ``McapReader``: it walks a decompressed chunk's records
(registering schemas and channels, batching messages) and reads a file record by record from
the start, salvaging what precedes any damage.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator

import numpy as np

from ingest.mcap_records import MAGIC, Chunk, Header, Message, Opcode, RecordError, parse_record
from ingest.mcap_walk import RECORD_HEAD, Overrun, iter_records, record_name, window
from ingest.raw_messages import RawBatch

_LOOSE_FLUSH = 20_000


class LinearReading:
    """Chunk walking and linear reading for ``McapReader`` (uses its file, inventory, damage)."""

    # ----------------------------------------------------------------- walking chunks
    def _walk_for_inventory(self, data: bytes, chunk_offset: int) -> None:
        try:
            for _, _, rec in iter_records(memoryview(data), only=(Opcode.SCHEMA, Opcode.CHANNEL)):
                self._inventory.add(rec)
        except (RecordError, Overrun):
            pass

    def _batches_from_walk(
        self,
        data: bytes,
        chunk_offset: int,
        wanted: set[str] | None,
        start_ns: int | None,
        stop_ns: int | None,
        discover_only: bool = False,
    ) -> Iterator[RawBatch]:
        """Walk a decompressed chunk's records: register schemas/channels, batch the messages."""
        inv = self._inventory
        view = memoryview(data)
        by_channel: dict[int, list[int]] = {}
        pos = 0
        end = len(data)
        head = RECORD_HEAD
        while pos < end:
            if pos + 9 > end:
                self._damage(
                    chunk_offset,
                    f'chunk records end mid-record at chunk byte {pos}',
                    'the rest of the chunk',
                )
                break
            opcode, length = head.unpack_from(view, pos)
            if pos + 9 + length > end:
                self._damage(
                    chunk_offset,
                    f'record at chunk byte {pos} overruns the chunk ({length} bytes claimed)',
                    'the rest of the chunk',
                )
                break
            if opcode == Opcode.MESSAGE:
                if not discover_only and length >= 22:
                    (cid,) = struct.unpack_from('<H', view, pos + 9)
                    by_channel.setdefault(cid, []).append(pos)
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                try:
                    rec = parse_record(opcode, view[pos + 9 : pos + 9 + length])
                except RecordError as err:
                    self._damage(
                        chunk_offset,
                        f'malformed record in chunk at byte {pos} ({err})',
                        'that record',
                    )
                else:
                    assert rec is not None
                    inv.add(rec)
            pos += 9 + length
        for cid, offs in by_channel.items():
            info = inv.info(cid)
            if info is None:
                self._damage(
                    chunk_offset,
                    f'messages on channel {cid}, which no Channel record defines',
                    f'{len(offs)} messages',
                )
                continue
            if wanted is not None and info.topic not in wanted:
                continue
            batch = self._batch_from_offsets(info, data, np.asarray(offs, dtype=np.int64))
            yield from window(batch, start_ns, stop_ns)

    # ----------------------------------------------------------------- linear
    def _iter_linear(
        self,
        wanted: set[str] | None,
        start_ns: int | None,
        stop_ns: int | None,
        *,
        discover_only: bool = False,
    ) -> Iterator[RawBatch]:
        f = self._file
        f.seek(len(MAGIC))
        pos = len(MAGIC)
        size = self._size
        inv = self._inventory
        loose: dict[int, list[Message]] = {}

        def flush(cid: int) -> Iterator[RawBatch]:
            msgs = loose.pop(cid, [])
            info = inv.info(cid)
            if not msgs or info is None:
                return
            if wanted is not None and info.topic not in wanted:
                return
            batch = RawBatch.from_messages(
                info,
                [m.log_time for m in msgs],
                [m.publish_time for m in msgs],
                [m.sequence for m in msgs],
                [m.data for m in msgs],
            )
            yield from window(batch, start_ns, stop_ns)

        ended = False
        while pos < size:
            head = f.read(9)
            if len(head) < 9:
                if head == MAGIC[: len(head)] and pos + len(head) == size and len(head) == 8:
                    break
                self._damage(
                    pos,
                    f'file ends {size - pos} bytes into a record header',
                    'the rest of the file',
                )
                break
            opcode, length = RECORD_HEAD.unpack(head)
            if pos + 9 + length > size:
                name = record_name(opcode)
                self._damage(
                    pos,
                    f'file ends inside a {name} record ({size - pos - 9} of {length} content bytes present)',
                    'this record and everything after it'
                    + (" (the chunk's messages)" if opcode == Opcode.CHUNK else ''),
                )
                break
            if opcode == Opcode.FOOTER:
                ended = True
                break
            if opcode in (
                Opcode.CHUNK,
                Opcode.MESSAGE,
                Opcode.SCHEMA,
                Opcode.CHANNEL,
                Opcode.HEADER,
            ):
                content = f.read(length)
                try:
                    rec = parse_record(opcode, content)
                except RecordError as err:
                    self._damage(
                        pos, f'malformed {record_name(opcode)} record ({err})', 'that record'
                    )
                    rec = None
                if isinstance(rec, Chunk):
                    if not (start_ns is not None and rec.message_end_time < start_ns) and not (
                        stop_ns is not None
                        and rec.message_start_time >= stop_ns
                        and not discover_only
                    ):
                        data = self._decompress_chunk(rec, pos)
                        if data is not None:
                            yield from self._batches_from_walk(
                                data, pos, wanted, start_ns, stop_ns, discover_only
                            )
                elif isinstance(rec, Message):
                    if not discover_only:
                        bucket = loose.setdefault(rec.channel_id, [])
                        bucket.append(rec)
                        if len(bucket) >= _LOOSE_FLUSH:
                            yield from flush(rec.channel_id)
                elif isinstance(rec, Header):
                    self.header = rec
                elif rec is not None:
                    inv.add(rec)
            else:
                f.seek(length, 1)
                if opcode == Opcode.DATA_END:
                    ended = True
                    pos += 9 + length
                    break
            pos += 9 + length
        if not ended and pos >= size:
            self._damage(
                pos,
                'file ends without DataEnd or Footer records (cut short?)',
                'whatever followed byte ' + str(pos),
            )
        for cid in list(loose):
            yield from flush(cid)
