"""ROS 1 bags: rosbag.js fixtures, robot_localization test1.bag, the inorbit MagneticField bag."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from ingest.errors import FormatError
from ingest.read import read_pass
from ingest.rosbag1_reader import Rosbag1Reader
from ingest.sniff import open_log
from tests.conftest import data_path

JS = data_path('rosbag1', 'rosbag.js')
COMPRESSIONS = ['example.bag', 'example-bz2.bag', 'example-lz4.bag']


@pytest.mark.parametrize('name', COMPRESSIONS)
def test_rosbag_js_recording_has_8647_messages(name: str):
    with Rosbag1Reader(JS / name) as reader:
        assert sum(1 for _ in reader.iter_messages()) == 8647


def test_payloads_are_identical_across_compressions():
    per_file = []
    for name in COMPRESSIONS:
        with Rosbag1Reader(JS / name) as reader:
            by_topic: dict[str, list[tuple[int, bytes]]] = {}
            for m in reader.iter_messages():
                by_topic.setdefault(m.channel.topic, []).append((m.log_time_ns, m.data))
            per_file.append({k: sorted(v) for k, v in by_topic.items()})
    assert per_file[0] == per_file[1] == per_file[2]


@pytest.mark.parametrize('name', COMPRESSIONS)
def test_inclusive_windows_hold_upstream_counts(name: str):
    with Rosbag1Reader(JS / name) as reader:
        # Upstream's windows include their end; ours are half-open, so stop = end + 1.
        one = list(
            reader.iter_messages(start_ns=1396293887846735850, stop_ns=1396293887846735850 + 1)
        )
        many = list(
            reader.iter_messages(start_ns=1396293886846735850, stop_ns=1396293888846735850 + 1)
        )
    assert len(one) == 1
    assert len(many) == 319


def test_empty_file_gives_a_clear_error():
    with pytest.raises(
        FormatError, match=r'empty-file.bag: byte 0: expected .*found an empty file'
    ):
        open_log(JS / 'empty-file.bag')


def test_bag_without_messages_reads_empty():
    with Rosbag1Reader(JS / 'no-messages.bag') as reader:
        assert list(reader.iter_messages()) == []


def test_unsorted_chunks_come_out_in_time_order():
    with Rosbag1Reader(JS / 'example-unsorted-chunks.bag') as reader:
        msgs = list(reader.iter_messages())
    assert len(msgs) == 3
    times = [m.log_time_ns for m in msgs]
    assert times == sorted(times)


def test_robot_localization_imu_decodes_into_columns_like_rosbags():
    path = data_path('rosbag1', 'robot_localization', 'test1.bag')
    imu = read_pass(path, ['/imu/data'])['/imu/data']
    assert len(imu) == 11865
    assert imu['angular_velocity.x'].dtype == np.float64
    assert imu.frame_ids == ('imu_link',)
    # Independent check: rosbags' own ROS 1 deserializer, message by message.
    ts = get_typestore(Stores.ROS1_NOETIC)
    with Rosbag1Reader(path) as reader:
        msgs = [
            ts.deserialize_ros1(m.data, 'sensor_msgs/msg/Imu')
            for m in reader.iter_messages(['/imu/data'])
        ]
    ref = np.array([[m.angular_velocity.x, m.linear_acceleration.z, m.orientation.w] for m in msgs])
    got = np.column_stack(
        [imu['angular_velocity.x'], imu['linear_acceleration.z'], imu['orientation.w']]
    )
    np.testing.assert_array_equal(got, ref)
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs])
    np.testing.assert_array_equal(imu.header_stamp_ns, stamps)
    np.testing.assert_array_equal(
        imu['orientation_covariance'], np.array([m.orientation_covariance for m in msgs])
    )


def test_inorbit_magnetic_field_reads_its_values():
    mag = read_pass(
        data_path('rosbag1', 'inorbit', 'fake_sensors_sample.bag'), ['/my_magnetic_field']
    )['/my_magnetic_field']
    assert len(mag) == 10
    vec = np.column_stack([mag[f'magnetic_field.{a}'] for a in 'xyz'])
    np.testing.assert_array_equal(vec, np.tile([1.4, 0.2, 0.6], (10, 1)))
    assert mag.header_stamp_ns.tolist() == [0] * 10
