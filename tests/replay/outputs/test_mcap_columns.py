"""The columnar MCAP writer against the ``mcap`` library's readers and our own indexed reader."""

from __future__ import annotations

import io
import struct

import numpy as np
import pytest
import zstandard
from hypothesis import given, settings
from mcap.reader import make_reader
from mcap.records import Chunk, MessageIndex
from mcap.stream_reader import StreamReader

from replay.outputs.mcap_columns import ChannelMessages, write_mcap_columns
from tests.strategies import seeds


def _channels(seed: int):
    """Three channels of random payloads (empty ones included), times with ties across them."""
    rng = np.random.default_rng(seed)
    out = []
    for cid, n in ((1, int(rng.integers(0, 3000))), (2, int(rng.integers(1, 5000))), (3, 1)):
        t = np.sort(rng.integers(0, 10**6, n)) * 1000
        payloads = [rng.bytes(int(rng.integers(0, 120))) for _ in range(n)]
        out.append((cid, t, payloads))
    return out


def _write(channels, chunk_bytes: int) -> bytes:
    buf = io.BytesIO()
    write_mcap_columns(
        buf, [(1, 'test.Blob', 'protobuf', b'\x00schema')],
        [(cid, f'/topic{cid}', 1, 'protobuf') for cid, _, _ in channels],
        [ChannelMessages.from_list(cid, t, p) for cid, t, p in channels],
        metadata=[('marmotte', {'mission': 'm', 'pass': 'p'})], chunk_bytes=chunk_bytes,
    )  # fmt: skip
    return buf.getvalue()


@settings(max_examples=10, deadline=None)
@given(seed=seeds)
def test_every_message_reads_back_in_time_order_with_valid_crcs(seed):
    channels = _channels(seed)
    data = _write(channels, chunk_bytes=20_000)
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    summary = reader.get_summary()
    expected = {cid: len(t) for cid, t, _ in channels}
    assert dict(summary.statistics.channel_message_counts) == expected
    assert summary.statistics.message_count == sum(expected.values())
    # several chunks whenever the records exceed one (each message's record: 31 bytes + payload)
    records = sum(31 + len(m) for _, _, p in channels for m in p)
    assert len(summary.chunk_indexes) == summary.statistics.chunk_count >= 1 + (records > 20_000)
    got: dict[int, list] = {}
    last = -1
    for _, channel, message in reader.iter_messages(log_time_order=False):
        assert message.log_time >= last  # chunks in time order, messages in order inside
        last = message.log_time
        got.setdefault(channel.id, []).append((message.log_time, message.data))
    for cid, t, payloads in channels:
        assert got.get(cid, []) == list(zip(t.tolist(), payloads, strict=True))
    assert [m.name for m in reader.iter_metadata()] == ['marmotte']


def test_message_indexes_point_at_their_messages():
    """Each MessageIndex entry is (log time, offset of that channel's message in the chunk)."""
    data = _write(_channels(7), chunk_bytes=30_000)
    records = list(StreamReader(io.BytesIO(data), emit_chunks=True, validate_crcs=True).records)
    chunk, checked = None, 0
    for record in records:
        if isinstance(record, Chunk):
            chunk = zstandard.ZstdDecompressor().decompress(
                record.data, max_output_size=record.uncompressed_size
            )
        elif isinstance(record, MessageIndex):
            for log_time, offset in record.records:
                op, _, channel, _, t = struct.unpack_from('<BQHIQ', chunk, offset)
                assert (op, channel, t) == (0x05, record.channel_id, log_time)
                checked += 1
    assert checked == sum(len(t) for _, t, _ in _channels(7))


def test_our_own_indexed_reader_reads_it(tmp_path):
    from ingest.mcap_reader import McapReader

    channels = _channels(3)
    path = tmp_path / 'c.mcap'
    path.write_bytes(_write(channels, chunk_bytes=50_000))
    reader = McapReader(path, strict=True)
    assert reader.indexed
    got: dict[str, list] = {}
    for m in reader.iter_messages():
        got.setdefault(m.channel.topic, []).append((m.log_time_ns, m.data))
    expected = {f'/topic{c}': list(zip(t.tolist(), p, strict=True)) for c, t, p in channels}
    assert got == {k: v for k, v in expected.items() if v}


def test_no_message_at_all_is_still_a_valid_file():
    buf = io.BytesIO()
    counts = write_mcap_columns(buf, [], [], [])
    assert counts == {}
    summary = make_reader(io.BytesIO(buf.getvalue()), validate_crcs=True).get_summary()
    assert summary.statistics.message_count == 0


@pytest.mark.parametrize('workers', [1, 2])
def test_the_file_does_not_depend_on_the_compressing_threads(workers):
    channels = _channels(11)
    one, two = io.BytesIO(), io.BytesIO()
    for buf, w in ((one, 1), (two, workers)):
        write_mcap_columns(
            buf, [(1, 'b', 'protobuf', b'')], [(c, f'/t{c}', 1, 'protobuf') for c, _, _ in channels],
            [ChannelMessages.from_list(c, t, p) for c, t, p in channels], chunk_bytes=10_000,
            workers=w,
        )  # fmt: skip
    assert one.getvalue() == two.getvalue()


def test_a_channel_whose_times_go_back_keeps_each_message_s_bytes():
    """Times out of order inside channels (a chunk's span of one channel then holds others)."""
    rng = np.random.default_rng(5)
    channels = []
    for cid, n in ((1, 2000), (2, 1500)):
        t = rng.integers(0, 10**6, n) * 1000  # not sorted
        channels.append((cid, t, [rng.bytes(int(rng.integers(0, 60))) for _ in range(n)]))
    reader = make_reader(io.BytesIO(_write(channels, chunk_bytes=8_000)), validate_crcs=True)
    assert reader.get_summary().statistics.chunk_count > 4
    got = {(ch.id, m.sequence): (m.log_time, m.data) for _, ch, m in reader.iter_messages()}
    for cid, t, payloads in channels:
        for k, (ti, p) in enumerate(zip(t.tolist(), payloads, strict=True)):
            assert got[cid, k] == (ti, p)
