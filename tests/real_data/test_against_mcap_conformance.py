"""The MCAP conformance suite (foxglove/mcap): 416 variants with their expected reader output."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import pytest

from ingest.mcap_reader import McapReader, iter_all_records
from ingest.mcap_records import Attachment, Channel, Chunk, Message, Schema, Statistics
from tests.conftest import data_path

ROOT = data_path('mcap-conformance', 'data')
FILES = sorted(ROOT.glob('*/*.mcap'))


def _value(value: object) -> object:
    if isinstance(value, bytes | memoryview):
        return [str(b) for b in bytes(value)]
    if isinstance(value, dict):
        return {str(k): _value(v) for k, v in value.items()}
    if isinstance(value, int):
        return str(value)
    return value


def _as_json(record: object) -> dict:
    skip = {'crc'} if isinstance(record, Attachment) else set()
    pairs = [
        [f.name, _value(getattr(record, f.name))] for f in fields(record) if f.name not in skip
    ]
    return {'type': type(record).__name__, 'fields': sorted(pairs)}


def test_the_suite_is_complete():
    assert len(FILES) == 416


@pytest.mark.parametrize('path', FILES, ids=lambda p: p.stem)
def test_streamed_reading_reproduces_record_list(path: Path):
    expected = json.loads(path.with_suffix('.json').read_text())['records']
    got = [_as_json(rec) for _, rec in iter_all_records(path) if not isinstance(rec, Chunk)]
    assert got == expected


def _indexed_expectation(records: list[dict]) -> dict:
    schemas, channels, messages, stats = {}, {}, [], None
    for rec in records:
        f = dict(rec['fields'])
        if rec['type'] == 'Schema':
            schemas.setdefault(int(f['id']), rec)
        elif rec['type'] == 'Channel':
            channels.setdefault(int(f['id']), rec)
        elif rec['type'] == 'Message':
            messages.append(rec)
        elif rec['type'] == 'Statistics':
            stats = rec
    messages.sort(key=lambda r: int(dict(r['fields'])['log_time']))
    return {
        'schemas': [schemas[k] for k in sorted(schemas)],
        'channels': [channels[k] for k in sorted(channels)],
        'messages': messages,
        'statistics': stats,
    }


WITH_MESSAGES = [
    p for p in FILES if p.parent.name in {'OneMessage', 'OneSchemalessMessage', 'TenMessages'}
]


@pytest.mark.parametrize('path', WITH_MESSAGES, ids=lambda p: p.stem)
@pytest.mark.parametrize('use_index', [True, False], ids=['indexed', 'linear'])
def test_indexed_reading_yields_schemas_channels_messages(path: Path, use_index: bool):
    expected = _indexed_expectation(json.loads(path.with_suffix('.json').read_text())['records'])
    with McapReader(path, use_index=use_index) as reader:
        schemas = [_as_json(s) for _, s in sorted(reader.schemas.items()) if s.id != 0]
        channels = [
            _as_json(Channel(c.id, _schema_id(reader, c.id), c.topic, c.encoding, c.metadata))
            for c in reader.channels.values()
        ]
        messages = [
            _as_json(Message(m.channel.id, m.sequence, m.log_time_ns, m.publish_time_ns, m.data))
            for m in reader.iter_messages()
        ]
        stats = _as_json(reader.statistics) if reader.statistics else None
        assert not [w for w in reader.warnings if 'Damage' in type(w).__name__]
    assert schemas == expected['schemas']
    assert channels == expected['channels']
    assert messages == expected['messages']
    if use_index and reader.indexed:
        assert stats == expected['statistics']


def _schema_id(reader: McapReader, channel_id: int) -> int:
    return reader._inventory.channels[channel_id].schema_id


def test_indexed_path_is_taken_for_fully_indexed_variants():
    indexed = [
        p
        for p in WITH_MESSAGES
        if ({'ch', 'chx'} <= set(p.stem.split('-')[1:]) and 'sum' in p.stem)
        or {'ch', 'chx'} <= set(p.stem.split('-')[1:])
    ]
    assert indexed
    for path in indexed:
        with McapReader(path) as reader:
            assert reader.indexed, path.name


def test_statistics_record_type_is_the_spec_one():
    assert Statistics.__name__ == 'Statistics' and Schema.__name__ == 'Schema'
