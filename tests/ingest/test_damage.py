"""Damaged input: truncation at many offsets, flipped bytes, random and mutated files."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import make_reader
from rosbags.rosbag1 import Reader as RosbagsReader

from ingest.damage import Damage
from ingest.errors import IngestError
from ingest.mcap_reader import McapReader
from ingest.read import read_pass
from ingest.rosbag1_reader import Rosbag1Reader
from ingest.sniff import open_log
from tests.builders import write_imu_mcap
from tests.conftest import data_path

ROS1_BAG = data_path('rosbag1', 'robot_localization', 'test1.bag')


@pytest.fixture(scope='module')
def imu_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_imu_mcap(tmp_path_factory.mktemp('mcap') / 'imu.mcap', 3000, chunk_size=16_000)


def _chunk_ends_and_counts(path: Path) -> list[tuple[int, int]]:
    """(end offset, messages) per chunk, from the mcap package's reader (independent of ours).

    Our writer's chunks hold increasing, non-overlapping time spans, so a message belongs to
    the chunk whose [start, end] span holds its log time.
    """
    with path.open('rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        times = np.array([m.log_time for _, _, m in reader.iter_messages()])
    out = []
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        n = int(np.count_nonzero((times >= ci.message_start_time) & (times <= ci.message_end_time)))
        out.append((ci.chunk_start_offset + ci.chunk_length, n))
    assert sum(n for _, n in out) == len(times)
    return out


def _total_after_cut(data: bytes, cut: int, tmp: Path, reader_cls: type) -> tuple[int, list]:
    path = tmp / f'cut_{cut}'
    path.write_bytes(data[:cut])
    with reader_cls(path) as reader:
        n = sum(1 for _ in reader.iter_messages())
        return n, list(reader.warnings)


def test_mcap_cut_at_100_offsets_keeps_every_complete_chunk(imu_mcap: Path, tmp_path: Path):
    data = imu_mcap.read_bytes()
    chunks = _chunk_ends_and_counts(imu_mcap)
    assert len(chunks) > 50
    previous = -1
    for cut in np.linspace(9, len(data) - 1, 100).astype(int):
        n, warnings = _total_after_cut(data, int(cut), tmp_path, McapReader)
        exact_min = sum(c for end, c in chunks if end <= cut)
        assert n >= exact_min, (cut, n, exact_min)
        assert n >= previous
        previous = n
        damage = [w for w in warnings if isinstance(w, Damage)]
        if n < 3000:
            assert damage, cut
            assert 0 < damage[0].offset <= cut
            assert damage[0].lost
        else:
            # Cut inside the summary: every message is there, and a notice says the summary went.
            assert warnings, cut


def _ros1_chunk_ends_and_counts(path: Path) -> list[tuple[int, int]]:
    """(end offset, messages) per chunk: positions and counts from rosbags' index of the intact bag."""
    import struct

    reader = RosbagsReader(path)
    reader.open()
    raw = path.read_bytes()
    out = []
    for info in sorted(reader.chunk_infos, key=lambda c: c.pos):
        (hlen,) = struct.unpack_from('<I', raw, info.pos)
        (dlen,) = struct.unpack_from('<I', raw, info.pos + 4 + hlen)
        out.append((info.pos + 8 + hlen + dlen, sum(info.connection_counts.values())))
    reader.close()
    return out


def test_rosbag1_cut_at_100_offsets_keeps_every_complete_chunk(tmp_path: Path):
    data = ROS1_BAG.read_bytes()
    chunks = _ros1_chunk_ends_and_counts(ROS1_BAG)
    assert len(chunks) == 10
    total = sum(c for _, c in chunks)
    previous = -1
    for cut in np.linspace(14, len(data) - 1, 100).astype(int):
        n, warnings = _total_after_cut(data, int(cut), tmp_path, Rosbag1Reader)
        exact_min = sum(c for end, c in chunks if end <= cut)
        assert n >= exact_min, (cut, n, exact_min)
        assert n >= previous
        previous = n
        if n < total:
            damage = [w for w in warnings if isinstance(w, Damage)]
            assert damage, cut
            assert 0 < damage[0].offset <= cut


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_flipped_byte_in_a_chunk_is_reported_with_its_offset(tmp_path: Path, compression: str):
    path = write_imu_mcap(
        tmp_path / f'imu-{compression}.mcap', 2000, chunk_size=16_000, compression=compression
    )
    with McapReader(path) as reader:
        ci = sorted(reader.summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[3]
    data = bytearray(path.read_bytes())
    target = ci.chunk_start_offset + ci.chunk_length - 200  # inside the chunk's records
    data[target] ^= 0x5A
    bad = tmp_path / 'flipped.mcap'
    bad.write_bytes(bytes(data))
    with McapReader(bad) as reader:
        n = sum(1 for _ in reader.iter_messages())
        damage = [w for w in reader.warnings if isinstance(w, Damage)]
    assert len(damage) == 1
    assert damage[0].offset == ci.chunk_start_offset
    assert n == 2000 - _chunk_ends_and_counts(path)[3][1]
    if compression == 'none':
        assert 'CRC' in damage[0].what
    assert 'CRC' in damage[0].what or 'decompress' in damage[0].what


def test_strict_mode_raises_the_crc_error(tmp_path: Path):
    path = write_imu_mcap(tmp_path / 'imu.mcap', 500, chunk_size=8_000, compression='none')
    data = bytearray(path.read_bytes())
    with McapReader(path) as reader:
        ci = reader.summary.chunk_indexes[1]
    data[ci.chunk_start_offset + ci.chunk_length - 50] ^= 1
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(data))
    with (
        pytest.raises(
            IngestError, match=rf'bad.mcap: byte {ci.chunk_start_offset}: chunk CRC expected'
        ),
        McapReader(bad, strict=True) as reader,
    ):
        list(reader.iter_messages())


def _read_everything(path: Path) -> None:
    with contextlib.suppress(IngestError):
        read_pass(path)


@given(st.binary(max_size=600))
def test_random_bytes_never_escape_as_foreign_exceptions(
    tmp_path_factory: pytest.TempPathFactory, blob: bytes
):
    tmp = tmp_path_factory.mktemp('rand')
    for prefix in (b'', b'\x89MCAP0\r\n', b'#ROSBAG V2.0\n', b'SQLite format 3\x00'):
        path = tmp / 'x.bin'
        path.write_bytes(prefix + blob)
        _read_everything(path)


@pytest.fixture(scope='module')
def small_mcap(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    return write_imu_mcap(
        tmp_path_factory.mktemp('small') / 's.mcap', 60, chunk_size=2_000
    ).read_bytes()


@given(data=st.data())
def test_mutated_files_never_escape_as_foreign_exceptions(
    tmp_path_factory: pytest.TempPathFactory, small_mcap: bytes, data: st.DataObject
):
    tmp = tmp_path_factory.mktemp('mut')
    for name, original in (
        (
            't.db3',
            data_path(
                'rosbag2-official',
                'rosbag2_py',
                'test',
                'resources',
                'sqlite3',
                'talker',
                'talker.db3',
            ).read_bytes(),
        ),
        ('s.mcap', small_mcap),
        ('b.bag', data_path('rosbag1', 'inorbit', 'fake_sensors_sample.bag').read_bytes()),
    ):
        buf = bytearray(original)
        for _ in range(data.draw(st.integers(1, 8))):
            pos = data.draw(st.integers(0, len(buf) - 1))
            buf[pos] = data.draw(st.integers(0, 255))
        cut = data.draw(st.integers(1, len(buf)))
        path = tmp / name
        path.write_bytes(bytes(buf[:cut]))
        _read_everything(path)
        try:
            with open_log(path) as reader:
                list(reader.iter_messages())
        except IngestError:
            pass
