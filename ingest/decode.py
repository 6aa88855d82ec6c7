"""Decode a channel's batches into columns: vectorized for fixed layouts, per message otherwise.

The vectorized path (``fixed_columns``) takes CDR and ROS 1 messages whose layout is fixed but
for one string. Everything else (sequences, several strings, JSON, protobuf) goes through a
per-message decoder (rosbags' ``deserialize_cdr``/``deserialize_ros1``, ``json``, the mcap
protobuf decoder) and is flattened into the same dotted-path columns.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Nodetype

from ingest.errors import FieldError, FormatError, MissingTypeError, UnsupportedEncodingError
from ingest.fixed_columns import LayoutMismatch, decode_fixed
from ingest.fixed_layout import FixedLayout, Leaf, NotFixed, Serialization, plan_layout
from ingest.packet_decode import PacketDecoder
from ingest.packet_layout import ApidLayout
from ingest.raw_messages import ChannelInfo, RawBatch
from ingest.typesystem import TypeRegistry

_STAMP = ('header.stamp.sec', 'header.stamp.nanosec')


@dataclass(frozen=True)
class DecodedBatch:
    """Columns of one batch.

    Attributes:
        columns: Values by dotted path, N rows each.
        header_stamp_ns: ``header.stamp`` in int64 ns, or ``None`` when the type has no header.
        frame_ids: Distinct ``header.frame_id`` values in the batch.
    """

    columns: dict[str, NDArray]
    header_stamp_ns: NDArray[np.int64] | None
    frame_ids: tuple[str, ...]


def select_paths(
    available: Sequence[str], requested: Iterable[str] | None, msgtype: str
) -> list[str]:
    """Resolve requested field paths against a type's leaves.

    A request is a leaf (``angular_velocity.x``) or a member (``angular_velocity``), which
    selects all its leaves.

    Raises:
        FieldError: If a request matches no leaf.
    """
    if requested is None:
        return list(available)
    out: list[str] = []
    for req in requested:
        hits = [p for p in available if p == req or p.startswith(req + '.')]
        if not hits:
            raise FieldError(msgtype, req, list(available))
        out.extend(h for h in hits if h not in out)
    return out


class ChannelDecoder:
    """Turns a channel's batches into columns.

    Args:
        path: The log (named in errors).
        channel: The channel.
        registry: The log's message types.

    Raises:
        UnsupportedEncodingError: If the channel's encoding has no decoder.
        MissingTypeError: If a ROS message type has no definition.
    """

    def __init__(self, path: Path, channel: ChannelInfo, registry: TypeRegistry) -> None:
        self.path = path
        self.channel = channel
        self.registry = registry
        self.layout: FixedLayout | None = None
        self.msgtype = channel.schema_name
        self._paths: list[str] | None = None
        self._proto: Any = None
        self._packets: PacketDecoder | None = None
        enc = channel.encoding
        if enc in ('cdr', 'ros1'):
            self.msgtype = registry.msgtype(channel)
            self.serialization = Serialization.CDR if enc == 'cdr' else Serialization.ROS1
            try:
                self.layout = plan_layout(
                    registry.store.fielddefs, self.msgtype, self.serialization
                )
            except NotFixed:
                self.layout = None
            except KeyError as err:
                # a definition that names a type it does not define (a damaged or partial
                # schema; rosbags' parsers differ in what they let through)
                raise MissingTypeError(path, channel.topic, str(err.args[0])) from err
        elif enc == 'json':
            self.serialization = None
        elif enc == 'protobuf':
            self.serialization = None
            self._proto = _protobuf_decoder(path, channel)
        elif enc == 'ccsds':
            self.serialization = None
            self._packets = PacketDecoder(path, ApidLayout.from_json(channel.schema_data)[0])
        else:
            raise UnsupportedEncodingError(path, channel.topic, enc)

    @property
    def vectorized(self) -> bool:
        """True when batches decode without a per-message loop."""
        return self.layout is not None

    def leaf_paths(self, sample: RawBatch | None = None) -> list[str]:
        """The dotted paths this channel's messages flatten to."""
        if self._paths is not None:
            return self._paths
        if self._packets is not None:
            paths = self._packets.leaf_paths
        elif self.layout is not None:
            paths = [leaf.path for leaf in self.layout.leaves]
            if self.layout.string_path:
                paths.append(self.layout.string_path)
        elif self.serialization is not None:
            paths = _type_paths(self.registry.store.fielddefs, self.msgtype)
        elif sample is not None and len(sample):
            paths = list(
                self._decode_generic(sample.select(np.arange(min(len(sample), 16)))).columns
            )
        else:
            return []
        self._paths = paths
        return paths

    def decode(self, batch: RawBatch, fields: Iterable[str] | None = None) -> DecodedBatch:
        """Decode the chosen fields of a batch.

        Args:
            batch: Messages of this channel.
            fields: Field paths or members (all leaves when ``None``).

        Returns:
            The columns.

        Raises:
            FieldError: If a field is not in the type.
            FormatError: If a message does not decode.
        """
        paths = select_paths(self.leaf_paths(batch), fields, self.msgtype)
        if self._packets is not None:
            # the secondary header's time code is the packet's time of validity: its stamp
            return DecodedBatch(self._packets.decode(batch, paths), batch.log_time_ns, ())
        if self.layout is not None:
            try:
                return self._decode_fixed(batch, paths)
            except LayoutMismatch:
                pass  # odd messages: take the careful path for this batch
        decoded = self._decode_generic(batch)
        cols = {p: decoded.columns[p] for p in paths if p in decoded.columns}
        missing = [p for p in paths if p not in decoded.columns]
        for p in missing:
            cols[p] = np.full(len(batch), None, dtype=object)
        return DecodedBatch(cols, decoded.header_stamp_ns, decoded.frame_ids)

    def _decode_fixed(self, batch: RawBatch, paths: list[str]) -> DecodedBatch:
        layout = self.layout
        assert layout is not None
        by_path = {leaf.path: leaf for leaf in layout.leaves}
        want_string = layout.string_path in paths
        leaves: list[Leaf] = [by_path[p] for p in paths if p in by_path]
        has_stamp = all(s in by_path for s in _STAMP)
        extra = [by_path[s] for s in _STAMP if has_stamp and s not in paths]
        frame_ids: tuple[str, ...] = ()
        if want_string:
            cols, strings = decode_fixed(batch, layout, leaves + extra, strings='all')
            assert isinstance(strings, np.ndarray)
            cols[layout.string_path] = strings  # type: ignore[index]
            if layout.string_path == 'header.frame_id':
                frame_ids = tuple(dict.fromkeys(strings.tolist()))
        else:
            mode = 'distinct' if layout.string_path == 'header.frame_id' else 'none'
            cols, distinct = decode_fixed(batch, layout, leaves + extra, strings=mode)
            if isinstance(distinct, tuple):
                frame_ids = distinct
        stamp = None
        if has_stamp:
            stamp = cols[_STAMP[0]].astype(np.int64) * 1_000_000_000 + cols[_STAMP[1]].astype(
                np.int64
            )
            for leaf in extra:
                cols.pop(leaf.path)
        ordered = {p: cols[p] for p in paths if p in cols}
        return DecodedBatch(ordered, stamp, frame_ids)

    # ------------------------------------------------------------ per message
    def _decode_generic(self, batch: RawBatch) -> DecodedBatch:
        rows: list[dict[str, Any]] = []
        enc = self.channel.encoding
        store = self.registry.store
        for i in range(len(batch)):
            raw = batch.message(i)
            try:
                if enc == 'cdr':
                    obj = store.deserialize_cdr(raw, self.msgtype)
                    rows.append(_flatten_obj(obj, store.fielddefs, self.msgtype))
                elif enc == 'ros1':
                    obj = store.deserialize_ros1(raw, self.msgtype)
                    rows.append(_flatten_obj(obj, store.fielddefs, self.msgtype))
                elif enc == 'json':
                    rows.append(_flatten_dict(json.loads(raw)))
                else:
                    rows.append(_flatten_dict(_proto_to_dict(self._proto(raw))))
            except Exception as err:
                raise FormatError(
                    self.path,
                    None,
                    f'a {self.msgtype} message on {self.channel.topic!r}',
                    f'undecodable bytes at log time {int(batch.log_time_ns[i])} ns ({err})',
                ) from err
        cols = _rows_to_columns(rows)
        stamp = None
        if all(s in cols for s in _STAMP):
            stamp = cols[_STAMP[0]].astype(np.int64) * 1_000_000_000 + cols[_STAMP[1]].astype(
                np.int64
            )
        frame_ids: tuple[str, ...] = ()
        if 'header.frame_id' in cols:
            frame_ids = tuple(dict.fromkeys(cols['header.frame_id'].tolist()))
        return DecodedBatch(cols, stamp, frame_ids)


def _type_paths(fielddefs: dict, msgtype: str, prefix: str = '') -> list[str]:
    out = []
    for name, (kind, detail) in fielddefs[msgtype][1]:
        path = f'{prefix}{name}'
        if kind == Nodetype.NAME and detail in fielddefs:
            out.extend(_type_paths(fielddefs, detail, f'{path}.'))
        else:
            out.append(path)
    return out


def _flatten_obj(
    obj: Any, fielddefs: dict, msgtype: str, prefix: str = '', out: dict | None = None
) -> dict:
    out = {} if out is None else out
    for name, (kind, detail) in fielddefs[msgtype][1]:
        path = f'{prefix}{name}'
        value = getattr(obj, name)
        if kind == Nodetype.NAME and detail in fielddefs:
            _flatten_obj(value, fielddefs, detail, f'{path}.', out)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and detail[0][0] == Nodetype.NAME:
            out[path] = [_obj_to_dict(v, fielddefs, detail[0][1]) for v in value]
        else:
            out[path] = value
    return out


def _obj_to_dict(obj: Any, fielddefs: dict, msgtype: str) -> dict:
    if msgtype not in fielddefs:
        return {'sec': obj.sec, 'nanosec': obj.nanosec}
    out: dict[str, Any] = {}
    for name, (kind, detail) in fielddefs[msgtype][1]:
        value = getattr(obj, name)
        if kind == Nodetype.NAME:
            out[name] = _obj_to_dict(value, fielddefs, detail)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and detail[0][0] == Nodetype.NAME:
            out[name] = [_obj_to_dict(v, fielddefs, detail[0][1]) for v in value]
        elif isinstance(value, np.ndarray):
            out[name] = value.tolist()
        else:
            out[name] = value
    return out


def _flatten_dict(value: Any, prefix: str = '', out: dict | None = None) -> dict:
    out = {} if out is None else out
    if isinstance(value, dict):
        for key, inner in value.items():
            _flatten_dict(inner, f'{prefix}{key}.', out)
    else:
        out[prefix[:-1] if prefix else 'value'] = value
    return out


def _rows_to_columns(rows: list[dict[str, Any]]) -> dict[str, NDArray]:
    keys: dict[str, None] = {}
    for row in rows:
        keys.update(dict.fromkeys(row))
    cols: dict[str, NDArray] = {}
    for key in keys:
        values = [row.get(key) for row in rows]
        cols[key] = _as_column(values)
    return cols


def _as_column(values: list[Any]) -> NDArray:
    if values and all(
        isinstance(v, bool | int | float | np.generic) and not isinstance(v, str) for v in values
    ):
        return np.asarray(values)
    if values and all(isinstance(v, np.ndarray) for v in values):
        shapes = {v.shape for v in values}
        if len(shapes) == 1 and values[0].dtype != object:
            return np.stack(values)
    out = np.empty(len(values), dtype=object)
    for i, v in enumerate(values):
        out[i] = v
    return out


def _protobuf_decoder(path: Path, channel: ChannelInfo) -> Any:
    from mcap.records import Schema as McapSchema
    from mcap_protobuf.decoder import DecoderFactory

    schema = McapSchema(
        id=0, name=channel.schema_name, encoding=channel.schema_encoding, data=channel.schema_data
    )
    try:
        decoder = DecoderFactory().decoder_for('protobuf', schema)
    except Exception as err:
        raise FormatError(
            path, None, f'a protobuf FileDescriptorSet for {channel.schema_name}', str(err)
        ) from err
    if decoder is None:
        raise UnsupportedEncodingError(path, channel.topic, f'protobuf/{channel.schema_encoding}')
    return decoder


def _proto_to_dict(message: Any) -> dict:
    """Protobuf message → nested dict by field name (every field, defaults included).

    Well-known types stay structured (a Timestamp gives ``seconds`` and ``nanos``), unlike
    protobuf's JSON mapping, which turns them into strings.
    """
    out: dict[str, Any] = {}
    for fd in message.DESCRIPTOR.fields:
        value = getattr(message, fd.name)
        is_message = fd.message_type is not None
        if is_repeated(fd):
            out[fd.name] = [_proto_to_dict(v) for v in value] if is_message else list(value)
        elif is_message:
            out[fd.name] = _proto_to_dict(value)
        else:
            out[fd.name] = value
    return out


def is_repeated(fd: Any) -> bool:
    """Whether a protobuf field is repeated, on every protobuf the project allows.

    ``FieldDescriptor.is_repeated`` came with protobuf 5; 4.x has only ``label``.
    """
    flag = getattr(fd, 'is_repeated', None)
    if flag is not None:
        return bool(flag() if callable(flag) else flag)
    return fd.label == fd.LABEL_REPEATED


__all__ = ['ChannelDecoder', 'DecodedBatch', 'is_repeated', 'select_paths']
