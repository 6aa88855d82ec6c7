"""MCAP record types and their parsing from bytes (MCAP specification, version 0).

Field names are the specification's, in snake_case. Parsing reads the fields the
specification defines and ignores any bytes that follow them inside the record, as the
specification asks of readers (forward compatibility; the conformance suite's ``pad``
variants test it).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from enum import IntEnum

MAGIC = b'\x89MCAP0\r\n'


class Opcode(IntEnum):
    """Record opcodes of the MCAP specification."""

    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    MESSAGE_INDEX = 0x07
    CHUNK_INDEX = 0x08
    ATTACHMENT = 0x09
    ATTACHMENT_INDEX = 0x0A
    STATISTICS = 0x0B
    METADATA = 0x0C
    METADATA_INDEX = 0x0D
    SUMMARY_OFFSET = 0x0E
    DATA_END = 0x0F


class RecordError(ValueError):
    """A record's content is shorter than its fields need (offset is within the content)."""

    def __init__(self, what: str, offset: int) -> None:
        self.what = what
        self.offset = offset
        super().__init__(f'{what} at content byte {offset}')


class _Cursor:
    """Little-endian field reader over one record's content."""

    __slots__ = ('buf', 'end', 'kind', 'pos')

    def __init__(self, buf: memoryview | bytes, kind: str) -> None:
        self.buf = buf
        self.pos = 0
        self.end = len(buf)
        self.kind = kind

    def _need(self, n: int) -> None:
        if self.pos + n > self.end:
            what = f'{self.kind} record too short for its fields'
            raise RecordError(what, self.pos)

    def u8(self) -> int:
        self._need(1)
        val = self.buf[self.pos]
        self.pos += 1
        return int(val)

    def u16(self) -> int:
        self._need(2)
        (val,) = struct.unpack_from('<H', self.buf, self.pos)
        self.pos += 2
        return int(val)

    def u32(self) -> int:
        self._need(4)
        (val,) = struct.unpack_from('<I', self.buf, self.pos)
        self.pos += 4
        return int(val)

    def u64(self) -> int:
        self._need(8)
        (val,) = struct.unpack_from('<Q', self.buf, self.pos)
        self.pos += 8
        return int(val)

    def raw(self, n: int) -> bytes:
        self._need(n)
        val = bytes(self.buf[self.pos : self.pos + n])
        self.pos += n
        return val

    def view(self, n: int) -> memoryview | bytes:
        self._need(n)
        val = self.buf[self.pos : self.pos + n]
        self.pos += n
        return val

    def string(self) -> str:
        n = self.u32()
        try:
            return self.raw(n).decode('utf-8')
        except UnicodeDecodeError as err:
            what = f'{self.kind} string is not UTF-8'
            raise RecordError(what, self.pos - n) from err

    def str_map(self) -> dict[str, str]:
        n = self.u32()
        stop = self.pos + n
        self._need(n)
        out: dict[str, str] = {}
        while self.pos < stop:
            key = self.string()
            out[key] = self.string()
        if self.pos != stop:
            what = f'{self.kind} map overruns its length'
            raise RecordError(what, self.pos)
        return out


@dataclass(frozen=True)
class Header:
    """Header record: profile and library."""

    profile: str
    library: str


@dataclass(frozen=True)
class Footer:
    """Footer record: where the summary section starts (0 when there is none)."""

    summary_start: int
    summary_offset_start: int
    summary_crc: int


@dataclass(frozen=True)
class Schema:
    """Schema record: a message type's definition."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    """Channel record: a topic, its message encoding and schema."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class Message:
    """Message record; ``log_time`` and ``publish_time`` are integer nanoseconds."""

    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass(frozen=True)
class Chunk:
    """Chunk record; ``records`` is the compressed inner record stream."""

    message_start_time: int
    message_end_time: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    records: memoryview | bytes


@dataclass(frozen=True)
class MessageIndex:
    """MessageIndex record: (log_time, offset in the uncompressed chunk) pairs for a channel."""

    channel_id: int
    records: list[tuple[int, int]]


@dataclass(frozen=True)
class ChunkIndex:
    """ChunkIndex record: where a chunk is and which message indexes follow it."""

    message_start_time: int
    message_end_time: int
    chunk_start_offset: int
    chunk_length: int
    message_index_offsets: dict[int, int]
    message_index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


@dataclass(frozen=True)
class Attachment:
    """Attachment record."""

    log_time: int
    create_time: int
    name: str
    media_type: str
    data: bytes
    crc: int


@dataclass(frozen=True)
class AttachmentIndex:
    """AttachmentIndex record."""

    offset: int
    length: int
    log_time: int
    create_time: int
    data_size: int
    name: str
    media_type: str


@dataclass(frozen=True)
class Statistics:
    """Statistics record: counts and the message time span of the whole file."""

    message_count: int
    schema_count: int
    channel_count: int
    attachment_count: int
    metadata_count: int
    chunk_count: int
    message_start_time: int
    message_end_time: int
    channel_message_counts: dict[int, int] = field(default_factory=dict)


@dataclass(frozen=True)
class Metadata:
    """Metadata record: a named string map."""

    name: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class MetadataIndex:
    """MetadataIndex record."""

    offset: int
    length: int
    name: str


@dataclass(frozen=True)
class SummaryOffset:
    """SummaryOffset record: where one group of summary records starts."""

    group_opcode: int
    group_start: int
    group_length: int


@dataclass(frozen=True)
class DataEnd:
    """DataEnd record: CRC of the data section (0 when not computed)."""

    data_section_crc: int


Record = (
    Header
    | Footer
    | Schema
    | Channel
    | Message
    | Chunk
    | MessageIndex
    | ChunkIndex
    | Attachment
    | AttachmentIndex
    | Statistics
    | Metadata
    | MetadataIndex
    | SummaryOffset
    | DataEnd
)


def parse_record(opcode: int, content: memoryview | bytes) -> Record | None:
    """Parse one record's content; return ``None`` for an opcode the specification does not define.

    Args:
        opcode: The record's opcode byte.
        content: The record's content (after the 1-byte opcode and the 8-byte length).

    Returns:
        The record, or ``None`` for an unknown opcode (readers skip those).

    Raises:
        RecordError: If the content is shorter than the fields need.
    """
    parser = _PARSERS.get(opcode)
    if parser is None:
        return None
    return parser(_Cursor(content, RECORD_NAMES[opcode]))


def _header(c: _Cursor) -> Header:
    return Header(profile=c.string(), library=c.string())


def _footer(c: _Cursor) -> Footer:
    return Footer(summary_start=c.u64(), summary_offset_start=c.u64(), summary_crc=c.u32())


def _schema(c: _Cursor) -> Schema:
    sid, name, enc = c.u16(), c.string(), c.string()
    return Schema(id=sid, name=name, encoding=enc, data=c.raw(c.u32()))


def _channel(c: _Cursor) -> Channel:
    return Channel(
        id=c.u16(),
        schema_id=c.u16(),
        topic=c.string(),
        message_encoding=c.string(),
        metadata=c.str_map(),
    )


def _message(c: _Cursor) -> Message:
    cid, seq, log_time, pub = c.u16(), c.u32(), c.u64(), c.u64()
    return Message(cid, seq, log_time, pub, c.raw(c.end - c.pos))


def _chunk(c: _Cursor) -> Chunk:
    start, end, usize, ucrc, comp = c.u64(), c.u64(), c.u64(), c.u32(), c.string()
    return Chunk(start, end, usize, ucrc, comp, c.view(c.u64()))


def _message_index(c: _Cursor) -> MessageIndex:
    cid = c.u16()
    n = c.u32()
    if n % 16:
        what = 'MessageIndex array length is not a multiple of 16'
        raise RecordError(what, c.pos - 4)
    body = c.view(n)
    pairs = list(struct.iter_unpack('<QQ', body))
    return MessageIndex(cid, pairs)


def _chunk_index(c: _Cursor) -> ChunkIndex:
    start, end, off, length = c.u64(), c.u64(), c.u64(), c.u64()
    n = c.u32()
    c._need(n)
    if n % 10:
        what = 'ChunkIndex offsets map length is not a multiple of 10'
        raise RecordError(what, c.pos - 4)
    offsets = {cid: o for cid, o in struct.iter_unpack('<HQ', c.view(n))}
    return ChunkIndex(start, end, off, length, offsets, c.u64(), c.string(), c.u64(), c.u64())


def _attachment(c: _Cursor) -> Attachment:
    log_time, create, name, media = c.u64(), c.u64(), c.string(), c.string()
    data = c.raw(c.u64())
    return Attachment(log_time, create, name, media, data, c.u32())


def _attachment_index(c: _Cursor) -> AttachmentIndex:
    return AttachmentIndex(c.u64(), c.u64(), c.u64(), c.u64(), c.u64(), c.string(), c.string())


def _statistics(c: _Cursor) -> Statistics:
    head = (c.u64(), c.u16(), c.u32(), c.u32(), c.u32(), c.u32(), c.u64(), c.u64())
    n = c.u32()
    c._need(n)
    if n % 10:
        what = 'Statistics counts map length is not a multiple of 10'
        raise RecordError(what, c.pos - 4)
    counts = {cid: k for cid, k in struct.iter_unpack('<HQ', c.view(n))}
    return Statistics(*head, channel_message_counts=counts)


def _metadata(c: _Cursor) -> Metadata:
    return Metadata(name=c.string(), metadata=c.str_map())


def _metadata_index(c: _Cursor) -> MetadataIndex:
    return MetadataIndex(offset=c.u64(), length=c.u64(), name=c.string())


def _summary_offset(c: _Cursor) -> SummaryOffset:
    return SummaryOffset(group_opcode=c.u8(), group_start=c.u64(), group_length=c.u64())


def _data_end(c: _Cursor) -> DataEnd:
    return DataEnd(data_section_crc=c.u32())


_PARSERS = {
    Opcode.HEADER: _header,
    Opcode.FOOTER: _footer,
    Opcode.SCHEMA: _schema,
    Opcode.CHANNEL: _channel,
    Opcode.MESSAGE: _message,
    Opcode.CHUNK: _chunk,
    Opcode.MESSAGE_INDEX: _message_index,
    Opcode.CHUNK_INDEX: _chunk_index,
    Opcode.ATTACHMENT: _attachment,
    Opcode.ATTACHMENT_INDEX: _attachment_index,
    Opcode.STATISTICS: _statistics,
    Opcode.METADATA: _metadata,
    Opcode.METADATA_INDEX: _metadata_index,
    Opcode.SUMMARY_OFFSET: _summary_offset,
    Opcode.DATA_END: _data_end,
}
#: Record type names as the specification spells them (``MessageIndex``), by opcode.
RECORD_NAMES = {op: op.name.title().replace('_', '') for op in Opcode}
