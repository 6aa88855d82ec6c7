"""Read a log into streams: whole (``read_pass``) or chunk by chunk (``iter_stream_pieces``)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path

from ingest.damage import Notice
from ingest.decode import ChannelDecoder
from ingest.errors import IngestError
from ingest.log_layout import Layout
from ingest.raw_messages import ChannelInfo
from ingest.sniff import LogReader, open_log
from ingest.stream import Pass, Stream, StreamSource, TimeBasis
from ingest.typesystem import TypeRegistry


class _Decoders:
    """One decoder per channel, created on first use; failures remembered per channel."""

    def __init__(self, reader: LogReader, types: Iterable[Path | str]) -> None:
        self.reader = reader
        self.registry = TypeRegistry(reader.path, types)
        self._cache: dict[int, ChannelDecoder | IngestError] = {}

    def get(self, channel: ChannelInfo) -> ChannelDecoder:
        item = self._cache.get(channel.id)
        if item is None:
            try:
                item = ChannelDecoder(self.reader.path, channel, self.registry)
            except IngestError as err:
                item = err
            self._cache[channel.id] = item
        if isinstance(item, IngestError):
            raise item
        return item


def iter_stream_pieces(
    reader: LogReader,
    topics: Sequence[str] | None = None,
    fields: Mapping[str, Sequence[str] | None] | Sequence[str] | None = None,
    *,
    start_ns: int | None = None,
    stop_ns: int | None = None,
    types: Iterable[Path | str] = (),
    skip_undecodable: bool = False,
) -> Iterator[Stream]:
    """Decode a log chunk by chunk, yielding one partial stream per channel and chunk.

    Memory stays flat however long the log is: only one chunk's columns are alive at a time
    unless the caller keeps them.

    Args:
        reader: An open reader (``open_log``).
        topics: Topics to read (all when ``None``).
        fields: Field paths per topic (a mapping), or one list for every topic; ``None`` for
            all leaves.
        start_ns: Inclusive start of the log-time window, integer ns.
        stop_ns: Exclusive end of the log-time window, integer ns.
        types: User-supplied ``.msg``/``.idl`` files or directories.
        skip_undecodable: Turn a channel that cannot be decoded into a warning instead of an
            error (used when reading every topic).

    Yields:
        Partial streams, named by topic, indexed by log time.

    Raises:
        MissingTypeError: If a requested topic's type has no definition.
        FieldError: If a requested field does not exist.
    """
    own = getattr(reader, 'iter_streams', None)
    if own is not None:  # a reader that decodes as it reads (parameter tables)
        yield from own(topics, fields, start_ns, stop_ns)
        return
    decoders = _Decoders(reader, types)
    failed: set[int] = set()
    for batch in reader.iter_batches(topics, start_ns, stop_ns):
        channel = batch.channel
        if channel.id in failed:
            continue
        wanted = fields.get(channel.topic) if isinstance(fields, Mapping) else fields
        try:
            decoder = decoders.get(channel)
            decoded = decoder.decode(batch, wanted)
        except IngestError as err:
            if not skip_undecodable:
                raise
            failed.add(channel.id)
            reader.warnings.append(
                Notice(reader.path, f'topic {channel.topic!r} not decoded: {err}')
            )
            continue
        source = StreamSource(
            reader.path, reader.format_name, channel.topic, decoder.msgtype, channel.encoding
        )
        yield Stream.from_columns(
            channel.topic,
            batch.log_time_ns,
            decoded.columns,
            source,
            publish_time_ns=batch.publish_time_ns,
            header_stamp_ns=decoded.header_stamp_ns,
            frame_ids=decoded.frame_ids,
        )


def read_pass(
    path: Path | str,
    topics: Sequence[str] | None = None,
    fields: Mapping[str, Sequence[str] | None] | Sequence[str] | None = None,
    *,
    time_basis: TimeBasis = TimeBasis.LOG,
    start_ns: int | None = None,
    stop_ns: int | None = None,
    types: Iterable[Path | str] = (),
    strict: bool = False,
    layouts: Layout | None = None,
) -> Pass:
    """Read a whole log into a ``Pass`` of streams, one per topic.

    Args:
        path: An MCAP file, a ROS 1 bag, or a ROS 2 bag (directory or storage file).
        topics: Topics to read (all when ``None``: undecodable ones become warnings).
        fields: Field paths per topic, or one list for all topics (all leaves when ``None``).
        time_basis: What each stream's ``t_ns`` is.
        start_ns: Inclusive start of the log-time window, integer ns.
        stop_ns: Exclusive end of the log-time window, integer ns.
        types: User-supplied ``.msg``/``.idl`` files or directories.
        strict: Raise on the first damage instead of salvaging it.
        layouts: The layout of a file of CCSDS space packets or of a parameter table.

    Returns:
        The pass, with the reader's warnings (damage, count mismatches).

    Example:
        >>> from tests.conftest import data_path
        >>> p = read_pass(data_path('rosbag1', 'inorbit', 'fake_sensors_sample.bag'), ['/my_magnetic_field'])
        >>> p['/my_magnetic_field']['magnetic_field.x'][:2].tolist()
        [1.4, 1.4]
    """
    with open_log(path, strict=strict, layouts=layouts) as reader:
        pieces: dict[str, list[Stream]] = {}
        for piece in iter_stream_pieces(
            reader,
            topics,
            fields,
            start_ns=start_ns,
            stop_ns=stop_ns,
            types=types,
            skip_undecodable=topics is None,
        ):
            pieces.setdefault(piece.name, []).append(piece)
        streams: dict[str, Stream] = {}
        for name, parts in pieces.items():
            stream = Stream.concatenate(parts)
            if time_basis is not TimeBasis.LOG:
                stream = stream.with_time_basis(time_basis)
            streams[name] = stream
        check = getattr(reader, 'check_counts', None)
        if check is not None and start_ns is None and stop_ns is None and topics is None:
            check({name: len(s) for name, s in streams.items()})
        return Pass(reader.path, reader.format_name, streams, list(reader.warnings))


__all__ = ['iter_stream_pieces', 'read_pass']
