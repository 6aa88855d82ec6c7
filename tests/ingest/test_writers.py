"""Our writers (MCAP with lz4/zstd/none chunks, ROS 1 and ROS 2 bags) read back by our readers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from ingest.bag_writers import write_rosbag1, write_rosbag2
from ingest.read import read_pass
from tests.builders import IMU, imu_payloads, write_imu_mcap


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_mcap_writer_output_reads_back_and_opens_in_the_mcap_package(
    tmp_path: Path, compression: str
):
    path = write_imu_mcap(
        tmp_path / f'{compression}.mcap', 3000, chunk_size=50_000, compression=compression
    )
    with path.open('rb') as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count == 3000
    assert {ci.compression for ci in summary.chunk_indexes} == {
        '' if compression == 'none' else compression
    }
    imu = read_pass(path, ['/imu/data'])['/imu/data']
    assert len(imu) == 3000
    assert imu.frame_ids == ('imu_link',)


@pytest.mark.parametrize('fmt', ['rosbag1', 'rosbag2-sqlite3', 'rosbag2-mcap'])
def test_bag_writers_round_trip_columns(tmp_path: Path, fmt: str):
    t_ns, payloads, cols = imu_payloads(400)
    records = [
        ('/imu/data', IMU, int(t), row.tobytes()) for t, row in zip(t_ns, payloads, strict=True)
    ]
    if fmt == 'rosbag1':
        path = write_rosbag1(tmp_path / 'p.bag', records)
    else:
        path = write_rosbag2(tmp_path / 'p', records, storage=fmt.split('-')[1])
    imu = read_pass(path, ['/imu/data'])['/imu/data']
    np.testing.assert_array_equal(imu.log_time_ns, t_ns)
    np.testing.assert_array_equal(imu['angular_velocity.x'], cols['angular_velocity.x'])
    np.testing.assert_array_equal(imu.header_stamp_ns, t_ns)


def test_rosbag2_writer_refuses_an_existing_directory(tmp_path: Path):
    (tmp_path / 'p').mkdir()
    with pytest.raises(FileExistsError, match='expected a new bag directory'):
        write_rosbag2(tmp_path / 'p', [])
