"""ROS 2 bags: sqlite3 and mcap storage, metadata versions 4–8, split bags, no metadata.yaml.

Topics are paired by name between ``metadata.yaml`` and the storage files, never by QoS text
(rosbags 0.11.9 pairs on the parsed QoS profiles and silently yields nothing when the two
spell them differently). What was read is checked against the counts the metadata (or, with
no metadata, the storage itself) declares; a difference becomes a warning.
"""

from __future__ import annotations

import shutil
import sqlite3
import tempfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml
import zstandard

from ingest.damage import Damage, Notice
from ingest.errors import FormatError
from ingest.log_reader import LogReader
from ingest.mcap_reader import McapReader
from ingest.raw_messages import ChannelInfo, RawBatch

SQLITE_MAGIC = b'SQLite format 3\x00'
_BATCH = 20_000


@dataclass(frozen=True)
class _Topic:
    name: str
    msgtype: str
    serialization_format: str


class Rosbag2Reader(LogReader):
    """Reader of one ROS 2 bag (a directory) or one bare storage file (``.db3``/``.mcap``).

    Args:
        path: The bag directory, or a storage file.
        strict: Raise on the first damage instead of salvaging.

    Raises:
        FormatError: If the metadata is malformed, a topic's serialization format is not
            ``cdr``, or the directory holds no storage file.
    """

    format_name = 'rosbag2'

    def __init__(self, path: Path | str, *, strict: bool = False) -> None:
        self.path = Path(path)
        self.strict = strict
        self.warnings: list[Damage | Notice] = []
        self.metadata: dict | None = None
        self._tmp: Path | None = None
        if self.path.is_dir():
            meta = self.path / 'metadata.yaml'
            if meta.exists():
                self.metadata = self._load_metadata(meta)
                files = [self.path / p for p in self.metadata.get('relative_file_paths', [])]
                files = self._decompressed(files)
            else:
                files = sorted(
                    [*self.path.glob('*.db3'), *self.path.glob('*.mcap')],
                    key=lambda p: (_split_index(p), p.name),
                )
                self.warnings.append(
                    Notice(
                        self.path,
                        'no metadata.yaml; reading the storage files found in the directory',
                    )
                )
            if not files:
                raise FormatError(
                    self.path, None, 'a metadata.yaml or .db3/.mcap storage files', 'neither'
                )
        else:
            files = [self.path]
        missing = [f for f in files if not f.exists()]
        if missing:
            raise FormatError(
                missing[0], None, 'a storage file listed in metadata.yaml', 'no such file'
            )
        self.files = files
        self._channels: dict[int, ChannelInfo] = {}
        self._by_key: dict[tuple[str, str], int] = {}
        self._storage_counts: dict[str, int] = {}
        self._mcaps: dict[Path, McapReader] = {}
        for file in files:
            self._open_storage(file)
        self._check_serialization()

    # ------------------------------------------------------------------ setup
    def _load_metadata(self, meta: Path) -> dict:
        try:
            doc = yaml.safe_load(meta.read_text(encoding='utf-8'))
        except yaml.YAMLError as err:
            line = getattr(getattr(err, 'problem_mark', None), 'line', None)
            where = f'line {line + 1}: ' if line is not None else ''
            raise FormatError(meta, None, f'{where}YAML', str(err)) from err
        info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
        if not isinstance(info, dict):
            raise FormatError(
                meta, None, 'a rosbag2_bagfile_information mapping', type(doc).__name__
            )
        version = info.get('version')
        if not isinstance(version, int) or not 1 <= version <= 9:
            raise FormatError(meta, None, 'version 1 to 9', repr(version))
        return info

    def _decompressed(self, files: list[Path]) -> list[Path]:
        assert self.metadata is not None
        mode = str(self.metadata.get('compression_mode', '') or '').upper()
        fmt = str(self.metadata.get('compression_format', '') or '')
        if mode != 'FILE':
            return files
        if fmt != 'zstd':
            raise FormatError(
                self.path / 'metadata.yaml', None, 'compression_format zstd', repr(fmt)
            )
        self._tmp = Path(tempfile.mkdtemp(prefix='marmotte-rosbag2-'))
        out = []
        for file in files:
            target = self._tmp / file.name.removesuffix('.zstd')
            with file.open('rb') as src, target.open('wb') as dst:
                zstandard.ZstdDecompressor().copy_stream(src, dst)
            out.append(target)
        return out

    def _channel_id(
        self,
        topic: str,
        msgtype: str,
        encoding: str,
        schema_encoding: str,
        schema: bytes,
        meta: dict,
    ) -> int:
        key = (topic, msgtype)
        if key in self._by_key:
            cid = self._by_key[key]
            old = self._channels[cid]
            if not old.schema_data and schema:
                self._channels[cid] = ChannelInfo(
                    cid, topic, encoding, msgtype, schema_encoding, schema, meta
                )
            return cid
        cid = len(self._by_key) + 1
        self._by_key[key] = cid
        self._channels[cid] = ChannelInfo(
            cid, topic, encoding, msgtype, schema_encoding, schema, meta
        )
        return cid

    def _open_storage(self, file: Path) -> None:
        with file.open('rb') as f:
            head = f.read(16)
        if head == SQLITE_MAGIC:
            self._open_sqlite(file)
        elif head[:8] == b'\x89MCAP0\r\n':
            reader = McapReader(file, strict=self.strict)
            self._mcaps[file] = reader
            for chan in reader.channels.values():
                self._channel_id(
                    chan.topic,
                    chan.schema_name,
                    chan.encoding,
                    chan.schema_encoding,
                    chan.schema_data,
                    chan.metadata,
                )
            stats = reader.statistics
            if stats is not None:
                for cid, n in stats.channel_message_counts.items():
                    topic = reader.channels[cid].topic if cid in reader.channels else None
                    if topic is not None:
                        self._storage_counts[topic] = self._storage_counts.get(topic, 0) + n
        else:
            raise FormatError(file, 0, 'an sqlite3 or mcap storage file', repr(head[:8]))

    def _connect(self, file: Path) -> sqlite3.Connection:
        return sqlite3.connect(f'file:{file}?mode=ro&immutable=1', uri=True)

    def _open_sqlite(self, file: Path) -> None:
        try:
            with self._connect(file) as db:
                tables = {
                    r[0] for r in db.execute("select name from sqlite_master where type='table'")
                }
                if not {'topics', 'messages'} <= tables:
                    raise FormatError(
                        file,
                        None,
                        'rosbag2 tables topics and messages',
                        ', '.join(sorted(tables)) or 'no tables',
                    )
                defs: dict[str, tuple[str, bytes]] = {}
                if 'message_definitions' in tables:
                    for typ, enc, text in db.execute(
                        'select topic_type, encoding, encoded_message_definition from message_definitions'
                    ):
                        if text:
                            defs[typ] = (enc, text.encode('utf-8'))
                counts = dict(
                    db.execute(
                        'select topic_id, count(*) from messages group by topic_id'
                    ).fetchall()
                )
                for tid, name, typ, ser in db.execute(
                    'select id, name, type, serialization_format from topics'
                ):
                    enc, schema = defs.get(typ, ('', b''))
                    self._channel_id(name, typ, ser, enc, schema, {})
                    self._storage_counts[name] = self._storage_counts.get(name, 0) + int(
                        counts.get(tid, 0)
                    )
        except (sqlite3.Error, UnicodeDecodeError, ValueError, OverflowError) as err:
            raise FormatError(file, None, 'an sqlite3 rosbag2 storage file', str(err)) from err

    def _check_serialization(self) -> None:
        topics = []
        if self.metadata is not None:
            for entry in self.metadata.get('topics_with_message_count', []) or []:
                tm = entry.get('topic_metadata', {})
                topics.append(
                    _Topic(
                        tm.get('name', ''), tm.get('type', ''), tm.get('serialization_format', '')
                    )
                )
        for chan in self._channels.values():
            topics.append(_Topic(chan.topic, chan.schema_name, chan.encoding))
        for topic in topics:
            if topic.serialization_format not in ('cdr',):
                where = self.path / 'metadata.yaml' if self.metadata is not None else self.files[0]
                raise FormatError(
                    where,
                    None,
                    f'serialization format cdr for topic {topic.name!r}',
                    repr(topic.serialization_format),
                )

    # ------------------------------------------------------------------ public
    def close(self) -> None:
        """Close the storage files and remove decompressed copies."""
        for reader in self._mcaps.values():
            reader.close()
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)

    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """Topics by our id (one per topic and type across all files)."""
        return dict(self._channels)

    @property
    def expected_counts(self) -> dict[str, int]:
        """Message count per topic as the metadata declares it (the storage's without metadata)."""
        if self.metadata is not None:
            out: dict[str, int] = {}
            for entry in self.metadata.get('topics_with_message_count', []) or []:
                name = entry.get('topic_metadata', {}).get('name', '')
                out[name] = out.get(name, 0) + int(entry.get('message_count', 0))
            return out
        return dict(self._storage_counts)

    @property
    def declared_duration_ns(self) -> int | None:
        """``duration.nanoseconds`` from the metadata, if any."""
        if self.metadata is None:
            return None
        return int(self.metadata.get('duration', {}).get('nanoseconds', 0))

    def iter_batches(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[RawBatch]:
        """Yield undecoded messages file by file, in batches per topic.

        Args:
            topics: Topics to keep (all when ``None``).
            start_ns: Inclusive start of the log-time window, integer ns.
            stop_ns: Exclusive end of the log-time window, integer ns.

        Yields:
            Batches, rows in recording order.
        """
        wanted = None if topics is None else set(topics)
        for file in self.files:
            if file in self._mcaps:
                reader = self._mcaps[file]
                for batch in reader.iter_batches(wanted, start_ns, stop_ns):
                    cid = self._by_key[(batch.channel.topic, batch.channel.schema_name)]
                    yield RawBatch(
                        self._channels[cid],
                        batch.log_time_ns,
                        batch.publish_time_ns,
                        batch.sequence,
                        batch.buffer,
                        batch.offsets,
                        batch.sizes,
                    )
            else:
                yield from self._sqlite_batches(file, wanted, start_ns, stop_ns)

    def _sqlite_batches(
        self, file: Path, wanted: set[str] | None, start_ns: int | None, stop_ns: int | None
    ) -> Iterator[RawBatch]:
        sql = 'select m.topic_id, m.timestamp, m.data, t.name, t.type from messages m join topics t on t.id = m.topic_id'
        cond = []
        args: list[int] = []
        if start_ns is not None:
            cond.append('m.timestamp >= ?')
            args.append(start_ns)
        if stop_ns is not None:
            cond.append('m.timestamp < ?')
            args.append(stop_ns)
        if cond:
            sql += ' where ' + ' and '.join(cond)
        sql += ' order by m.id'  # insertion (recording) order
        pending: dict[int, tuple[list[int], list[bytes]]] = {}

        def flush(cid: int) -> RawBatch:
            times, datas = pending.pop(cid)
            return RawBatch.from_messages(
                self._channels[cid], times, times, [0] * len(times), datas
            )

        try:
            with self._connect(file) as db:
                for _tid, stamp, data, name, typ in db.execute(sql, args):
                    if wanted is not None and name not in wanted:
                        continue
                    cid = self._by_key[(name, typ)]
                    times, datas = pending.setdefault(cid, ([], []))
                    times.append(int(stamp))
                    datas.append(bytes(data))
                    if len(times) >= _BATCH:
                        yield flush(cid)
        except (sqlite3.Error, UnicodeDecodeError, ValueError, OverflowError) as err:
            if self.strict:
                raise FormatError(file, None, 'readable sqlite3 messages', str(err)) from err
            self.warnings.append(
                Damage(file, 0, f'sqlite3 read failed ({err})', 'the messages after that point')
            )
        for cid in list(pending):
            yield flush(cid)

    def check_counts(self, read_counts: dict[str, int]) -> list[Notice]:
        """Compare counts read per topic with the declared ones; return (and keep) the differences."""
        notes = []
        for topic, expected in self.expected_counts.items():
            got = read_counts.get(topic, 0)
            if got != expected:
                notes.append(
                    Notice(
                        self.path,
                        f'topic {topic!r}: metadata declares {expected} messages, read {got}',
                    )
                )
        self.warnings.extend(notes)
        return notes


def _split_index(path: Path) -> int:
    stem = path.stem
    tail = stem.rsplit('_', 1)[-1]
    return int(tail) if tail.isdigit() else 0


def count_by_topic(batches: Iterable[RawBatch]) -> dict[str, int]:
    """Count messages per topic over batches."""
    out: dict[str, int] = {}
    for batch in batches:
        out[batch.channel.topic] = out.get(batch.channel.topic, 0) + len(batch)
    return out


__all__ = ['Rosbag2Reader', 'count_by_topic']
