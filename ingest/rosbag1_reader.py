"""ROS 1 bags (uncompressed, bz2 and lz4 chunks): indexed through rosbags, linear salvage otherwise.

An intact bag is read through ``rosbags.rosbag1.Reader``, which uses the bag's index. A bag
whose index is missing or unreadable (a recording cut short, a copy interrupted) is scanned
record by record from the start; every message of every complete chunk is kept, and a
``Damage`` says where the scan stopped and why. ROS 1 bags carry no publish time: it is set
to the log time.
"""

from __future__ import annotations

import bz2
import struct
from collections.abc import Iterable, Iterator
from pathlib import Path

import lz4.frame
from rosbags.rosbag1 import Reader as Rosbags1Reader
from rosbags.rosbag1 import ReaderError as Rosbags1Error

from ingest.damage import Damage, Notice
from ingest.errors import FormatError, TruncatedError
from ingest.log_reader import LogReader
from ingest.raw_messages import ChannelInfo, RawBatch
from ingest.typesystem import normalize_msgtype

MAGIC = b'#ROSBAG V2.0\n'
_OP_MSG_DATA = 0x02
_OP_BAG_HEADER = 0x03
_OP_CHUNK = 0x05
_OP_CONNECTION = 0x07
_BATCH = 20_000


def _parse_header(raw: bytes) -> dict[str, bytes]:
    fields: dict[str, bytes] = {}
    pos = 0
    while pos + 4 <= len(raw):
        (n,) = struct.unpack_from('<I', raw, pos)
        pos += 4
        if pos + n > len(raw):
            msg = 'record header field overruns the header'
            raise ValueError(msg)
        key, sep, value = raw[pos : pos + n].partition(b'=')
        if not sep:
            msg = 'record header field without "="'
            raise ValueError(msg)
        fields[key.decode('ascii', errors='replace')] = value
        pos += n
    return fields


#: What rosbags raises on a damaged bag: its own errors, and plain ones from inside its parser
#: (asserts, short reads, bad indices or text) — all mean "this part of the bag is damaged".
_BAG_FAILURES = (
    Rosbags1Error, struct.error, ValueError, OSError, EOFError, AssertionError, IndexError,
    KeyError, UnicodeDecodeError, OverflowError,
)  # fmt: skip


class Rosbag1Reader(LogReader):
    """Reader of one ROS 1 bag.

    Args:
        path: The ``.bag`` file.
        strict: Raise on the first damage instead of salvaging.

    Raises:
        FormatError: If the file is empty or not a ROS 1 bag (version 2.0).
    """

    format_name = 'rosbag1'

    def __init__(self, path: Path | str, *, strict: bool = False) -> None:
        self.path = Path(path)
        self.strict = strict
        self.warnings: list[Damage | Notice] = []
        size = self.path.stat().st_size
        with self.path.open('rb') as f:
            head = f.read(len(MAGIC))
        if size == 0:
            raise FormatError(self.path, 0, 'a ROS 1 bag (#ROSBAG V2.0)', 'an empty file')
        if head != MAGIC:
            raise FormatError(self.path, 0, 'the ROS 1 bag magic "#ROSBAG V2.0"', repr(head[:13]))
        self._bag: Rosbags1Reader | None = Rosbags1Reader(self.path)
        self._channels: dict[int, ChannelInfo] = {}
        try:
            self._bag.open()
        except _BAG_FAILURES as err:
            self._bag = None
            if strict:
                raise TruncatedError(self.path, None, 'a readable bag index', str(err)) from err
            self.warnings.append(
                Notice(self.path, f'bag index unreadable ({err}); scanning the bag linearly')
            )
        if self._bag is not None:
            for conn in self._bag.connections:
                self._channels[conn.id] = ChannelInfo(
                    id=conn.id,
                    topic=conn.topic,
                    encoding='ros1',
                    schema_name=normalize_msgtype(conn.msgtype),
                    schema_encoding='ros1msg',
                    schema_data=conn.msgdef.data.encode('utf-8'),
                    metadata={'md5sum': conn.digest},
                )
        else:
            for _ in self._scan(discover_only=True):
                pass

    def close(self) -> None:
        """Close the bag."""
        if self._bag is not None:
            self._bag.close()

    @property
    def indexed(self) -> bool:
        """True when the bag's own index is used."""
        return self._bag is not None

    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """Connections by id, as channels."""
        return dict(self._channels)

    def iter_batches(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[RawBatch]:
        """Yield undecoded messages in batches per connection.

        Args:
            topics: Topics to keep (all when ``None``).
            start_ns: Inclusive start of the log-time window, integer ns.
            stop_ns: Exclusive end of the log-time window, integer ns.

        Yields:
            Batches, rows in the order the bag yields them.
        """
        wanted = None if topics is None else set(topics)
        pending: dict[int, list[tuple[int, bytes]]] = {}

        def flush(cid: int) -> RawBatch | None:
            items = pending.pop(cid, [])
            if not items:
                return None
            times = [t for t, _ in items]
            return RawBatch.from_messages(
                self._channels[cid], times, times, [0] * len(items), [d for _, d in items]
            )

        for cid, t_ns, data in self._iter_raw(wanted, start_ns, stop_ns):
            bucket = pending.setdefault(cid, [])
            bucket.append((t_ns, data))
            if len(bucket) >= _BATCH:
                batch = flush(cid)
                if batch is not None:
                    yield batch
        for cid in list(pending):
            batch = flush(cid)
            if batch is not None:
                yield batch

    def _iter_raw(
        self, wanted: set[str] | None, start_ns: int | None, stop_ns: int | None
    ) -> Iterator[tuple[int, int, bytes]]:
        def keep(t: int) -> bool:
            return (start_ns is None or t >= start_ns) and (stop_ns is None or t < stop_ns)

        if self._bag is not None:
            conns = [c for c in self._bag.connections if wanted is None or c.topic in wanted]
            if not conns:
                return
            try:
                for conn, t_ns, data in self._bag.messages(
                    connections=conns, start=start_ns, stop=stop_ns
                ):
                    yield conn.id, int(t_ns), bytes(data)
            except _BAG_FAILURES as err:
                if self.strict:
                    raise FormatError(self.path, None, 'readable chunks', str(err)) from err
                self.warnings.append(
                    Damage(
                        self.path,
                        0,
                        f'reading through the index failed ({err})',
                        'the messages after that point',
                    )
                )
            return
        for cid, t_ns, data in self._scan():
            info = self._channels.get(cid)
            if info is None or (wanted is not None and info.topic not in wanted):
                continue
            if keep(t_ns):
                yield cid, t_ns, data

    # ------------------------------------------------------------------ linear scan
    def _damage(self, offset: int, what: str, lost: str) -> None:
        if self.strict:
            raise TruncatedError(self.path, offset, 'a complete record', what)
        self.warnings.append(Damage(self.path, offset, what, lost))

    def _scan(self, *, discover_only: bool = False) -> Iterator[tuple[int, int, bytes]]:
        raw = self.path.read_bytes()
        pos = len(MAGIC)
        end = len(raw)
        if not discover_only:
            # The discovery pass already reported the damage; do not report it twice.
            self.warnings = [w for w in self.warnings if not isinstance(w, Damage)]
        while pos < end:
            rec = self._record(raw, pos, end, 'bag')
            if rec is None:
                break
            fields, data, nxt = rec
            op = fields.get('op', b'\xff')[0]
            if op == _OP_CHUNK:
                comp = fields.get('compression', b'none').decode()
                try:
                    inner = _decompress(comp, data)
                except (OSError, ValueError, RuntimeError, EOFError) as err:
                    self._damage(
                        pos, f'{comp} chunk cannot be decompressed ({err})', "the chunk's messages"
                    )
                else:
                    yield from self._scan_records(inner, pos, discover_only)
            elif op == _OP_CONNECTION:
                self._add_connection(fields, data)
            elif op == _OP_MSG_DATA and not discover_only:
                yield from self._message(fields, data)
            pos = nxt

    def _scan_records(
        self, buf: bytes, chunk_pos: int, discover_only: bool
    ) -> Iterator[tuple[int, int, bytes]]:
        pos = 0
        while pos < len(buf):
            rec = self._record(buf, pos, len(buf), f'chunk at byte {chunk_pos}')
            if rec is None:
                return
            fields, data, pos = rec
            op = fields.get('op', b'\xff')[0]
            if op == _OP_CONNECTION:
                self._add_connection(fields, data)
            elif op == _OP_MSG_DATA and not discover_only:
                yield from self._message(fields, data)

    def _record(
        self, buf: bytes, pos: int, end: int, where: str
    ) -> tuple[dict[str, bytes], bytes, int] | None:
        if pos + 4 > end:
            self._damage(
                pos,
                f'{where} ends inside a record header length',
                'the rest of the ' + where.split()[0],
            )
            return None
        (hlen,) = struct.unpack_from('<I', buf, pos)
        if pos + 4 + hlen + 4 > end:
            self._damage(
                pos,
                f'{where} ends inside a record header ({hlen} bytes claimed)',
                'this record and everything after it',
            )
            return None
        try:
            fields = _parse_header(buf[pos + 4 : pos + 4 + hlen])
        except ValueError as err:
            self._damage(
                pos, f'malformed record header ({err})', 'this record and everything after it'
            )
            return None
        (dlen,) = struct.unpack_from('<I', buf, pos + 4 + hlen)
        dstart = pos + 8 + hlen
        if dstart + dlen > end:
            self._damage(
                pos,
                f'{where} ends inside a record ({end - dstart} of {dlen} data bytes present)',
                'this record and everything after it'
                + (' (a chunk: its messages)' if fields.get('op') == b'\x05' else ''),
            )
            return None
        return fields, buf[dstart : dstart + dlen], dstart + dlen

    def _add_connection(self, fields: dict[str, bytes], data: bytes) -> None:
        (cid,) = struct.unpack('<I', fields['conn'])
        if cid in self._channels:
            return
        try:
            conn = _parse_header(data)
        except ValueError:
            return
        self._channels[cid] = ChannelInfo(
            id=cid,
            topic=fields.get('topic', conn.get('topic', b'')).decode(),
            encoding='ros1',
            schema_name=normalize_msgtype(conn.get('type', b'').decode()),
            schema_encoding='ros1msg',
            schema_data=conn.get('message_definition', b''),
            metadata={'md5sum': conn.get('md5sum', b'').decode()},
        )

    def _message(self, fields: dict[str, bytes], data: bytes) -> Iterator[tuple[int, int, bytes]]:
        if 'conn' not in fields or 'time' not in fields or len(fields['time']) != 8:
            return
        (cid,) = struct.unpack('<I', fields['conn'])
        sec, nsec = struct.unpack('<II', fields['time'])
        yield cid, sec * 1_000_000_000 + nsec, data


def _decompress(compression: str, data: bytes) -> bytes:
    if compression == 'none':
        return data
    if compression == 'bz2':
        return bz2.decompress(data)
    if compression == 'lz4':
        return lz4.frame.decompress(data)
    msg = f'unknown chunk compression {compression!r}'
    raise ValueError(msg)


__all__ = ['Rosbag1Reader']
