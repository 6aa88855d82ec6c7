"""``convert``: a log into MCAP, a ROS 1 bag or a ROS 2 bag, packets and tables into MCAP.

Between MCAP, ROS 1 bags and ROS 2 bags (sqlite3 or mcap storage), and from CCSDS packets or
parameter tables into MCAP, so that any of them opens in Foxglove.

Messages keep their bytes where the target holds the source's encoding (CDR into MCAP or a
ROS 2 bag, ROS 1 into MCAP or a ROS 1 bag) and are converted by rosbags otherwise (CDR ⇄ ROS 1,
with ``std_msgs/Header``'s ``seq`` dropped or set to 0, as rosbags does). ROS bags hold one time
per message: the log time. A channel a target cannot hold (protobuf or JSON into a ROS bag) is
refused, named, before anything is written. Decoded packets and table parameters go into MCAP
as JSON messages with a JSON schema, one channel per APID or parameter.

The types of a conversion come from the log (its embedded definitions), the user's ``types``,
then rosbags' bundled ROS 2 store; standard types are taken from the bundled ROS 2 store, so
that a ROS 1 definition's ``Header.seq`` does not leak into CDR.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore

from ingest.atomic import refuse_overwrite_input
from ingest.bag_writers import Record, write_rosbag1, write_rosbag2
from ingest.errors import ConversionError
from ingest.log_layout import Layout
from ingest.log_reader import LogReader
from ingest.mcap_writer import open_mcap_writer
from ingest.raw_messages import ChannelInfo
from ingest.read import read_pass
from ingest.sniff import open_log
from ingest.stream import Stream
from ingest.typesystem import TypeRegistry, type_closure

TARGETS = ('mcap', 'rosbag1', 'rosbag2', 'rosbag2-mcap')
_HOLDS = {'rosbag1': ('cdr', 'ros1'), 'rosbag2': ('cdr', 'ros1'), 'rosbag2-mcap': ('cdr', 'ros1')}


@dataclass(frozen=True)
class Converted:
    """What ``convert_log`` wrote.

    Attributes:
        path: The output.
        target: Its format.
        messages: Messages written.
        channels: Channels written.
        warnings: What the reader had to say of the input (damage salvaged).
    """

    path: Path
    target: str
    messages: int
    channels: int
    warnings: list


def target_of(out: Path, target: str | None) -> str:
    """The target format: given, or from the output's name (``.mcap``, ``.bag``, else a ROS 2 bag).

    Raises:
        ValueError: For a target not in ``TARGETS``.
    """
    if target is None:
        suffix = out.suffix.lower()
        return 'mcap' if suffix == '.mcap' else 'rosbag1' if suffix == '.bag' else 'rosbag2'
    if target not in TARGETS:
        msg = f'expected a target among {", ".join(TARGETS)}, found {target!r}'
        raise ValueError(msg)
    return target


class _Types:
    """A typestore for conversions: bundled ROS 2 definitions, then the log's own."""

    def __init__(self, path: Path, types: Iterable[Path | str]) -> None:
        self.registry = TypeRegistry(path, types)
        self.store = get_typestore(Stores.LATEST)

    def name(self, channel: ChannelInfo) -> str:
        name = self.registry.msgtype(channel)
        fresh = type_closure(self.registry.store.fielddefs, name, self.store.fielddefs)
        if fresh:
            self.store.register(fresh)
        return name


def _check_channels(reader: LogReader, target: str) -> None:
    holds = _HOLDS.get(target)
    for c in reader.channels.values():
        if holds is not None and c.encoding not in holds:
            raise ConversionError(reader.path, c.topic, c.encoding, c.schema_name, target)


def _records(reader: LogReader, types: _Types) -> Iterator[Record]:
    """Every message as (topic, ROS 2 type, log time, CDR bytes), in file order."""
    names: dict[int, str] = {}
    for batch in reader.iter_batches():
        c = batch.channel
        if c.id not in names:
            names[c.id] = types.name(c)
        name = names[c.id]
        for t, data in zip(
            batch.log_time_ns.tolist(), (batch.message(i) for i in range(len(batch))), strict=True
        ):
            yield (
                c.topic,
                name,
                t,
                (data if c.encoding == 'cdr' else types.store.ros1_to_cdr(data, name)),
            )


def _to_mcap(reader: LogReader, out: Path) -> tuple[int, int]:
    encodings = {c.encoding for c in reader.channels.values()}
    profile = 'ros2' if encodings == {'cdr'} else 'ros1' if encodings == {'ros1'} else ''
    count = 0
    with open_mcap_writer(out, profile=profile) as writer:
        ids: dict[int, int] = {}
        for batch in reader.iter_batches():
            c = batch.channel
            if c.id not in ids:
                ids[c.id] = writer.add_channel(
                    c.topic, c.schema_name, c.schema_data, schema_encoding=c.schema_encoding,
                    message_encoding=c.encoding, metadata=dict(c.metadata),
                )  # fmt: skip
            for i, (t, p) in enumerate(
                zip(batch.log_time_ns.tolist(), batch.publish_time_ns.tolist(), strict=True)
            ):
                writer.add_message(ids[c.id], t, batch.message(i), p)
            count += len(batch)
    return count, len(ids)


def _json_schema(stream: Stream) -> dict:
    props = {}
    for key, col in stream.columns.items():
        kind = 'number' if np.asarray(col).dtype.kind in 'uif' else 'string'
        shape = np.asarray(col).shape
        props[key] = (
            {'type': 'array', 'items': {'type': kind}} if len(shape) > 1 else {'type': kind}
        )
    return {'type': 'object', 'properties': props}


def _decoded_to_mcap(path: Path, layouts: Layout, out: Path) -> tuple[int, int, list]:
    """Packets or a table: decoded streams as JSON messages, one channel each."""
    p = read_pass(path, layouts=layouts)
    count = 0
    with open_mcap_writer(out, profile='') as writer:
        for name, s in sorted(p.streams.items()):
            cid = writer.add_channel(
                name, f'marmotte/{s.source.msgtype}', json.dumps(_json_schema(s)),
                schema_encoding='jsonschema', message_encoding='json',
            )  # fmt: skip
            cols = {k: np.asarray(v).tolist() for k, v in s.columns.items()}
            for i, t in enumerate(s.t_ns.tolist()):
                row = {k: v[i] for k, v in cols.items()}
                writer.add_message(cid, t, json.dumps(row).encode())
            count += len(s)
    return count, len(p.streams), list(p.warnings)


def convert_log(
    path: Path | str,
    out: Path | str,
    *,
    target: str | None = None,
    layouts: Layout | None = None,
    types: Iterable[Path | str] = (),
) -> Converted:
    """Write the log ``path`` as ``out`` in ``target`` (see the module).

    Raises:
        ConversionError: A channel the target cannot hold, named.
        ValueError: An output that is the input, or that exists (a ROS 2 bag directory).
    """
    path, out = Path(path), Path(out)
    refuse_overwrite_input(out, [path])
    kind = target_of(out, target)
    with open_log(path, layouts=layouts) as reader:
        if reader.format_name in ('ccsds', 'table'):
            if kind != 'mcap':
                raise ConversionError(path, '*', reader.format_name, 'decoded values', kind)
            reader_warnings = None
        else:
            _check_channels(reader, kind)
            if kind == 'mcap':
                count, channels = _to_mcap(reader, out)
            else:
                types_ = _Types(reader.path, types)
                counted = _Counted(_records(reader, types_))
                if kind == 'rosbag1':
                    write_rosbag1(out, counted, store=types_.store)
                else:
                    storage = 'mcap' if kind == 'rosbag2-mcap' else 'sqlite3'
                    write_rosbag2(out, counted, store=types_.store, storage=storage)
                count, channels = counted.count, len(counted.topics)
            reader_warnings = list(reader.warnings)
    if reader_warnings is None:
        count, channels, reader_warnings = _decoded_to_mcap(path, layouts, out)
    return Converted(out, kind, count, channels, reader_warnings)


class _Counted:
    """An iterable of records that counts what went through it."""

    def __init__(self, records: Iterator[Record]) -> None:
        self._records = records
        self.count = 0
        self.topics: set[str] = set()

    def __iter__(self) -> Iterator[Record]:
        for r in self._records:
            self.count += 1
            self.topics.add(r[0])
            yield r


__all__ = ['TARGETS', 'Converted', 'convert_log', 'target_of']
